"""Scene files: the paper's systems unchanged, a mesh object's model and PyBullet scene, errors."""

from __future__ import annotations

import json
import re
import struct
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.cli.command import main
from crocoddyl_cqdc.systems import SCENE_NAMES, SYSTEM_NAMES, SceneFileError, read_scene_file
from crocoddyl_cqdc.systems.postures import CLEARANCE, REACH, body_clearances
from crocoddyl_cqdc.systems.scenes import SCENE_DIR
from crocoddyl_cqdc.systems.shapes import ShapeError, read_mesh

DATA = Path(__file__).resolve().parent / "data"
sys.path.insert(0, str(DATA))
from make_named_systems_baseline import fingerprint  # noqa: E402

MESHES = SCENE_DIR / "meshes"
OFF_AXIS = DATA / "off_axis_prism.toml"
"""The hexagonal prism on a hinge 13 mm off its axis, its shape turned in the object frame."""
HEX = f"""version = 1
[object]
shape = "mesh"
mesh = "{MESHES / 'hex_prism.obj'}"
mass = 1.0
[joint]
type = "hinge"
[pose]
position = [0.068, 0.0, -0.035]
"""


def write(tmp_path: Path, text: str, name: str = "object.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name", SYSTEM_NAMES)
def test_named_systems_unchanged(name: str) -> None:
    """Each system from its file is the one of the code before the files, bit for bit."""
    baseline = np.load(DATA / "named_systems_baseline.npz")
    expected = {key: baseline[key] for key in baseline if key.startswith(f"{name}/")}
    got = fingerprint(name)
    assert set(got) == set(expected)
    different = [key for key in expected if key != f"{name}/settings" and (
        expected[key].shape != got[key].shape or not np.array_equal(expected[key], got[key]))]
    assert not different
    assert _settings(got[f"{name}/settings"], expected[f"{name}/settings"]) == json.loads(
        str(expected[f"{name}/settings"]))


def _settings(got: np.ndarray, expected: np.ndarray) -> dict:
    """The settings `got`, without the fields added since the baseline was written that
    hold their defaults (an option added later changes no named system)."""
    from dataclasses import fields

    from crocoddyl_cqdc.control.params import ContactControllerParams
    from crocoddyl_cqdc.planning.config import MPCConfig

    now, before = json.loads(str(got)), json.loads(str(expected))
    for block, cls in (("mpc", MPCConfig), ("contact", ContactControllerParams)):
        defaults = {f.name: f.default for f in fields(cls)}
        for key in set(now[block]) - set(before[block]):
            default = json.loads(json.dumps(defaults[key]))  # a tuple is a list in JSON
            assert now[block][key] == default, f"{block}.{key} is not its default"
            del now[block][key]
    return now


def test_a_path_loads_the_named_system(tmp_path: Path) -> None:
    copy = write(tmp_path, (SCENE_DIR / "rotz_valve.toml").read_text(), "my_valve.toml")
    system = cq.load_system(copy)
    named = cq.load_system("rotz_valve")
    assert system.name == "my_valve"
    assert np.array_equal(system.q0, named.q0) and system.pair_names == named.pair_names
    assert system.spec.contact == named.spec.contact


def test_every_packaged_scene_is_installed() -> None:
    """setup.py's package_data globs cover every file of the scenes folder."""
    text = (Path(__file__).resolve().parents[1] / "setup.py").read_text()
    globs = re.search(r'package_data=\{"crocoddyl_cqdc": \[([^]]*)\]', text).group(1)
    patterns = re.findall(r'"([^"]+)"', globs)
    files = [p.relative_to(SCENE_DIR.parent) for p in SCENE_DIR.rglob("*") if p.is_file()]
    assert files and all(any(f.match(pattern) for pattern in patterns) for f in files)
    assert set(SYSTEM_NAMES) < set(SCENE_NAMES)


def _compare_signed_distances(system: cq.System, postures: int) -> tuple[int, float]:
    """The model's (coal's) and PyBullet's signed distances at random postures and hinge
    angles: every fingertip within 4 cm agrees to 1e-6 m; every other body to 1 mm,
    PyBullet's collision margin, which rounds the corners of its link boxes (an edge or
    corner of a box is up to 0.7 mm farther there); and the object's pose (PyBullet's
    link at its centre of mass, the model's geometry) to 1e-9. Returns how many
    fingertips were compared and their largest difference [m]."""
    from crocoddyl_cqdc.sim._pybullet import pybullet as pb
    from crocoddyl_cqdc.sim.bullet import PyBulletEnv

    rng = np.random.default_rng(3)
    data, collision = system.model.createData(), system.scene.collision_model
    geometry_data = collision.createData()
    geometry = collision.getGeometryId(system.scene.object_geometry)
    compared, worst = 0, 0.0
    with PyBulletEnv(system) as env:
        links = [-1 if link == "palm_link" else env.link_index[link]
                 for link in cq.systems.allegro.BODIES.values()]
        for _ in range(postures):
            q = system.q0.copy()
            q[system.hand_q] += rng.normal(0.0, 0.1, 16)
            q[system.object_q] = rng.uniform(-np.pi, np.pi)
            env.reset(q)
            pin.updateGeometryPlacements(system.model, data, collision, geometry_data, q)
            position, quaternion = pb.getLinkState(env.object, 0, computeForwardKinematics=True,
                                                   physicsClientId=env._client)[:2]
            assert np.allclose(position, geometry_data.oMg[geometry].translation, atol=1e-9)
            assert np.allclose(np.reshape(pb.getMatrixFromQuaternion(quaternion), (3, 3)),
                               geometry_data.oMg[geometry].rotation, atol=1e-9)
            model = body_clearances(system, q)
            for (body, phi), link in zip(model.items(), links, strict=True):
                points = pb.getClosestPoints(env.hand, env.object, 0.05, linkIndexA=link,
                                             linkIndexB=env._object_link,
                                             physicsClientId=env._client)
                if phi < 0.04:
                    assert points, body
                    distance = min(p[8] for p in points)
                    tolerance = 1e-6 if body.endswith(" tip") else 1e-3
                    assert distance == pytest.approx(phi, abs=tolerance), body
                    if body.endswith(" tip"):
                        compared += 1
                        worst = max(worst, abs(distance - phi))
    return compared, worst


def test_mesh_model_and_pybullet_agree_on_every_signed_distance() -> None:
    """The hexagonal prism's model and PyBullet scene (`_compare_signed_distances`)."""
    compared, _ = _compare_signed_distances(cq.load_system("hex_prism"), 6)
    assert compared == 24


@pytest.mark.parametrize("axis", ("[0, 0, 1]", "[0.3, -0.2, 1.0]"))
def test_an_off_axis_hinge_model_and_pybullet_agree_on_every_signed_distance(
        tmp_path: Path, axis: str) -> None:
    """The prism on a hinge 13 mm off its axis (the shape turned in the object frame), the
    hinge upright or tilted: the object turns about the hinge point alike in the model and
    in PyBullet (`_compare_signed_distances`, random hinge angles)."""
    text = OFF_AXIS.read_text().replace('type = "hinge"', f'type = "hinge"\naxis = {axis}')
    path = write(tmp_path, text.replace("../../crocoddyl_cqdc/scenes/meshes", str(MESHES)))
    compared, worst = _compare_signed_distances(cq.load_system(path), 8)
    assert compared >= 20 and worst < 1e-6


def test_pybullet_mesh_has_the_models_mass_and_inertia() -> None:
    from crocoddyl_cqdc.sim._pybullet import pybullet as pb
    from crocoddyl_cqdc.sim.bullet import PyBulletEnv

    system = cq.load_system("egg")
    inertia = system.model.inertias[system.object_joint_id]
    with PyBulletEnv(system) as env:
        info = pb.getDynamicsInfo(env.object, -1, physicsClientId=env._client)
    assert info[0] == pytest.approx(inertia.mass)
    assert np.allclose(info[2], np.diag(inertia.inertia), rtol=1e-12)


def test_a_chosen_start_posture_reaches_the_object() -> None:
    for name in ("hex_prism", "egg"):
        system = cq.load_system(name)
        assert system.spec.start_posture is None
        clearances = body_clearances(system, system.q0)
        assert min(phi for body, phi in clearances.items() if body != "palm") >= CLEARANCE
        assert max(phi for body, phi in clearances.items() if body.endswith(" tip")) <= REACH


def test_inertia_from_shape_and_density(tmp_path: Path) -> None:
    path = write(tmp_path, HEX.replace('shape = "mesh"', 'shape = "box"\nsize = [0.02, 0.04, 0.06]')
                 .replace(f'mesh = "{MESHES / "hex_prism.obj"}"\n', "")
                 .replace("mass = 1.0", "density = 1000.0"))
    obj = read_scene_file(path).object
    mass = 1000.0 * 0.02 * 0.04 * 0.06
    assert obj.mass == pytest.approx(mass, rel=1e-12)
    expected = mass / 12 * np.array([0.04**2 + 0.06**2, 0.02**2 + 0.06**2, 0.02**2 + 0.04**2])
    assert np.allclose(np.array(obj.inertia), np.diag(expected), rtol=1e-9, atol=0)


def _binary_stl(path: Path, vertices: np.ndarray, faces: np.ndarray) -> None:
    data = bytearray(80) + struct.pack("<I", len(faces))
    for face in faces:
        data += struct.pack("<12fH", 0, 0, 0, *vertices[face].ravel(), 0)
    path.write_bytes(bytes(data))


def test_binary_and_ascii_stl_and_obj_give_one_mesh(tmp_path: Path) -> None:
    """A cube shifted off its centre, from a binary STL, an ASCII STL and an OBJ: the same
    vertices, about the centroid."""
    corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float) * 0.04
    faces = np.array([[0, 2, 3], [0, 3, 1], [4, 5, 7], [4, 7, 6], [0, 1, 5], [0, 5, 4],
                      [2, 6, 7], [2, 7, 3], [0, 4, 6], [0, 6, 2], [1, 3, 7], [1, 7, 5]])
    _binary_stl(tmp_path / "cube.stl", corners + 0.5, faces)
    facets = [" facet normal 0 0 0\n  outer loop\n" + "".join(
        f"   vertex {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in corners[face] + 0.5)
        + "  endloop\n endfacet\n" for face in faces]
    (tmp_path / "ascii.stl").write_text("solid cube\n" + "".join(facets) + "endsolid cube\n")
    (tmp_path / "cube.obj").write_text("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in corners + 0.5)
                                       + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces))
    meshes = [read_mesh(tmp_path / name) for name in ("cube.stl", "ascii.stl", "cube.obj")]
    for vertices in meshes:
        assert np.allclose(vertices.mean(axis=0), 0.0, atol=1e-7)
        assert np.allclose(np.abs(vertices), 0.02, atol=1e-6)
        assert len(vertices) == 8


def test_a_hinge_about_any_axis(tmp_path: Path) -> None:
    """A tilted hinge turns the object about that axis in the model and in PyBullet alike."""
    from crocoddyl_cqdc.sim._pybullet import pybullet as pb
    from crocoddyl_cqdc.sim.bullet import PyBulletEnv

    axis = np.array([0.3, -0.2, 1.0])
    text = (SCENE_DIR / "rotz_cuboid.toml").read_text().replace(
        'type = "hinge"', f'type = "hinge"\naxis = {axis.tolist()}').replace(
        'start = "authors"', 'start = "auto"')
    path = write(tmp_path, text, "tilted_cuboid.toml")
    system = cq.load_system(path)
    data = system.model.createData()
    world_axis = system.spec.nominal().rotation @ (axis / np.linalg.norm(axis))
    q = system.q0.copy()
    q[system.object_q] = 0.7
    pin.forwardKinematics(system.model, data, q)
    placement = data.oMi[system.object_joint_id]
    assert np.allclose(placement.rotation[:, 2], world_axis, atol=1e-12)
    geometry = system.scene.collision_model.getGeometryId(system.scene.object_geometry)
    pin.updateGeometryPlacements(system.model, data, system.scene.collision_model,
                                 gdata := system.scene.collision_model.createData())
    expected = gdata.oMg[geometry]
    with PyBulletEnv(system) as env:
        env.reset(q)
        position, quaternion = pb.getLinkState(env.object, 0, computeForwardKinematics=True,
                                               physicsClientId=env._client)[4:6]
    rotation = np.array(pb.getMatrixFromQuaternion(quaternion)).reshape(3, 3)
    assert np.allclose(position, expected.translation, atol=1e-9)
    assert np.allclose(rotation, expected.rotation, atol=1e-9)


def test_an_off_axis_hinge_turns_the_object_about_its_point(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """joint.point: at angle 0 the object's frame is at its nominal pose, as without it;
    at any angle it is turned about the hinge's line through the point (world frame,
    computed here from the file), its geometry and centre of mass with it; the hinge's
    moment of inertia is the parallel axis theorem's; `scene check` prints the point."""
    spec = read_scene_file(OFF_AXIS)
    assert spec.joint.point == (0.012, 0.006, 0.0)
    system = cq.load_system(OFF_AXIS)
    model, data = system.model, system.model.createData()
    collision, jid = system.scene.collision_model, system.object_joint_id
    geometry_data = collision.createData()
    geometry = collision.getGeometryId(system.scene.object_geometry)
    frame = model.getFrameId(spec.object.name, pin.FrameType.BODY)
    nominal = spec.nominal()
    axis = nominal.rotation @ np.array(spec.joint.axis)  # a unit axis already
    point = nominal.act(np.array(spec.joint.point))
    for angle in (0.0, 0.8, -2.5):
        turn = pin.AngleAxis(angle, axis).toRotationMatrix()
        expected = pin.SE3(turn, point - turn @ point) * nominal
        q = system.q0.copy()
        q[system.object_q] = angle
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, collision, geometry_data)
        assert data.oMf[frame].isApprox(expected, 1e-12)
        assert geometry_data.oMg[geometry].isApprox(
            expected * pin.SE3(spec.object.rotation(), np.zeros(3)), 1e-12)
        assert np.allclose(data.oMi[jid].act(model.inertias[jid].lever), expected.translation,
                           atol=1e-12)
    inertia, offset = np.array(spec.object.inertia), np.array(spec.joint.point)
    parallel = spec.object.mass * (offset @ offset - (offset @ spec.joint.axis) ** 2)
    assert system.object_mass[0, 0] == pytest.approx(
        np.array(spec.joint.axis) @ inertia @ spec.joint.axis + parallel, rel=1e-12)
    assert main(["scene", "check", str(OFF_AXIS), "--out", str(tmp_path / "check")]) == 0
    assert "hinge about [0.0, 0.0, 1.0] through [0.012, 0.006, 0.0]" in capsys.readouterr().out


def test_the_lever_example_is_a_valid_scene() -> None:
    """demos/lever.toml, docs/scenes.md's example of an off-axis hinge, builds."""
    system = cq.load_system(Path(__file__).resolve().parents[1] / "demos" / "lever.toml")
    assert system.spec.joint.point == (0.03, 0.0, 0.0)


# --------------------------------------------------------------------------- errors

def _open_mesh(tmp_path: Path) -> str:
    text = (MESHES / "hex_prism.obj").read_text().splitlines()
    (tmp_path / "open.obj").write_text("\n".join(text[:-1]) + "\n")  # a side face dropped
    return str(tmp_path / "open.obj")


def _non_convex_mesh(tmp_path: Path) -> str:
    # A tetrahedron with a dent: the apex of one face pushed in.
    vertices = ["v 0 0 0", "v 0.04 0 0", "v 0 0.04 0", "v 0 0 0.04", "v 0.005 0.005 0.005"]
    faces = ["f 1 3 2", "f 1 2 4", "f 1 4 3", "f 2 3 5", "f 3 4 5", "f 4 2 5"]
    (tmp_path / "dent.obj").write_text("\n".join(vertices + faces) + "\n")
    return str(tmp_path / "dent.obj")


ERRORS = [
    (lambda t: HEX.replace('shape = "mesh"\n', ""), "object.shape", "missing"),
    (lambda t: HEX.replace('shape = "mesh"', 'shape = "torus"'), "object.shape", "torus"),
    (lambda t: HEX.replace("mass = 1.0", "mass = -1.0"), "object.mass", "> 0"),
    (lambda t: HEX.replace("mass = 1.0", "mass = 0"), "object.mass", "> 0"),
    (lambda t: HEX.replace('shape = "mesh"', 'shape = "sphere"\nradius = 0.0')
     .replace(f'mesh = "{MESHES / "hex_prism.obj"}"\n', ""), "object.radius", "> 0"),
    (lambda t: HEX.replace('shape = "mesh"', 'shape = "box"\nsize = [0.02, -0.01, 0.02]')
     .replace(f'mesh = "{MESHES / "hex_prism.obj"}"\n', ""), "object.size", "> 0"),
    (lambda t: HEX.replace(str(MESHES / "hex_prism.obj"), _open_mesh(t)), "object.mesh", "open"),
    (lambda t: HEX.replace(str(MESHES / "hex_prism.obj"), _non_convex_mesh(t)), "object.mesh",
     "not convex"),
    (lambda t: HEX.replace(str(MESHES / "hex_prism.obj"), "nowhere.obj"), "object.mesh",
     "does not exist"),
    (lambda t: HEX.replace("0.068, 0.0, -0.035", "0.03, 0.0, -0.035"), "pose.position",
     "intersects the palm"),
    (lambda t: HEX.replace('type = "hinge"', 'type = "hinge"\naxis = [0, 0, 0]'), "joint.axis",
     "zero length"),
    (lambda t: HEX.replace('type = "hinge"', 'type = "hinge"\npoint = [0.01, nan, 0]'),
     "joint.point", "must be 3 numbers"),
    (lambda t: HEX.replace('type = "hinge"', 'type = "hinge"\npoint = [0.01, 0]'),
     "joint.point", "must be 3 numbers"),
    (lambda t: HEX.replace('type = "hinge"', 'type = "hinge"\npoint = [0.01, "0", 0]'),
     "joint.point", "must be 3 numbers"),
    (lambda t: HEX.replace('type = "hinge"', 'type = "free"\npoint = [0.01, 0, 0]'),
     "joint.point", "belongs to a hinge"),
    (lambda t: HEX + '[task]\nkind = "juggle"\n', "task.kind", "juggle"),
    (lambda t: HEX + '[task]\naxis = [0, 0, 0]\n', "task.axis", "nonzero length"),
    (lambda t: HEX.replace("version = 1", "version = 7"), "version", "must be 1"),
    (lambda t: HEX.replace("[pose]", "[pose]\nscale = 2"), "pose.scale", "unknown field"),
    (lambda t: HEX.replace('type = "hinge"', 'type = "free"').replace("mass = 1.0",
     "mass = 1.0\nrpy = [0.0, 0.5, 0.0]"), "object.rpy", "hinged object only"),
]


@pytest.mark.parametrize("make, field, says", ERRORS,
                         ids=[f"{field}-{says}" for _, field, says in ERRORS])
def test_a_bad_scene_file_is_one_line_naming_the_field_and_the_file(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], make, field: str, says: str) -> None:
    path = write(tmp_path, make(tmp_path))
    out = tmp_path / "out"
    assert main(["scene", "check", str(path), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and "Traceback" not in error
    assert f"{path}: {field}: " in error and says in error
    assert not out.exists()
    with pytest.raises(SceneFileError):  # the same from Python
        cq.load_system(path)


def test_run_with_a_bad_scene_writes_nothing(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, HEX.replace("mass = 1.0", "mass = 0"))
    assert main(["run", "--scene", str(path), "--out", str(tmp_path / "run")]) == 2
    assert "object.mass" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    assert main(["run", "rotz_sphere", "--scene", str(path)]) == 2
    assert "not both" in capsys.readouterr().err


def test_scene_check_prints_what_it_derives_and_replays_the_start(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, HEX)
    assert main(["scene", "check", str(path), "--out", str(tmp_path / "check")]) == 0
    text = capsys.readouterr().out
    for says in ("convex mesh, 12 vertices", "mass 1 kg", "inertia 0.0005417 x 0.0005417 x "
                 "0.0006667", "contact pairs (21, whole hand)", "object_0/palm_link_0",
                 "clearances [mm]: palm"):
        assert says in text
    assert (tmp_path / "check" / "replay.html").stat().st_size > 100_000


def test_run_and_demo_take_a_scene_file(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, HEX, "hex.toml")
    for command in ("run", "demo"):
        out = tmp_path / command
        assert main([command, "--scene", str(path), "--plant", "cqdc", "--duration", "0.2",
                     "--out", str(out)]) == 0
        metrics = (out / "metrics.json").read_text()
        assert str(path) in metrics and '"task": "yaw"' in metrics


def test_a_mesh_of_another_format_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ShapeError, match="not an OBJ or STL"):
        read_mesh(tmp_path / "egg.ply")


def test_a_goal_axis_is_read_into_the_scene_and_the_run(tmp_path: Path) -> None:
    """task.axis (any direction, normalized by the run) reaches RunConfig.goal_axis."""
    from crocoddyl_cqdc.cli.command import build_parser
    from crocoddyl_cqdc.cli.run import run_config, run_system

    text = (cq.systems.scenes.SCENE_DIR / "free_sphere.toml").read_text()
    path = write(tmp_path, text.replace("[task]", "[task]\naxis = [1.0, 2.0, 0.0]"))
    assert cq.load_system(path).spec.task.axis == (1.0, 2.0, 0.0)
    args = build_parser().parse_args(["run", "--scene", str(path), "--duration", "0.1"])
    run_system(args)
    assert run_config(args).goal_axis == (1.0, 2.0, 0.0)

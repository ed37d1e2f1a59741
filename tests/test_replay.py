"""Offline Meshcat replays: what the HTML embeds, and input checks.

The tests decode the drawing commands that meshcat embeds in the page
(base64 msgpack blobs) and compare them with Pinocchio, so they check what a
browser would show, without a browser.
"""

from __future__ import annotations

import base64
import html
import os
import re
from pathlib import Path
from typing import Any

import crocoddyl
import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.viz import replay, scene
from crocoddyl_cqdc.viz import write_replay
from crocoddyl_cqdc.viz.scene import arrow_length

STEPS = 7
VISUALS = f"/meshcat/{replay.ROOT}/visuals"
CONTACTS = f"/meshcat/{replay.ROOT}/contacts"


def _commands(path: Path) -> list[dict[str, Any]]:
    """The meshcat commands embedded in the HTML file at `path`, in order."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)",
                       path.read_text(encoding="utf-8"))
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in blobs]


def _tracks(commands: list[dict[str, Any]]) -> dict[str, dict[str, list[dict[str, Any]]]]:
    """Animation keys by node path, then by property ("position", ...)."""
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    return {
        clip["path"]: {track["name"].lstrip("."): track["keys"] for track in clip["clip"]["tracks"]}
        for clip in animation["animations"]
    }


def _key_pose(tracks: dict[str, list[dict[str, Any]]], k: int) -> pin.SE3:
    """The pose keyed at sample k (meshcat quaternions are x, y, z, w)."""
    quaternion = pin.Quaternion(np.array(tracks["quaternion"][k]["value"]))
    return pin.SE3(quaternion.toRotationMatrix(), np.array(tracks["position"][k]["value"]))


def meshcat_children(parent: int | None = None) -> list[int]:
    """Pids of the children of `parent` (default: this process) that run a meshcat server,
    zombies left out."""
    parent = os.getpid() if parent is None else parent
    children = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(line.split(":\t", 1) for line in status.read_text().splitlines()
                          if ":\t" in line)
            cmdline = (status.parent / "cmdline").read_bytes()
        except OSError:  # the process ended meanwhile
            continue
        if (int(fields["PPid"]) == parent and b"meshcat" in cmdline
                and not fields["State"].startswith("Z")):
            children.append(int(fields["Pid"]))
    return children


def _trajectory(system: cq.System, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random configurations around q0 (valid quaternions), at uneven times."""
    qs = np.array([pin.integrate(system.model, system.q0, 0.3 * rng.standard_normal(system.nv))
                   for _ in range(STEPS)])
    times = 0.5 + np.cumsum(rng.uniform(0.05, 0.2, STEPS))
    return qs, times


@pytest.fixture(scope="module")
def sphere_replay(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray, np.ndarray]:
    """A rotz_sphere replay with contact points and forces; its path, qs, times."""
    system = cq.load_system("rotz_sphere")
    qs, times = _trajectory(system, np.random.default_rng(1))
    n_pairs = len(system.pair_names)
    points = np.random.default_rng(2).uniform(-0.1, 0.1, (STEPS, n_pairs, 3))
    forces = np.random.default_rng(3).normal(size=(STEPS, n_pairs, 3))
    forces[2, 1] = 0.0  # an inactive contact
    path = tmp_path_factory.mktemp("replay") / "sphere.html"
    written = write_replay(system, qs, times, str(path), forces=forces, contact_points=points,
                           planned_forces=30.0 * forces, plans=np.stack([qs, qs], axis=1),
                           title="<sphere> & hand")
    assert written == path
    return path, points, forces


def test_page_is_standalone(sphere_replay: tuple[Path, np.ndarray, np.ndarray]) -> None:
    path = sphere_replay[0]
    page = path.read_text(encoding="utf-8")
    assert "<title>&lt;sphere&gt; &amp; hand</title>" in page
    assert "MeshCat.Viewer" in page and len(page) > 500_000  # the embedded three.js viewer
    # The only URLs (base64 has no ':') are the XHTML namespace of three.js and the
    # websocket of Viewer.connect(), which only the server's own page calls.
    urls = set(re.findall(r"[a-z]+://[^\s\"'`<>)]*", page))
    assert urls <= {"http://www.w3.org/1999/xhtml", "ws://${location.host}"}
    assert ".connect(" not in page.split("new MeshCat.Viewer", 1)[1]
    assert not re.search(r"<(script|link|img)[^>]*(src|href)=", page)
    assert not meshcat_children()


def test_meshes_are_embedded(sphere_replay: tuple[Path, np.ndarray, np.ndarray]) -> None:
    objects = {c["path"]: c["object"] for c in _commands(sphere_replay[0])
               if c["type"] == "set_object"}
    visual_model = cq.load_system("rotz_sphere").scene.visual_model
    for geometry in visual_model.geometryObjects:
        node = objects[f"{VISUALS}/{geometry.name}"]
        if geometry.meshPath.lower().endswith(".stl"):
            (mesh,) = node["geometries"]
            assert mesh["format"] == "stl"
            assert mesh["data"].data == Path(geometry.meshPath).read_bytes()
    assert visual_model.ngeoms > 20  # the hand's links, not only the object


def test_keys_match_geometry_placements(
    sphere_replay: tuple[Path, np.ndarray, np.ndarray],
) -> None:
    system = cq.load_system("rotz_sphere")
    qs, times = _trajectory(system, np.random.default_rng(1))  # as in the fixture
    tracks = _tracks(_commands(sphere_replay[0]))
    data, geometry_data = system.model.createData(), system.scene.visual_model.createData()
    for k in (0, 3, STEPS - 1):
        pin.updateGeometryPlacements(system.model, data, system.scene.visual_model,
                                     geometry_data, qs[k])
        for geometry, placement in zip(system.scene.visual_model.geometryObjects,
                                       geometry_data.oMg, strict=True):
            node = tracks[f"{VISUALS}/{geometry.name}"]
            assert [key["time"] for key in node["position"]] == pytest.approx(times - times[0])
            assert _key_pose(node, k).isApprox(placement, 1e-9), (geometry.name, k)


def test_forces_are_arrows_ending_at_contact_points(
    sphere_replay: tuple[Path, np.ndarray, np.ndarray],
) -> None:
    path, points, forces = sphere_replay
    tracks = _tracks(_commands(path))
    names = [name.split("/")[-1] for name in cq.load_system("rotz_sphere").pair_names]
    for i, name in enumerate(names):
        point, force = tracks[f"{CONTACTS}/{name}/point"], tracks[f"{CONTACTS}/{name}/force"]
        planned = tracks[f"{CONTACTS}/{name}/planned"]
        assert len(point["position"]) == len(force["scale"]) == STEPS
        for k in range(STEPS):
            assert point["position"][k]["value"] == pytest.approx(points[k, i])
            scale = force["scale"][k]["value"]
            if k == 2 and i == 1:
                assert max(scale) < 1e-6
                continue
            # One scale for both: the planned arrow is as long as a measured one of its size.
            assert planned["scale"][k]["value"][2] == pytest.approx(
                arrow_length(30.0 * np.linalg.norm(forces[k, i])))
            pose = _key_pose(force, k)
            tip = pose.act(np.array([0.0, 0.0, scale[2]]))
            assert scale == pytest.approx([1.0, 1.0, arrow_length(np.linalg.norm(forces[k, i]))])
            assert tip == pytest.approx(points[k, i], abs=1e-12)
            assert pose.rotation[:, 2] == pytest.approx(forces[k, i] / np.linalg.norm(forces[k, i]))


def test_an_off_axis_hinge_is_drawn_turning_about_its_point(tmp_path: Path) -> None:
    """The prism on a hinge 13 mm off its axis (tests/data/off_axis_prism.toml): at each
    hinge angle the object is drawn, its markings and its target set, at the object's
    frame turned about the hinge's line through the point (computed here from the
    file, not from the model's frames); the view is centred on the object's frame."""
    system = cq.load_system(Path(__file__).resolve().parent / "data" / "off_axis_prism.toml")
    spec = system.spec
    nominal = spec.nominal()
    axis = nominal.rotation @ np.array(spec.joint.axis)
    point = nominal.act(np.array(spec.joint.point))

    def turned(angle: float) -> pin.SE3:
        turn = pin.AngleAxis(angle, axis).toRotationMatrix()
        return pin.SE3(turn, point - turn @ point) * nominal

    angles = np.array([0.0, 0.8, -2.5])
    qs = np.repeat(system.q0[None], len(angles), axis=0)
    qs[:, system.object_q[0]] = angles
    commands = _commands(write_replay(system, qs, np.arange(len(angles), dtype=float),
                                      tmp_path / "off_axis.html", targets=angles + 1.0,
                                      fps=None))
    tracks = _tracks(commands)
    root = f"/meshcat/{replay.ROOT}"
    shape = pin.SE3(spec.object.rotation(), np.zeros(3))
    for k, angle in enumerate(angles):
        assert _key_pose(tracks[f"{VISUALS}/{system.scene.object_geometry}"], k).isApprox(
            turned(angle) * shape, 1e-9)
        assert _key_pose(tracks[f"{root}/markings"], k).isApprox(turned(angle), 1e-9)
        assert _key_pose(tracks[f"{root}/target"], k).isApprox(turned(angle + 1.0), 1e-9)
    (view,) = [np.array(c["matrix"]).reshape(4, 4).T for c in commands
               if c["type"] == "set_transform" and c["path"] == root]
    assert view[:3, :3] @ nominal.translation + view[:3, 3] == pytest.approx(np.zeros(3),
                                                                              abs=1e-7)


def test_free_flyer_replay_without_contacts(tmp_path: Path, free_sphere: cq.System,
                                            rng: np.random.Generator) -> None:
    qs, times = _trajectory(free_sphere, rng)
    qs[:, 3:7] *= 1.0 + 1e-5  # near-unit quaternions are normalized
    commands = _commands(write_replay(free_sphere, qs, times, tmp_path / "free.html"))
    tracks = _tracks(commands)
    assert not any(node.startswith(CONTACTS) for node in tracks)
    markings = f"/meshcat/{replay.ROOT}/markings"
    assert set(tracks) == {f"{VISUALS}/{g.name}" for g in free_sphere.scene.visual_model.geometryObjects} | {markings}
    object_joint = free_sphere.model.getJointId(free_sphere.scene.object_joint)
    object_id = free_sphere.scene.visual_model.getGeometryId(free_sphere.scene.object_geometry)
    data = free_sphere.model.createData()
    geometry_data = free_sphere.scene.visual_model.createData()
    for k in range(STEPS):
        q = pin.normalize(free_sphere.model, qs[k])
        pin.updateGeometryPlacements(free_sphere.model, data, free_sphere.scene.visual_model,
                                     geometry_data, q)
        node = tracks[f"{VISUALS}/{free_sphere.scene.object_geometry}"]
        assert _key_pose(node, k).isApprox(geometry_data.oMg[object_id], 1e-9)
        assert _key_pose(tracks[markings], k).isApprox(data.oMi[object_joint], 1e-9)


def test_server_is_killed_on_error(tmp_path: Path, rotz_sphere: cq.System,
                                   monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*args: object) -> None:
        assert meshcat_children(), "the meshcat server should be running here"
        raise RuntimeError("boom")

    monkeypatch.setattr(replay.HandScene, "load", fail)
    with pytest.raises(RuntimeError, match="boom"):
        write_replay(rotz_sphere, rotz_sphere.q0[None], np.zeros(1), tmp_path / "x.html")
    assert not meshcat_children()
    assert not (tmp_path / "x.html").exists()


def _with_entry(array: np.ndarray, index: tuple[int | slice, ...], value: object) -> np.ndarray:
    """A copy of `array` with `array[index] = value`."""
    array = array.copy()
    array[index] = value
    return array


BAD_INPUTS: dict[str, tuple[Any, str]] = {
    # name: (valid arguments -> bad overrides, pattern of the error message)
    "qs 1-D": (lambda a: {"qs": a["qs"][0]}, r"qs must have shape \(T, nq\)"),
    "qs wrong nq": (lambda a: {"qs": a["qs"][:, 1:]}, r"qs must have shape \(T, nq\)"),
    "qs empty": (lambda a: {"qs": a["qs"][:0]}, r"T >= 1"),
    "times wrong length": (lambda a: {"times": a["times"][:2]}, r"times must have shape \(3,\)"),
    "times repeated": (lambda a: {"times": np.array([0.0, 0.2, 0.2])},
                       r"strictly increasing.*times\[2\]"),
    "times decreasing": (lambda a: {"times": np.array([0.0, 0.2, 0.1])}, r"strictly increasing"),
    "times NaN": (lambda a: {"times": np.array([0.0, np.nan, 0.2])}, r"times has non-finite"),
    "qs NaN": (lambda a: {"qs": _with_entry(a["qs"], (1, 2), np.nan)}, r"qs has non-finite"),
    "quaternion not unit": (lambda a: {"qs": _with_entry(a["qs"], (0, slice(3, 7)), 0.9)},
                            r"quaternion whose norm is not 1"),
    "forces without points": (lambda a: {"forces": a["pairs"]}, r"pass contact_points too"),
    "points wrong pairs": (lambda a: {"contact_points": a["pairs"][:, :1]},
                           r"contact_points must have shape"),
    "forces wrong shape": (lambda a: {"contact_points": a["pairs"], "forces": a["pairs"][..., 0]},
                           r"forces must have shape"),
    "points inf": (lambda a: {"contact_points": a["pairs"] + np.inf},
                   r"contact_points has non-finite"),
}


@pytest.mark.parametrize("case", BAD_INPUTS)
def test_bad_input_raises(case: str, tmp_path: Path, free_sphere: cq.System) -> None:
    valid = {"qs": np.tile(free_sphere.q0, (3, 1)), "times": np.array([0.0, 0.1, 0.2]),
             "pairs": np.zeros((3, len(free_sphere.pair_names), 3))}
    bad, message = BAD_INPUTS[case]
    arguments = {"qs": valid["qs"], "times": valid["times"], **bad(valid)}
    with pytest.raises(ValueError, match=message):
        write_replay(free_sphere, path=tmp_path / "bad.html", **arguments)
    assert not (tmp_path / "bad.html").exists()


def test_arrow_lengths_stay_in_view() -> None:
    """A decade of force adds about `FORCE_DECADE`; a kilonewton is still a short arrow."""
    forces = np.array([0.0, 0.01, 0.1, 1.0, 10.0, 100.0, 1000.0])
    lengths = arrow_length(forces)
    assert lengths[0] == 0.0 and np.all(np.diff(lengths) > 0.0)
    assert np.diff(lengths[3:]) == pytest.approx(scene.FORCE_DECADE, rel=0.05)
    assert lengths[-1] < 0.07


def test_legend_ghost_and_help_are_in_the_page(
    sphere_replay: tuple[Path, np.ndarray, np.ndarray],
) -> None:
    """The force legend's labels, a wireframe ghost larger than the ball (it cannot
    z-fight with it), and the line that tells of ``?t=``."""
    path = sphere_replay[0]
    commands = _commands(path)
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    legend = f"/meshcat/{replay.ROOT}/legend"
    labels = {texture["text"] for node, obj in objects.items() if node.startswith(legend)
              for texture in obj.get("textures", [])}
    assert labels == {"1 N", "10 N", "100 N", "measured", "planned"}
    ghost = objects[f"/meshcat/{replay.ROOT}/ghost/object"]
    assert ghost["materials"][0]["wireframe"]
    ball = scene.object_extent(cq.load_system("rotz_sphere"))
    assert ghost["geometries"][0]["radius"] > 1.05 * ball
    assert html.escape(replay.HELP_LINE) in path.read_text(encoding="utf-8")


@pytest.mark.parametrize("contacts", ["fingertips", "whole_hand"])
def test_contact_points_are_the_models_pairs(contacts: str) -> None:
    """One witness point per pair of the model (the whole hand's 22 too, which the
    scene's collision pairs do not hold): a whole-hand run's replay failed on them."""
    system = cq.load_system("free_sphere", contacts)
    points = scene.contact_points(system, system.q0)
    assert points.shape == (len(system.pair_names), 3)
    model = cq.ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu))
    data = model.createData()
    model.calc(data, system.q0, np.zeros(system.nu))
    for point, contact in zip(points, data.contacts):  # coal's witness point on the object
        np.testing.assert_allclose(point, contact.point_object, atol=1e-6)

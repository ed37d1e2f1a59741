"""The scenes: dimensions, joint order, geometries, start configuration, gravity."""

import coal
import example_robot_data
import numpy as np
import pinocchio as pin
import pytest

from crocoddyl_cqdc.systems import SPECS, SYSTEM_NAMES, Scene, allegro, build_scene

FINGERTIPS = ("link_3.0_tip_0", "link_7.0_tip_0", "link_11.0_tip_0", "link_15.0_tip_0")
HAND_JOINTS = tuple(f"joint_{i}.0" for i in (0, 1, 2, 3, 12, 13, 14, 15, 4, 5, 6, 7, 8, 9, 10, 11))
MAX_PENETRATION = 2e-3
NEAR = 2e-2


@pytest.fixture(scope="module")
def allegro_robot() -> pin.RobotWrapper:
    return example_robot_data.load("allegro_right_hand")


@pytest.fixture(scope="module", params=SYSTEM_NAMES)
def scene(request: pytest.FixtureRequest) -> Scene:
    return build_scene(request.param)


@pytest.fixture(scope="module")
def free_sphere() -> Scene:
    return build_scene("free_sphere")


def geometry_placements(scene: Scene, q: np.ndarray) -> pin.GeometryData:
    data = scene.model.createData()
    geometry_data = scene.collision_model.createData()
    pin.updateGeometryPlacements(scene.model, data, scene.collision_model, geometry_data, q)
    return geometry_data


def signed_distance(scene: Scene, q: np.ndarray, first: str, second: str) -> float:
    """Signed distance between two collision geometries, straight from coal."""
    placements = geometry_placements(scene, q)
    ids = [scene.collision_model.getGeometryId(name) for name in (first, second)]
    shape_1, shape_2 = (scene.collision_model.geometryObjects[i].geometry for i in ids)
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    result = coal.DistanceResult()
    coal.distance(
        shape_1, placements.oMg[ids[0]], shape_2, placements.oMg[ids[1]], request, result
    )
    return result.min_distance


def contact_distances(scene: Scene, q: np.ndarray) -> dict[tuple[str, str], float]:
    """Signed distances of the collision pairs of the scene, from pin.computeDistances."""
    data = scene.model.createData()
    geometry_data = scene.collision_model.createData()
    pin.computeDistances(scene.model, data, scene.collision_model, geometry_data, q)
    names = [geometry.name for geometry in scene.collision_model.geometryObjects]
    return {
        (names[pair.first], names[pair.second]): result.min_distance
        for pair, result in zip(scene.collision_model.collisionPairs, geometry_data.distanceResults)
    }


def geometry_centre(scene: Scene, q: np.ndarray, name: str) -> np.ndarray:
    return geometry_placements(scene, q).oMg[scene.collision_model.getGeometryId(name)].translation


def test_dimensions(scene: Scene) -> None:
    expected = {"RotZ": (17, 17), "Free": (23, 22)}[scene.kind]
    assert (scene.model.nq, scene.model.nv) == expected
    assert scene.q0.shape == (scene.model.nq,)
    assert scene.hand_start_posture.shape == scene.hand_reset_posture.shape == (16,)
    assert scene.kind == ("Free" if scene.name.startswith("free") else "RotZ")


def test_object_joint_first_then_hand(scene: Scene, allegro_robot: pin.RobotWrapper) -> None:
    model = scene.model
    assert model.njoints == 18
    assert model.names[1] == scene.object_joint
    assert model.parents[1] == 0
    assert model.idx_qs[1] == model.idx_vs[1] == 0
    assert tuple(model.names[2:]) == HAND_JOINTS
    # The world frame is the hand base: hand joints are placed as in the ERD model.
    for name in HAND_JOINTS:
        hand_id = allegro_robot.model.getJointId(name)
        scene_id = model.getJointId(name)
        parent = allegro_robot.model.names[allegro_robot.model.parents[hand_id]]
        assert model.names[model.parents[scene_id]] == parent
        assert model.jointPlacements[scene_id].isApprox(allegro_robot.model.jointPlacements[hand_id])


def test_hand_collision_geometries_kept(scene: Scene, allegro_robot: pin.RobotWrapper) -> None:
    names = {geometry.name for geometry in scene.collision_model.geometryObjects}
    assert {geometry.name for geometry in allegro_robot.collision_model.geometryObjects} <= names
    assert allegro.FINGERTIP_GEOMETRIES == FINGERTIPS
    for name in FINGERTIPS:
        tip = scene.collision_model.geometryObjects[scene.collision_model.getGeometryId(name)]
        assert isinstance(tip.geometry, coal.Sphere)
        assert tip.geometry.radius == pytest.approx(0.012)


def test_object_geometry(scene: Scene) -> None:
    collision = scene.collision_model
    geometry = collision.geometryObjects[collision.getGeometryId(scene.object_geometry)]
    assert geometry.parentJoint == 1
    shape = geometry.geometry
    if scene.name.endswith("sphere"):
        assert isinstance(shape, coal.Sphere) and shape.radius == pytest.approx(0.06)
    elif scene.name == "rotz_cuboid":
        assert isinstance(shape, coal.Box) and np.allclose(shape.halfSide, 0.035)
    else:
        assert isinstance(shape, coal.Capsule)
        assert shape.radius == pytest.approx(0.02)
        assert shape.halfLength == pytest.approx(0.08)  # 0.20 m overall
        # The capsule lies perpendicular to the hinge axis.
        assert abs(geometry.placement.rotation[:, 2] @ np.array([0.0, 0.0, 1.0])) < 1e-12
    inertia = scene.model.inertias[1]
    assert inertia.mass == pytest.approx(1.0)
    assert np.allclose(inertia.inertia, 1e-3 * np.eye(3))


def test_contact_pairs(scene: Scene) -> None:
    others = FINGERTIPS + (("table_0",) if scene.kind == "Free" else ())
    assert scene.environment_geometries == (("table_0",) if scene.kind == "Free" else ())
    assert scene.contact_pairs == tuple((scene.object_geometry, other) for other in others)
    assert tuple(contact_distances(scene, scene.q0)) == scene.contact_pairs


def test_postures_in_pinocchio_order(scene: Scene) -> None:
    start = dict(zip(HAND_JOINTS, allegro.posture_vector(scene.hand_joint_names,
                                                         scene.spec.start_posture)))
    reset = dict(zip(HAND_JOINTS, scene.hand_reset_posture))
    expected_start = [
        0.2, 0.95, 1, 1,  # index
        0, 0.6, 1, 1,  # middle
        -0.2, 0.95, 1, 1,  # ring
        0.6, 1.95, 1, 1,  # thumb
    ] if scene.name != "rotz_valve" else [
        0, 0.97, 0.77, 0.70,
        0, 0.97, 0.77, 0.70,
        0, 0.97, 0.77, 0.70,
        1.05, 1.3, 0.82, 0.78,
    ]  # fmt: skip
    assert [start[f"joint_{i}.0"] for i in range(16)] == expected_start
    assert [reset[f"joint_{i}.0"] for i in range(16)] == [
        0.1, 1, 1, 1,
        0, 0.7, 1, 1,
        -0.1, 1, 1, 1,
        0.6, 1.9, 1, 1,
    ]  # fmt: skip
    assert allegro.FINGER_JOINT_NAMES == {
        "index": ("joint_0.0", "joint_1.0", "joint_2.0", "joint_3.0"),
        "middle": ("joint_4.0", "joint_5.0", "joint_6.0", "joint_7.0"),
        "ring": ("joint_8.0", "joint_9.0", "joint_10.0", "joint_11.0"),
        "thumb": ("joint_12.0", "joint_13.0", "joint_14.0", "joint_15.0"),
    }
    assert np.array_equal(scene.q0[-16:], scene.hand_start_posture)


def test_configurations_within_limits(scene: Scene) -> None:
    model = scene.model
    for q in (scene.q0, np.concatenate([scene.q0[:-16], scene.hand_reset_posture])):
        assert np.all(model.lowerPositionLimit <= q) and np.all(q <= model.upperPositionLimit)
        assert pin.isNormalized(model, q)


def test_q0_does_not_penetrate(scene: Scene) -> None:
    for (first, second), distance in contact_distances(scene, scene.q0).items():
        assert distance > -MAX_PENETRATION, (first, second, distance)
        assert signed_distance(scene, scene.q0, first, second) == pytest.approx(distance, abs=1e-9)


def test_q0_fingers_near_object(scene: Scene) -> None:
    distances = contact_distances(scene, scene.q0)
    near = [tip for tip in FINGERTIPS if distances[(scene.object_geometry, tip)] < NEAR]
    assert len(near) >= 2, distances


def test_palm_faces_plus_x(scene: Scene) -> None:
    """Curling the fingers from straight to the start posture moves the tips along +x."""
    model = scene.model
    straight = scene.q0.copy()
    straight[-16:] = np.clip(0.0, model.lowerPositionLimit[-16:], model.upperPositionLimit[-16:])
    for tip in FINGERTIPS[:3]:
        curl = geometry_centre(scene, scene.q0, tip) - geometry_centre(scene, straight, tip)
        assert curl[0] > 0.05


def test_gravity(scene: Scene) -> None:
    gravity = scene.model.gravity
    assert np.array_equal(gravity.angular, np.zeros(3))
    expected = {"RotZ": [-9.81, 0.0, 0.0], "Free": [9.81, 0.0, 0.0]}[scene.kind]
    assert np.array_equal(gravity.linear, expected)
    palm = geometry_centre(scene, scene.q0, "palm_link_0")
    obj = geometry_centre(scene, scene.q0, scene.object_geometry)
    if scene.kind == "RotZ":
        # Along the hinge axis, from the object down to the palm below it.
        data = scene.model.createData()
        pin.forwardKinematics(scene.model, data, scene.q0)
        hinge_axis = data.oMi[1].rotation[:, 2]
        assert np.allclose(np.cross(gravity.linear, hinge_axis), 0.0)
        assert gravity.linear @ (palm - obj) > 0
    else:
        # From the hand, through the sphere, to the table, along the table normal.
        table_id = scene.collision_model.getGeometryId("table_0")
        table = geometry_placements(scene, scene.q0).oMg[table_id]
        assert np.allclose(np.cross(gravity.linear, table.rotation[:, 2]), 0.0)
        assert gravity.linear @ (obj - palm) > 0
        assert gravity.linear @ (table.translation - obj) > 0


def test_free_sphere_rests_on_table(free_sphere: Scene) -> None:
    scene = free_sphere
    assert abs(signed_distance(scene, scene.q0, "sphere_0", "table_0")) < 1e-3
    # The whole hand is clear of the table.
    for geometry in scene.collision_model.geometryObjects:
        if geometry.name not in ("sphere_0", "table_0"):
            assert signed_distance(scene, scene.q0, geometry.name, "table_0") > 0.02, geometry.name
    # Pressing the sphere 5 mm into the table gives a signed distance of -5 mm.
    q = scene.q0.copy()
    q[:3] += 5e-3 * scene.model.gravity.linear / np.linalg.norm(scene.model.gravity.linear)
    assert contact_distances(scene, q)[("sphere_0", "table_0")] == pytest.approx(-5e-3, abs=1e-6)


def test_unknown_scene_raises() -> None:
    with pytest.raises(ValueError, match="rotz_banana") as error:
        build_scene("rotz_banana")
    assert all(name in str(error.value) for name in SYSTEM_NAMES)


def test_valve_low_reset_posture_passes_under_the_capsule() -> None:
    """The valve's first reset posture takes every finger link well below the capsule,
    at any hinge angle: more than 2 cm, beyond the MPC's smoothed-contact range (kappa =
    100 /m), so a finger passing under the valve is not planned to push it. The second
    posture holds the fingertips at the capsule's level, where they push its side."""
    scene = build_scene("rotz_valve")
    low, high = (allegro.posture_vector(scene.hand_joint_names, posture)
                 for posture in SPECS["rotz_valve"].reset_postures)
    hand = [g.name for g in scene.collision_model.geometryObjects if g.name != scene.object_geometry]
    for angle in np.linspace(0.0, np.pi, 13):
        q = np.concatenate([[angle], low])
        clearance = min(signed_distance(scene, q, scene.object_geometry, g) for g in hand)
        assert clearance > 0.02, (angle, clearance)
    centre = scene.spec.position[0]  # height of the hinge (the capsule's axis)
    radius = scene.collision_model.geometryObjects[
        scene.collision_model.getGeometryId(scene.object_geometry)].geometry.radius
    for tip in FINGERTIPS:
        height = geometry_centre(scene, np.concatenate([[0.0], high]), tip)[0]
        assert abs(height - centre) < radius, (tip, height)

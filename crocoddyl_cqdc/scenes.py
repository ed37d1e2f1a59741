"""The in-hand manipulation scenes of the paper, as Pinocchio models.

Each scene is an Allegro right hand with a fixed wrist (the 16 revolute joints
of ``example_robot_data.load("allegro_right_hand")``) and one object, whose
joint comes first, so that the object's coordinates lead ``q`` and ``v``.

Frame convention
----------------
The world frame is the base frame of the hand, ``palm_link`` of the
example-robot-data Allegro model:

- origin at the base of the middle finger, on the top edge of the palm (the
  palm collision box spans ``z`` from -0.095 m to 0 and ``x`` from -0.030 m to
  0.011 m);
- ``+z`` along the extended fingers, from the wrist to the fingertips;
- ``+x`` the palm normal: the side the palm faces, towards which the fingers
  curl (at the start posture the fingertips are at ``x`` ~ 0.083 m);
- ``+y`` towards the index finger and the thumb (the ring finger is at ``-y``).

The two kinds of scene differ in which way the palm faces, hence in gravity:

- ``"RotZ"``: palm up. Up is ``+x``, ``model.gravity`` is ``(-9.81, 0, 0)``
  (towards the palm). The object turns on a hinge along ``+x``, the palm
  normal; its joint coordinate is the yaw angle about the upward axis.
- ``"Free"``: palm down, over a 0.5 x 0.5 m table. Up is ``-x``,
  ``model.gravity`` is ``(9.81, 0, 0)`` (from the hand to the table). The
  sphere has a free-flyer joint (``q = [position, quaternion xyzw]``) and
  rests on the table top.

At its nominal pose an object's frame has its ``z`` axis up (the hinge axis in
RotZ) and its ``y`` axis along ``+y``. The nominal positions are the authors':
in their Drake scenes the hand is turned by -90 deg (RotZ) or +90 deg (Free)
about the world ``y`` axis, and its root frame lies 0.095 m below
``palm_link`` (at the wrist end of the palm), so their sphere at
(-0.06, 0, 0.072) in the RotZ world is at (0.072, 0, -0.035) here.

Joint limits: the authors' thumb postures need ``joint_13.0`` up to 1.95 rad,
and their hand model allows 2.0 rad where example-robot-data has 1.163 rad;
the scenes use the authors' limit, ``THUMB_JOINT_13_UPPER_LIMIT``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import example_robot_data
import numpy as np
import pinocchio as pin

SCENE_NAMES = ("rotz_sphere", "rotz_cuboid", "rotz_valve", "free_sphere")

def _urdf_dir() -> Path:
    """`urdf/` inside the installed package, or at the root of a source tree."""
    installed = Path(__file__).resolve().parent / "urdf"
    return installed if installed.is_dir() else Path(__file__).resolve().parent.parent / "urdf"


URDF_DIR = _urdf_dir()

GRAVITY = 9.81

FINGER_JOINT_NAMES: dict[str, tuple[str, ...]] = {
    finger: tuple(f"joint_{4 * k + i}.0" for i in range(4))
    for k, finger in enumerate(("index", "middle", "ring", "thumb"))
}
"""Joints 0..3 of each finger, from the palm to the fingertip."""

FINGERTIP_GEOMETRIES = (
    "link_3.0_tip_0",
    "link_7.0_tip_0",
    "link_11.0_tip_0",
    "link_15.0_tip_0",
)
"""Fingertip spheres (radius 12 mm) of the index, middle, ring and thumb."""

START_POSTURE = {
    "index": (0.2, 0.95, 1.0, 1.0),
    "middle": (0.0, 0.6, 1.0, 1.0),
    "ring": (-0.2, 0.95, 1.0, 1.0),
    "thumb": (0.6, 1.95, 1.0, 1.0),
}
"""The authors' start posture, joints 0..3 of each finger."""

VALVE_START_POSTURE = {
    "index": (0.0, 0.97, 0.77, 0.70),
    "middle": (0.0, 0.97, 0.77, 0.70),
    "ring": (0.0, 0.97, 0.77, 0.70),
    "thumb": (1.05, 1.3, 0.82, 0.78),
}
"""The authors' start posture for the valve: the capsule between thumb and fingers."""

RESET_POSTURE = {
    "index": (0.1, 1.0, 1.0, 1.0),
    "middle": (0.0, 0.7, 1.0, 1.0),
    "ring": (-0.1, 1.0, 1.0, 1.0),
    "thumb": (0.6, 1.9, 1.0, 1.0),
}
"""The authors' finger reset posture, joints 0..3 of each finger."""

THUMB_JOINT_13_UPPER_LIMIT = 2.0

# Nominal object orientations, +90 deg (RotZ) and -90 deg (Free) about y:
# the object's z axis (the columns are its axes) up, its y axis along +y.
_ROTATION = {
    "RotZ": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "Free": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}


@dataclass(frozen=True, eq=False)
class Scene:
    """A hand-object system; geometry names are those of `collision_model`.

    `contact_pairs` are also the collision pairs of `collision_model`, in the
    same order, so `pin.computeDistances` returns their signed distances.
    """

    name: str
    kind: str  # "RotZ" or "Free"
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    object_joint: str
    object_geometry: str
    fingertip_geometries: tuple[str, ...]
    environment_geometries: tuple[str, ...]
    contact_pairs: tuple[tuple[str, str], ...]
    q0: np.ndarray
    hand_start_posture: np.ndarray
    hand_reset_posture: np.ndarray
    finger_joint_names: dict[str, tuple[str, ...]]


class _Spec(NamedTuple):
    kind: str
    urdf: str
    object_joint: str  # the URDF's hinge (RotZ), or the name given to the free flyer (Free)
    position: tuple[float, float, float]  # nominal position of the object's frame


_SPECS = {
    "rotz_sphere": _Spec("RotZ", "sphere_hinge.urdf", "sphere_hinge", (0.072, 0.0, -0.035)),
    "rotz_cuboid": _Spec("RotZ", "cuboid_hinge.urdf", "cuboid_hinge", (0.073, 0.0, -0.035)),
    "rotz_valve": _Spec("RotZ", "valve_hinge.urdf", "valve_hinge", (0.110, 0.0, -0.015)),
    "free_sphere": _Spec("Free", "free_sphere.urdf", "sphere_freeflyer", (0.072, 0.0, -0.035)),
}


class _Models(NamedTuple):
    model: pin.Model
    collision: pin.GeometryModel
    visual: pin.GeometryModel


def _load(
    urdf: str, root_joint: pin.JointModel | None = None, root_joint_name: str = ""
) -> _Models:
    return _Models(
        *pin.buildModelsFromUrdf(
            str(URDF_DIR / urdf), root_joint=root_joint, root_joint_name=root_joint_name
        )
    )


def _only_geometry(models: _Models) -> pin.GeometryObject:
    (geometry,) = models.collision.geometryObjects
    return geometry


def _append(parent: _Models, child: _Models, placement: pin.SE3) -> _Models:
    """Attach `child` to the universe of `parent` at `placement`."""
    model, collision = pin.appendModel(
        parent.model, child.model, parent.collision, child.collision, 0, placement
    )
    _, visual = pin.appendModel(
        parent.model, child.model, parent.visual, child.visual, 0, placement
    )
    return _Models(model, collision, visual)


def _hand_posture(joint_names: list[str], posture: dict[str, tuple[float, ...]]) -> np.ndarray:
    """Finger-wise `posture` as a vector in the order of `joint_names`."""
    value = {
        joint: angle
        for finger, joints in FINGER_JOINT_NAMES.items()
        for joint, angle in zip(joints, posture[finger], strict=True)
    }
    return np.array([value[joint] for joint in joint_names])


def build_scene(name: str) -> Scene:
    """Build one of `SCENE_NAMES`, with `q0` = nominal object pose + start posture."""
    if name not in _SPECS:
        raise ValueError(f"unknown scene {name!r}; valid scenes: {', '.join(SCENE_NAMES)}")
    spec = _SPECS[name]
    nominal = pin.SE3(_ROTATION[spec.kind], np.array(spec.position))
    if spec.kind == "RotZ":  # the hinge base at the nominal pose, the hinge angle 0
        world = _Models(pin.Model(), pin.GeometryModel(), pin.GeometryModel())
        obj = _append(world, _load(spec.urdf), nominal)
        q_object = np.zeros(1)
    else:
        obj = _load(spec.urdf, pin.JointModelFreeFlyer(), spec.object_joint)
        q_object = pin.SE3ToXYZQUAT(nominal)

    object_geometry = _only_geometry(obj)

    robot = example_robot_data.load("allegro_right_hand")
    hand = _Models(robot.model, robot.collision_model, robot.visual_model)
    models = _append(obj, hand, pin.SE3.Identity())

    up = nominal.rotation[:, 2]
    environment: tuple[str, ...] = ()
    if spec.kind == "Free":
        table = _load("table.urdf")
        table_geometry = _only_geometry(table)
        depth = object_geometry.geometry.radius + table_geometry.geometry.halfSide[2]
        table_centre = nominal.translation - depth * up  # the sphere on the table top
        models = _append(models, table, pin.SE3(nominal.rotation, table_centre))
        environment = (table_geometry.name,)

    model, collision, visual = models
    model.gravity = pin.Motion(-GRAVITY * up, np.zeros(3))
    thumb_13 = model.idx_qs[model.getJointId("joint_13.0")]
    model.upperPositionLimit[thumb_13] = THUMB_JOINT_13_UPPER_LIMIT

    contact_pairs = tuple(
        (object_geometry.name, other) for other in FINGERTIP_GEOMETRIES + environment
    )
    # appendModel paired every geometry of the parent with every one of the child.
    collision.removeAllCollisionPairs()
    for pair in contact_pairs:
        collision.addCollisionPair(
            pin.CollisionPair(*(collision.getGeometryId(name) for name in pair))
        )

    hand_joints = list(robot.model.names[1:])
    start = _hand_posture(hand_joints, VALVE_START_POSTURE if name == "rotz_valve" else START_POSTURE)
    return Scene(
        name=name,
        kind=spec.kind,
        model=model,
        collision_model=collision,
        visual_model=visual,
        object_joint=spec.object_joint,
        object_geometry=object_geometry.name,
        fingertip_geometries=FINGERTIP_GEOMETRIES,
        environment_geometries=environment,
        contact_pairs=contact_pairs,
        q0=np.concatenate([q_object, start]),
        hand_start_posture=start,
        hand_reset_posture=_hand_posture(hand_joints, RESET_POSTURE),
        finger_joint_names=dict(FINGER_JOINT_NAMES),
    )

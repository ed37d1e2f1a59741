"""In-hand manipulation scenes as Pinocchio models, each from one `SceneSpec`.

A scene is an Allegro right hand with a fixed wrist (the 16 revolute joints
of ``example_robot_data.load("allegro_right_hand")``) and one object, whose
joint comes first, so that the object's coordinates lead ``q`` and ``v``.
A specification is a scene file (TOML, `crocoddyl_cqdc.systems.scene_file`,
docs/scenes.md): the paper's four systems are the files of `SCENE_DIR`,
`SPECS` by name; `scene_spec` reads a name or a path.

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
  (towards the palm). The object turns on a hinge (by default along ``+x``,
  the palm normal, through its centre of mass; the file may give another
  point); its joint coordinate is the angle about the hinge.
- ``"Free"``: palm down, over a 0.5 x 0.5 m table. Up is ``-x``,
  ``model.gravity`` is ``(9.81, 0, 0)`` (from the hand to the table). The
  object has a free-flyer joint (``q = [position, quaternion xyzw]``) and
  rests on the table top.

At its nominal pose an object's frame has its ``z`` axis up and its ``y``
axis along ``+y`` (turned further by the file's ``pose.rpy``). The nominal positions are the authors':
in their Drake scenes the hand is turned by -90 deg (RotZ) or +90 deg (Free)
about the world ``y`` axis, and its root frame lies 0.095 m below
``palm_link`` (at the wrist end of the palm), so their sphere at
(-0.06, 0, 0.072) in the RotZ world is at (0.072, 0, -0.035) here.

Joint limits: ``joint_13.0``'s upper limit is raised to the authors'
``allegro.THUMB_JOINT_13_UPPER_LIMIT``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

import coal
import example_robot_data
import numpy as np
import pinocchio as pin

from . import allegro
from .postures import clear_posture, clearances, reaching_posture
from .scene_file import SceneFileError, read_scene_file
from .shapes import support
from .spec import NOMINAL_ROTATION, SceneSpec

GRAVITY = 9.81
SCENE_DIR = Path(__file__).resolve().parent.parent / "scenes"
"""The package's scene files: the paper's systems and the demos' objects, with their meshes."""

TABLE_SIZE = (0.5, 0.5, 0.02)
"""The table of a free object: a fixed box [m], its top under the object at its nominal pose."""
TABLE_COLOR = (0.87, 0.72, 0.53, 1.0)
MARKER_SIZE = (0.004, 0.02, 0.02)
"""The object's red marker [m]: a thin box on its surface along its +x, to see it turn."""
MARKER_COLOR = (0.8, 0.2, 0.2, 1.0)
COLLISION_COLOR = (0.9, 0.9, 0.9, 1.0)
HINGE_LIMIT = 1000.0
"""A hinge's angle limits [rad]: wide enough to be unbounded (a continuous joint would
take nq = 2 in Pinocchio)."""
HINGE_VELOCITY_LIMIT = 100.0
Z_AXIS = np.array([0.0, 0.0, 1.0])

SYSTEM_NAMES = ("rotz_sphere", "rotz_cuboid", "rotz_valve", "free_sphere")
"""The systems of the paper: three objects on a hinge (RotZ) and a free sphere."""
SCENE_NAMES = tuple(sorted(path.stem for path in SCENE_DIR.glob("*.toml")))
"""Every scene file of the package by name: the paper's systems and the demos' objects."""


def scene_spec(name_or_path: str | Path) -> SceneSpec:
    """The specification of a scene of `SCENE_NAMES`, or of a scene file's path (``.toml``).

    Raises ValueError for an unknown name, `scene_file.SceneFileError` for a bad file.
    """
    text = str(name_or_path)
    if text in SPECS:
        return SPECS[text]
    if text in SCENE_NAMES:
        path = SCENE_DIR / f"{text}.toml"
    elif text.endswith(".toml") or Path(text).is_file():
        path = Path(text)
    else:
        raise ValueError(f"unknown system {text!r}; valid systems: {', '.join(SCENE_NAMES)}, "
                         "or a scene file (.toml)")
    return _read(path, path.stat().st_mtime_ns if path.is_file() else 0)


@lru_cache(maxsize=16)
def _read(path: Path, modified: int) -> SceneSpec:
    """A file's spec, read again when the file changes (a run asks for it many times; its
    mesh is not watched)."""
    return read_scene_file(path)


def scene_name(name_or_path: str | Path) -> str:
    """The system's name: a scene's own, or a file's stem."""
    return Path(str(name_or_path)).stem


@dataclass(frozen=True, eq=False)
class Scene:
    """A hand-object system; geometry names are those of `collision_model`.

    `contact_pairs` are also the collision pairs of `collision_model`, in the
    same order, so `pin.computeDistances` returns their signed distances.
    """

    name: str
    spec: SceneSpec
    model: pin.Model
    collision_model: pin.GeometryModel
    visual_model: pin.GeometryModel
    object_geometry: str
    environment_geometries: tuple[str, ...]
    contact_pairs: tuple[tuple[str, str], ...]
    hand_joint_names: tuple[str, ...]  # in the order of the hand's coordinates
    q0: np.ndarray

    @property
    def kind(self) -> str:
        return self.spec.kind

    @property
    def object_joint(self) -> str:
        return self.spec.object_joint

    @property
    def hand_start_posture(self) -> np.ndarray:
        """The start posture (``q0``'s hand joints) in the order of `hand_joint_names`."""
        return self.q0[self.q0.size - allegro.N_JOINTS:].copy()

    @property
    def hand_reset_posture(self) -> np.ndarray:
        """The hand's finger reset posture (`allegro.RESET_POSTURE`) as a 16-vector;
        the MPC's reset reference is the spec's `reset_postures`."""
        return allegro.posture_vector(self.hand_joint_names, allegro.RESET_POSTURE)


class _Models(NamedTuple):
    model: pin.Model
    collision: pin.GeometryModel
    visual: pin.GeometryModel


def _color(rgba: tuple[float, ...]) -> np.ndarray:
    """A colour as URDF materials give it to Pinocchio (single precision)."""
    return np.asarray(rgba, dtype=np.float32).astype(float)


def _geometry(name: str, joint: int, frame: int, placement: pin.SE3,
              shape: coal.CollisionGeometry, color: tuple[float, ...] | None) -> pin.GeometryObject:
    """A collision geometry (`color` None: Pinocchio's grey) or a visual one of `color`."""
    geometry = pin.GeometryObject(name, joint, frame, placement, shape)
    geometry.meshColor = np.array(COLLISION_COLOR) if color is None else _color(color)
    geometry.overrideMaterial = color is not None
    return geometry


def _object_models(spec: SceneSpec) -> _Models:
    """The object alone: its joint at the universe, its body, collision and visual shapes."""
    obj = spec.object
    model, collision, visual = pin.Model(), pin.GeometryModel(), pin.GeometryModel()
    if spec.free_object:
        joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(),
                               spec.object_joint)
        joint_frame = model.addJointFrame(joint)
        body_placement = pin.SE3.Identity()
    else:
        base = model.addBodyFrame("hinge_base", 0, pin.SE3.Identity(), 0)
        # The hinge frame at the hinge point, its z along the axis: the object frame turned
        # so, unless it already is. The body (object) frame is that placement undone, so
        # that the object's frame is the base's at angle 0 and the hinge turns it about
        # the point; the inertia and the shapes, placed on the body, follow.
        axis = np.array(spec.joint.axis) / np.linalg.norm(spec.joint.axis)
        turn = (np.eye(3) if np.array_equal(axis, Z_AXIS)
                else pin.Quaternion.FromTwoVectors(Z_AXIS, axis).toRotationMatrix())
        hinge = pin.SE3(turn, np.array(spec.joint.point))
        joint = model.addJoint(0, pin.JointModelRZ(), hinge, spec.object_joint,
                               np.zeros(1), np.full(1, HINGE_VELOCITY_LIMIT),
                               np.full(1, -HINGE_LIMIT), np.full(1, HINGE_LIMIT))
        joint_frame = model.addJointFrame(joint, base)
        body_placement = hinge.inverse()
    inertia = pin.Inertia(obj.mass, np.zeros(3), np.array(obj.inertia))
    model.appendBodyToJoint(joint, inertia, body_placement)
    body = model.addBodyFrame(obj.name, joint, body_placement, joint_frame)
    shape_placement = body_placement * pin.SE3(obj.rotation(), np.zeros(3))
    for models, color in ((collision, None), (visual, obj.color)):
        models.addGeometryObject(_geometry(f"{obj.name}_0", joint, body, shape_placement,
                                           obj.geometry(), color))
    if obj.marker:
        reach = support(obj.geometry(), obj.rotation().T[:, 0])
        visual.addGeometryObject(_geometry(
            f"{obj.name}_1", joint, body, body_placement * pin.SE3(np.eye(3), np.array([reach, 0, 0])),
            coal.Box(*MARKER_SIZE), MARKER_COLOR))
    return _Models(model, collision, visual)


def _table_models() -> _Models:
    model, collision, visual = pin.Model(), pin.GeometryModel(), pin.GeometryModel()
    frame = model.addBodyFrame("table", 0, pin.SE3.Identity(), 0)
    for models, color in ((collision, None), (visual, TABLE_COLOR)):
        models.addGeometryObject(_geometry("table_0", 0, frame, pin.SE3.Identity(),
                                           coal.Box(*TABLE_SIZE), color))
    return _Models(model, collision, visual)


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


def build_scene(name: str, spec: SceneSpec | None = None) -> Scene:
    """The scene `name` (its spec `scene_spec(name)` unless given), with `q0` = nominal
    object pose + start posture."""
    spec = scene_spec(name) if spec is None else spec
    nominal = spec.nominal()
    if spec.free_object:
        obj = _object_models(spec)
        q_object = pin.SE3ToXYZQUAT(nominal)
    else:  # the hinge base at the nominal pose, the hinge angle 0
        world = _Models(pin.Model(), pin.GeometryModel(), pin.GeometryModel())
        obj = _append(world, _object_models(spec), nominal)
        q_object = np.zeros(1)

    object_geometry = _only_geometry(obj)

    robot = example_robot_data.load("allegro_right_hand")
    hand = _Models(robot.model, robot.collision_model, robot.visual_model)
    models = _append(obj, hand, pin.SE3.Identity())

    up = NOMINAL_ROTATION[spec.kind][:, 2]
    environment: tuple[str, ...] = ()
    if spec.table:
        table = _table_models()
        table_geometry = _only_geometry(table)
        # The object's lowest point on the table top.
        shape_rotation = nominal.rotation @ spec.object.rotation()
        depth = (support(object_geometry.geometry, -shape_rotation.T @ up)
                 + table_geometry.geometry.halfSide[2])
        table_centre = nominal.translation - depth * up
        models = _append(models, table, pin.SE3(NOMINAL_ROTATION[spec.kind], table_centre))
        environment = (table_geometry.name,)

    model, collision, visual = models
    model.gravity = pin.Motion(-GRAVITY * up, np.zeros(3))
    thumb_13 = model.idx_qs[model.getJointId("joint_13.0")]
    model.upperPositionLimit[thumb_13] = allegro.THUMB_JOINT_13_UPPER_LIMIT

    contact_pairs = tuple(
        (object_geometry.name, other) for other in allegro.FINGERTIP_GEOMETRIES + environment
    )
    # appendModel paired every geometry of the parent with every one of the child.
    collision.removeAllCollisionPairs()
    for pair in contact_pairs:
        collision.addCollisionPair(
            pin.CollisionPair(*(collision.getGeometryId(geometry) for geometry in pair))
        )

    hand_joints = tuple(robot.model.names[1:])
    hand_q = np.arange(q_object.size, model.nq)
    hand_v = np.arange(model.nv - allegro.N_JOINTS, model.nv)
    posture = allegro.START_POSTURE if spec.start_posture is None else spec.start_posture
    nominal_q = np.concatenate([q_object, allegro.posture_vector(hand_joints, posture)])
    palm = clearances(model, collision, object_geometry.name, hand_v, nominal_q)["palm"]
    if palm < 0.0:  # no finger posture can clear it
        raise SceneFileError(f"{spec.source}: pose.position: the object intersects the palm "
                             f"by {-palm * 1e3:.1f} mm at the start")
    try:
        if spec.start_posture is None:  # one chosen: every fingertip near the object
            q0 = reaching_posture(model, collision, object_geometry.name, nominal_q, hand_q,
                                  hand_v)
        else:  # the given one, moved the least so that no hand body penetrates the object
            q0 = clear_posture(model, collision, object_geometry.name, nominal_q, hand_q, hand_v)
    except ValueError as error:
        raise SceneFileError(f"{spec.source}: hand.start: {error}") from None
    return Scene(
        name=name,
        spec=spec,
        model=model,
        collision_model=collision,
        visual_model=visual,
        object_geometry=object_geometry.name,
        environment_geometries=environment,
        contact_pairs=contact_pairs,
        hand_joint_names=hand_joints,
        q0=q0,
    )


SPECS: dict[str, SceneSpec] = {name: read_scene_file(SCENE_DIR / f"{name}.toml")
                               for name in SYSTEM_NAMES}
"""The specifications of `SYSTEM_NAMES`, read from their files."""

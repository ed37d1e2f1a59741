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

Joint limits: ``joint_13.0``'s upper limit is raised to the authors'
``allegro.THUMB_JOINT_13_UPPER_LIMIT``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, NamedTuple

import example_robot_data
import numpy as np
import pinocchio as pin

from ..control.params import ContactControllerParams
from ..planning.config import MPCConfig
from . import allegro
from .allegro import Posture
from .postures import clear_posture

GRAVITY = 9.81


def _urdf_dir() -> Path:
    """`urdf/` inside the installed package, or at the root of a source tree."""
    installed = Path(__file__).resolve().parent.parent / "urdf"
    return installed if installed.is_dir() else Path(__file__).resolve().parents[2] / "urdf"


URDF_DIR = _urdf_dir()

# Nominal object orientations, +90 deg (RotZ) and -90 deg (Free) about y:
# the object's z axis (the columns are its axes) up, its y axis along +y.
_ROTATION = {
    "RotZ": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "Free": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}


SceneKind = Literal["RotZ", "Free"]


@dataclass(frozen=True)
class SceneSpec:
    """Everything that makes one system differ from another, in one block.

    `kind` says which way the palm faces and what holds the object: "RotZ",
    palm up, the object on a hinge; "Free", palm down, the object free on a
    table (`free_object`, `table`). `start_posture` is the authors'; ``q0``
    moves it the least that keeps every hand body `postures.CLEARANCE` from
    the object. `reset_postures` is the MPC's finger reset reference: one
    posture (held), or two between which each finger oscillates with
    `reset_phases` over `reset_period_steps` MPC steps. A reset posture may
    reach into the object: the reset cost then pulls a lifted finger back
    onto it (the spheres', by up to 9 mm).
    `mpc` and `contact` are the system's MPC and contact-controller
    settings: every run starts from them.
    """

    kind: SceneKind
    urdf: str
    object_joint: str  # the URDF's hinge, or the name given to the free flyer
    position: tuple[float, float, float]  # nominal position of the object's frame
    start_posture: Posture
    u_bound: float  # bound on each commanded joint displacement per step [rad]
    reset_postures: tuple[Posture, ...] = (allegro.RESET_POSTURE,)
    reset_phases: Mapping[str, float] = field(default_factory=dict)
    reset_period_steps: int = 0
    mpc: MPCConfig = MPCConfig()
    contact: ContactControllerParams = ContactControllerParams()

    @property
    def free_object(self) -> bool:
        """Whether the object has a free-flyer joint (else a hinge)."""
        return self.kind == "Free"

    @property
    def table(self) -> bool:
        """Whether the scene has a table: a free object rests on one."""
        return self.free_object


SPECS: dict[str, SceneSpec] = {
    # The spheres sit 0.2 mm farther from the palm than the authors' 0.072 m: 1.1 mm clear.
    "rotz_sphere": SceneSpec("RotZ", "sphere_hinge.urdf", "sphere_hinge", (0.0722, 0.0, -0.035),
                             start_posture=allegro.START_POSTURE, u_bound=0.05),
    "rotz_cuboid": SceneSpec("RotZ", "cuboid_hinge.urdf", "cuboid_hinge", (0.073, 0.0, -0.035),
                             start_posture=allegro.START_POSTURE, u_bound=0.05),
    # The capsule between the thumb and the fingers. Each finger oscillates
    # between a posture below the capsule (fingertips ~28 mm clear of it, beyond
    # the smoothed model's reach) and one at its level, where it pushes.
    "rotz_valve": SceneSpec(
        "RotZ", "valve_hinge.urdf", "valve_hinge", (0.110, 0.0, -0.015),
        start_posture={"index": (0.0, 0.97, 0.77, 0.70), "middle": (0.0, 0.97, 0.77, 0.70),
                       "ring": (0.0, 0.97, 0.77, 0.70), "thumb": (1.05, 1.3, 0.82, 0.78)},
        u_bound=0.05,
        reset_postures=(
            {"index": (0.0, 0.13, 1.7, 1.07), "middle": (0.0, 0.13, 1.7, 1.07),
             "ring": (0.0, 0.13, 1.7, 1.07), "thumb": (0.34, 1.38, 1.45, 1.47)},
            {"index": (0.0, 1.07, 0.77, 0.25), "middle": (0.0, 1.07, 0.77, 0.25),
             "ring": (0.0, 1.07, 0.77, 0.25), "thumb": (1.05, 1.3, 0.82, 0.57)},
        ),
        reset_phases={"index": 0.0, "middle": np.pi / 2, "ring": np.pi, "thumb": 3 * np.pi / 2},
        reset_period_steps=100,
        # The valve turns by the plan's pushing set-points: q_d starts each plan on
        # the set-point, which holds the squeeze itself (no feed-forward) with an
        # offset up to the input bound.
        contact=ContactControllerParams(qd_reference="setpoint", qd_anchor=True,
                                        feedforward=False, max_offset=0.05)),
    # The authors' SO(3) task: 2 BoxDDP iterations, orientation weights 50 / 1e3
    # (terminal), W_r 3e-2 / 3 / 3e3. The position weights 3e3 / 6e4 keep the
    # rolling sphere near its start (the authors damped the object instead).
    # The floored regularization keeps the second iteration's step short enough
    # for its line search; th_stop skips it when the first one suffices.
    "free_sphere": SceneSpec(
        "Free", "free_sphere.urdf", "sphere_freeflyer", (0.0722, 0.0, -0.035),
        start_posture=allegro.START_POSTURE, u_bound=0.2,
        mpc=MPCConfig(iterations=2, regularization=2.0, regularization_min=2.0, th_stop=500.0,
                      object_weight=(3e3,) * 3 + (50.0,) * 3,
                      object_terminal_weight=(6e4,) * 3 + (1e3,) * 3,
                      reset_weight=3e-2, reset_weight_late=3.0, reset_terminal_weight=3e3)),
}

SYSTEM_NAMES = tuple(SPECS)
"""The systems of the paper: three objects on a hinge (RotZ) and a free sphere."""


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


def build_scene(name: str) -> Scene:
    """Build one of `SYSTEM_NAMES`, with `q0` = nominal object pose + start posture."""
    if name not in SPECS:
        raise ValueError(f"unknown system {name!r}; valid systems: {', '.join(SYSTEM_NAMES)}")
    spec = SPECS[name]
    nominal = pin.SE3(_ROTATION[spec.kind], np.array(spec.position))
    if spec.free_object:
        obj = _load(spec.urdf, pin.JointModelFreeFlyer(), spec.object_joint)
        q_object = pin.SE3ToXYZQUAT(nominal)
    else:  # the hinge base at the nominal pose, the hinge angle 0
        world = _Models(pin.Model(), pin.GeometryModel(), pin.GeometryModel())
        obj = _append(world, _load(spec.urdf), nominal)
        q_object = np.zeros(1)

    object_geometry = _only_geometry(obj)

    robot = example_robot_data.load("allegro_right_hand")
    hand = _Models(robot.model, robot.collision_model, robot.visual_model)
    models = _append(obj, hand, pin.SE3.Identity())

    up = nominal.rotation[:, 2]
    environment: tuple[str, ...] = ()
    if spec.table:
        table = _load("table.urdf")
        table_geometry = _only_geometry(table)
        depth = object_geometry.geometry.radius + table_geometry.geometry.halfSide[2]
        table_centre = nominal.translation - depth * up  # the sphere on the table top
        models = _append(models, table, pin.SE3(nominal.rotation, table_centre))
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
    nominal_q = np.concatenate([q_object, allegro.posture_vector(hand_joints, spec.start_posture)])
    hand_q = np.arange(q_object.size, model.nq)
    hand_v = np.arange(model.nv - allegro.N_JOINTS, model.nv)
    # The authors' start posture, moved the least so that no hand body penetrates the object.
    q0 = clear_posture(model, collision, object_geometry.name, nominal_q, hand_q, hand_v)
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

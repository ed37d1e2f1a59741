"""The specification of a scene: the object, its joint, the hand's start, the task, the settings.

A `SceneSpec` is what a scene file holds (`scene_file.read_scene_file`) and
all that `scenes.build_scene` needs; the model, the PyBullet plant and the
viewer are all built from it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import coal
import numpy as np
import pinocchio as pin

from ..control.params import ContactControllerParams
from ..planning.config import MPCConfig
from . import allegro
from .allegro import Posture
from .shapes import make_shape

# Nominal object orientations, +90 deg (RotZ) and -90 deg (Free) about y:
# the object's z axis (the columns are its axes) up, its y axis along +y.
NOMINAL_ROTATION = {
    "RotZ": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "Free": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
}

SceneKind = Literal["RotZ", "Free"]


@dataclass(frozen=True)
class ObjectSpec:
    """The object: its convex shape in its frame, its mass and inertia, its looks.

    `shape` is one of `shapes.SHAPES`; `radius`, `size` (a box's full sizes),
    `length` (a capsule's between its caps' centres, a cylinder's) and
    `vertices` (a mesh's, in its principal frame, from `mesh`) size it; `rpy`
    turns it in the object's frame (shapes run along z). `inertia` is about the
    centre of mass, in the object's frame. `marker` adds a red box on the
    surface along +x (`MARKER_SIZE`).
    """

    name: str
    shape: str
    mass: float
    inertia: tuple[tuple[float, float, float], ...]
    radius: float = 0.0
    size: tuple[float, ...] = ()
    length: float = 0.0
    mesh: Path | None = None
    vertices: tuple[tuple[float, float, float], ...] = ()
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    color: tuple[float, float, float, float] = (0.1, 0.5, 0.8, 0.9)
    marker: bool = True

    def geometry(self) -> coal.CollisionGeometry:
        """A new coal geometry of the shape, in its own frame."""
        return make_shape(self.shape, self.radius, self.size, self.length,
                          np.array(self.vertices) if self.vertices else None)

    def rotation(self) -> np.ndarray:
        """The shape's frame in the object's: `rpy`."""
        return pin.rpy.rpyToMatrix(*self.rpy) if any(self.rpy) else np.eye(3)


@dataclass(frozen=True)
class JointSpec:
    """How the object is held: "hinge" about `axis` through `point` (both in the object's
    nominal frame; the default point is its centre of mass, the frame's origin) with the
    PyBullet's `damping` [N m s/rad] (None: M_o / h, the model's quasi-dynamic
    resistance), or "free" on a table."""

    type: Literal["hinge", "free"]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    damping: float | None = None


@dataclass(frozen=True)
class TaskSpec:
    """The object's default task: "yaw" at `rate` [rad/s] about the vertical (a hinge:
    about its axis), or "goal", an SO(3) goal `angle` [rad] about `axis` (world frame;
    None: the vertical), held."""

    kind: Literal["yaw", "goal"]
    rate: float
    angle: float = np.pi / 2
    axis: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class SceneSpec:
    """Everything that makes one system differ from another, in one block: a scene file.

    `kind` says which way the palm faces and what holds the object: "RotZ",
    palm up, the object on a hinge; "Free", palm down, the object free on a
    table (`free_object`, `table`). `start_posture` is the hand's start
    (None: one chosen, `postures.reaching_posture`); ``q0`` moves it the least
    that keeps every hand body `postures.CLEARANCE` from the object.
    `reset_postures` is the MPC's finger reset reference: one posture (held),
    or two between which each finger oscillates with `reset_phases` over
    `reset_period_steps` MPC steps. A reset posture may reach into the
    object: the reset cost then pulls a lifted finger back onto it (the
    spheres', by up to 9 mm). `friction` is the model's and PyBullet's mu.
    `mpc` and `contact` are the system's MPC and contact-controller
    settings: every run starts from them. `source` is the file read.
    """

    kind: SceneKind
    object: ObjectSpec
    joint: JointSpec
    position: tuple[float, float, float]  # nominal position of the object's frame
    start_posture: Posture | None
    u_bound: float  # bound on each commanded joint displacement per step [rad]
    task: TaskSpec
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)  # from the nominal orientation
    friction: float = 1.0
    reset_postures: tuple[Posture, ...] = (allegro.RESET_POSTURE,)
    reset_phases: Mapping[str, float] = field(default_factory=dict)
    reset_period_steps: int = 0
    mpc: MPCConfig = MPCConfig()
    contact: ContactControllerParams = ContactControllerParams()
    source: Path | None = None

    @property
    def free_object(self) -> bool:
        """Whether the object has a free-flyer joint (else a hinge)."""
        return self.kind == "Free"

    @property
    def table(self) -> bool:
        """Whether the scene has a table: a free object rests on one."""
        return self.free_object

    @property
    def object_joint(self) -> str:
        """The object's joint: ``<object>_hinge`` or ``<object>_freeflyer``."""
        return f"{self.object.name}_{'freeflyer' if self.free_object else 'hinge'}"

    def nominal(self) -> pin.SE3:
        """The object's frame at its nominal pose."""
        rotation = NOMINAL_ROTATION[self.kind]
        if any(self.rpy):
            rotation = rotation @ pin.rpy.rpyToMatrix(*self.rpy)
        return pin.SE3(rotation, np.array(self.position))

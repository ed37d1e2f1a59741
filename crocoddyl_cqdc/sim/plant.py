"""The interface every plant meets: what a closed loop reads from and sends to it.

A plant is "the world" of a closed-loop run. Two kinds exist:

- a torque plant (`PlantInput.TORQUE`, e.g. PyBullet at 1 kHz) takes the 16
  hand joint torques for one step of ``dt`` seconds (clamped to its
  actuators' limit: ``last_torque`` holds what it applied); the low-level
  controller and the joint PD sit between it and the MPC, and read the
  hand's mass matrix, gravity torques and blocked directions from it
  (`TorquePlant`);
- a displacement plant (`PlantInput.DISPLACEMENT`, the CQDC model itself)
  takes the MPC's input directly: the commanded displacement of the hand
  joints over one step of ``dt`` seconds.

Conventions of `Observation`, shared by every plant and controller:

- ``q`` and ``v`` are in the system's (Pinocchio's) ordering: the object's
  coordinates first, then the 16 hand joints; a free object's ``v`` is its
  twist in its local frame (Pinocchio's free-flyer convention);
- ``tactile[i]`` is the force that fingertip ``i`` (index, middle, ring,
  thumb) exerts on the object, normal plus friction, in the world frame
  (the hand's base frame) [N]: the same sign convention as the MPC's
  planned forces.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from ..systems.allegro import N_FINGERS
from ..systems.kinematics import point_jacobian

if TYPE_CHECKING:
    from ..systems import System


class PlantInput(enum.Enum):
    TORQUE = "torque"
    DISPLACEMENT = "displacement"


@dataclass(frozen=True)
class Observation:
    """What the controllers see of the plant at time ``t`` [s]."""

    t: float
    q: np.ndarray  # (nq,)
    v: np.ndarray  # (nv,)
    tactile: np.ndarray  # (4, 3) [N]


@dataclass(frozen=True)
class FingertipContacts:
    """Per fingertip (index, middle, ring, thumb): the nearest points to the object.

    ``phi`` is the signed distance (inf beyond the plant's query distance);
    ``normal`` points from the object towards the fingertip; ``velocity`` is
    the fingertip's contact-point velocity relative to the object's point
    there (world frame), ``tangential_velocity`` its part orthogonal to the
    normal: the sliding velocity ``J_t v`` of the paper's slippage metric.
    """

    phi: np.ndarray  # (4,)
    point_on_finger: np.ndarray  # (4, 3)
    point_on_object: np.ndarray  # (4, 3)
    normal: np.ndarray  # (4, 3)
    velocity: np.ndarray  # (4, 3)
    tangential_velocity: np.ndarray  # (4, 3)

    @classmethod
    def found(cls, nearest: Mapping[int, tuple[float, np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray]]) -> FingertipContacts:
        """From what a plant's distance query found, per fingertip slot: ``(phi, point on
        the finger, point on the object, normal, relative velocity)``. A fingertip it did
        not find is at phi inf, nan points and normal, zero velocities."""
        phi = np.full(N_FINGERS, np.inf)
        on_finger = np.full((N_FINGERS, 3), np.nan)
        on_object = np.full((N_FINGERS, 3), np.nan)
        normal = np.full((N_FINGERS, 3), np.nan)
        velocity = np.zeros((N_FINGERS, 3))
        tangential = np.zeros((N_FINGERS, 3))
        for k, (distance, p_finger, p_object, n, v) in nearest.items():
            phi[k], on_finger[k], on_object[k], normal[k], velocity[k] = (
                distance, p_finger, p_object, n, v)
            tangential[k] = velocity[k] - (velocity[k] @ normal[k]) * normal[k]
        return cls(phi, on_finger, on_object, normal, velocity, tangential)


@dataclass(frozen=True)
class BodyContacts:
    """Per body of the hand (`allegro.BODIES`, in its order): whether it is within
    ``CONTACT_DISTANCE`` of the object, the force it exerts on the object (world) [N], and
    that force's moment about the object's task axis (`System.object_axis` through
    `System.object_origin`) [N m]: what turns the object and what resists it."""

    near: np.ndarray  # (B,) bool
    force: np.ndarray  # (B, 3)
    moment: np.ndarray  # (B,)


def axial_moments(system: System, q: np.ndarray, slots: list[int], points: list[np.ndarray],
                  forces: list[np.ndarray], bodies: int,
                  torques: list[np.ndarray] | None = None) -> np.ndarray:
    """(bodies,): per body slot, the moment about the object's task axis at ``q`` of the
    forces on the object at ``points`` (world), with pure ``torques`` if the engine
    reports them; ``slots[i]`` is the body of contact ``i``."""
    moment = np.zeros(bodies)
    if not slots:
        return moment
    axis, origin = system.object_axis, system.object_origin(q)
    torque = np.cross(np.asarray(points, dtype=float) - origin, np.asarray(forces, dtype=float))
    if torques is not None:
        torque += np.asarray(torques, dtype=float)
    np.add.at(moment, np.asarray(slots), torque @ axis)
    return moment


@runtime_checkable
class Plant(Protocol):
    """A simulated hand and object stepped by a closed loop."""

    dt: float
    input: PlantInput

    def reset(self, q: np.ndarray) -> Observation:
        """Put the plant at configuration ``q`` at rest, time 0."""
        ...

    def step(self, command: np.ndarray) -> Observation:
        """Advance by ``dt`` under ``command`` (16 torques or 16 displacements)."""
        ...

    def fingertip_contacts(self) -> FingertipContacts:
        """The fingertips' distances, points and sliding velocities after the last step."""
        ...

    def body_contacts(self) -> BodyContacts:
        """Which hand bodies touch the object after the last step, and their forces on it."""
        ...

    def divergence(self) -> str | None:
        """A one-line reason if the simulation has diverged, else None."""
        ...


@runtime_checkable
class TorquePlant(Plant, Protocol):
    """A plant driven by joint torques: what the joint PD and the disturbances need."""

    last_torque: np.ndarray  # (16,) the torques applied at the last step, after the clamp

    def hand_mass_matrix(self) -> np.ndarray:
        """(16, 16) joint-space inertia of the hand now."""
        ...

    def hand_gravity(self) -> np.ndarray:
        """(16,) joint torques that hold the hand against gravity now."""
        ...

    def blocked_directions(self, q: np.ndarray) -> np.ndarray:
        """(m, 16) one row ``J(p)' n`` per fingertip touching the object."""
        ...

    def apply_force(self, target: str, force: np.ndarray, torque: np.ndarray | None = None
                    ) -> None:
        """A world-frame force (and torque) on ``target`` for the next step."""
        ...


def clamped_torque(tau: np.ndarray, limit: float, joints: int) -> np.ndarray:
    """``tau`` (``joints`` torques) clamped to +-``limit``; a ValueError names a wrong shape.
    What every torque plant's `step` applies."""
    tau = np.clip(np.asarray(tau, dtype=float), -limit, limit)
    if tau.shape != (joints,):
        raise ValueError(f"tau has shape {tau.shape}, expected ({joints},)")
    return tau


def sensed(t: float, q: np.ndarray, v: np.ndarray, tactile: np.ndarray, noise: float,
           rng: np.random.Generator) -> Observation:
    """The `Observation` of a torque plant: the state and the tactile forces with a seeded
    Gaussian noise of ``noise`` [N] a component (none at 0)."""
    if noise > 0.0:
        tactile = tactile + rng.normal(0.0, noise, tactile.shape)
    return Observation(t=t, q=q, v=v, tactile=tactile)


def blocked_rows(system, data, q: np.ndarray, touching: dict) -> np.ndarray:
    """`TorquePlant.blocked_directions` from a plant's contacts: ``touching`` maps a hand
    joint (the fingertip's) to ``(weight, weighted point sum, normal)`` of its contacts
    with the object; one row ``J(p)' n`` per entry, ``p`` the weighted mean point, ``n``
    the unit normal, ``J`` from the hand's model (``data`` its scratch)."""
    if not touching:
        return np.zeros((0, len(system.hand_v)))
    pin.computeJointJacobians(system.model, data, q)
    rows = []
    for joint, (weight, moment, normal) in touching.items():
        jac = pin.getJointJacobian(system.model, data, joint, pin.WORLD)[:, system.hand_v]
        rows.append(point_jacobian(jac, moment / weight).T @ (normal / np.linalg.norm(normal)))
    return np.array(rows)

"""The small interface every plant meets: reset, observe, step.

A plant is "the world" of a closed-loop run. Two kinds exist:

- a torque plant (`PlantInput.TORQUE`, e.g. PyBullet at 1 kHz) takes the 16
  hand joint torques for one step of ``dt`` seconds (clamped to its
  actuators' limit: ``last_torque`` holds what it applied); the low-level
  controller and the joint PD sit between it and the MPC;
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
from dataclasses import dataclass
from typing import Protocol

import numpy as np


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


class Plant(Protocol):
    """A simulated hand and object stepped by a closed loop."""

    dt: float
    input: PlantInput

    def reset(self, q: np.ndarray) -> Observation:
        """Put the plant at configuration ``q`` at rest, time 0."""
        ...

    def observe(self) -> Observation:
        """The current measurement (noisy where the plant models sensor noise)."""
        ...

    def step(self, command: np.ndarray) -> Observation:
        """Advance by ``dt`` under ``command`` (16 torques or 16 displacements)."""
        ...

    def divergence(self) -> str | None:
        """A one-line reason if the simulation has diverged, else None."""
        ...

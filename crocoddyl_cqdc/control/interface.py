"""What every low-level controller shares: its output and its protocol.

A low-level controller runs at 100 Hz between the MPC (20 Hz) and the joint
PD (1 kHz, `crocoddyl_cqdc.control.pd`). At each tick it reads the plant's
`Observation` and the latest `MPCResult` (whose methods say what the plan
means at any time) and returns a `JointTarget`: the joint position target at
the tick's time, the velocity with which the PD advances that target until
the next tick, and a feed-forward torque.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np



@dataclass(frozen=True)
class JointTarget:
    """Output of a low-level controller at time ``t`` [s].

    The joint PD tracks ``q_d(tau) = q_d + (tau - t) qdot_d`` for ``tau`` in
    ``[t, t + dt)``, plus ``tau_ff`` added to its torque (eq. 24).
    """

    t: float
    q_d: np.ndarray  # (16,) [rad]
    qdot_d: np.ndarray  # (16,) [rad/s]
    tau_ff: np.ndarray  # (16,) [N m]
    forces: np.ndarray | None = None
    """The fingertip forces on the object (4 x 3, world frame [N]) that the target is meant
    to exert, where the controller has them: what it asks of the hand, beside the plan."""

    def position(self, tau: float) -> np.ndarray:
        """The position target at time ``tau`` (ramped with ``qdot_d``)."""
        return self.q_d + (tau - self.t) * self.qdot_d


@runtime_checkable
class LowLevelController(Protocol):
    """The 100 Hz interface shared by `ContactController` and the baselines."""

    name: str
    dt: float

    def reset(self, obs) -> JointTarget:
        """Start from the measurement ``obs`` (`sim.plant.Observation`): hold its joints."""
        ...

    def update(self, obs, plan) -> JointTarget:
        """One tick: measurement ``obs`` at ``obs.t``, latest ``plan`` (`MPCResult`)."""
        ...

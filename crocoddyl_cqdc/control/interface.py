"""What every low-level controller shares: its output, its protocol, and the plan's references.

A low-level controller runs at 100 Hz between the MPC (20 Hz) and the joint
PD (1 kHz, `crocoddyl_cqdc.control.pd`). At each tick it reads the plant's
`Observation` and the latest `MPCResult` and returns a `JointTarget`: the
joint position target at the tick's time, the velocity with which the PD
advances that target until the next tick, and a feed-forward torque.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

N_FINGERS = 4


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


class PlanReference:
    """The references a low-level controller reads from one `MPCResult`, at any time.

    The plan has knots ``xs[0..N]`` at ``times[0..N]`` and per step ``j``
    (``xs[j] -> xs[j+1]``, length ``h_j``) the commanded displacement
    ``us[j]`` and the contact forces ``forces[j]`` (on the object, world
    frame; they balance the configuration the step ends in, so they belong
    to knot ``j + 1``). Times outside the plan are clamped to it.

    - `joints(t)`, `joint_velocities(t)`: the planned hand joints X*
      interpolated (the plan's own `ReferenceInterpolator`);
    - `forces(t)`: the planned fingertip forces (4, 3) [N], same interpolator;
    - `command_velocity(t)`: ``us[j] / h_j`` for the step ``j`` holding
      ``t``: the velocity of the commanded set-point (``ubar`` of eq. 23);
    - `setpoint(t)`: ``xs[j]_hand + us[j]``, the model's joint-spring
      equilibrium over step ``j`` (piecewise constant, what the CQDC model's
      input means: the spring ``K_r`` pulls toward ``q + u``);
    - `spring_offset(t)`: the planned spring stretch ``xs[j] + us[j] -
      xs[j+1]`` (hand joints) at the end of step ``j``, i.e. at knot
      ``j + 1``, linear between knots and held before ``times[1]`` (like the
      forces: ``K_r`` times this offset is the torque that balances the
      planned contact forces at that knot).
    """

    def __init__(self, plan, hand_q: np.ndarray) -> None:
        self.h = np.diff(np.asarray(plan.times, dtype=float))
        hand = np.asarray(plan.xs)[:, hand_q]
        self.us = np.asarray(plan.us, dtype=float)
        self._setpoints = hand[:-1] + self.us
        offsets = self._setpoints - hand[1:]
        self._offset_knots = np.concatenate([offsets[:1], offsets])
        self._interp = plan.interpolator

    def joints(self, t: float) -> np.ndarray:
        return self._interp.joint_positions(t)

    def joint_velocities(self, t: float) -> np.ndarray:
        return self._interp.joint_velocities(t)

    def forces(self, t: float) -> np.ndarray:
        return self._interp.forces(t)[:N_FINGERS]

    def command_velocity(self, t: float) -> np.ndarray:
        j, _ = self._interp.segment(t)
        return self.us[j] / self.h[j]

    def setpoint(self, t: float) -> np.ndarray:
        j, _ = self._interp.segment(t)
        return self._setpoints[j].copy()

    def spring_offset(self, t: float) -> np.ndarray:
        j, s = self._interp.segment(t)
        return (1.0 - s) * self._offset_knots[j] + s * self._offset_knots[j + 1]


class PlanCache:
    """Builds a `PlanReference` once per new plan object."""

    def __init__(self, hand_q: np.ndarray) -> None:
        self.hand_q = np.asarray(hand_q)
        self._plan = None
        self._ref: PlanReference | None = None

    def __call__(self, plan) -> PlanReference:
        if plan is not self._plan:
            self._plan, self._ref = plan, PlanReference(plan, self.hand_q)
        return self._ref


@dataclass(frozen=True)
class SyntheticPlan:
    """A plan-like object (the fields of `MPCResult` the controllers read), for tests and holds."""

    t: float
    times: np.ndarray
    xs: np.ndarray
    us: np.ndarray
    forces: np.ndarray
    interpolator: object


def synthetic_plan(system, xs: np.ndarray, us: np.ndarray, forces: np.ndarray, t: float = 0.0,
                   h: float = 0.1) -> SyntheticPlan:
    """A plan with knots ``xs`` (N+1, nq), inputs ``us`` (N, 16), forces (N, n_pairs, 3)."""
    from ..planning.interpolation import ReferenceInterpolator

    xs, us, forces = (np.asarray(a, dtype=float) for a in (xs, us, forces))
    times = t + h * np.arange(xs.shape[0])
    return SyntheticPlan(float(t), times, xs, us, forces,
                         ReferenceInterpolator(system.model, system.hand_q, times, xs, forces))


def held_plan(system, q: np.ndarray, forces: np.ndarray | None = None, t: float = 0.0,
              horizon: int = 10, h: float = 0.1) -> SyntheticPlan:
    """References held still at ``q``: no motion, zero input, constant ``forces`` (4 or n_pairs, 3)."""
    n_pairs = len(system.pair_names)
    f = np.zeros((n_pairs, 3))
    if forces is not None:
        forces = np.asarray(forces, dtype=float)
        f[:forces.shape[0]] = forces
    return synthetic_plan(system, np.tile(q, (horizon + 1, 1)), np.zeros((horizon, 16)),
                          np.tile(f, (horizon, 1, 1)), t, h)

"""`MPCResult`: one plan of the MPC, and what it means for the hand at any time.

The plan has knots ``xs[0..N]`` at ``times[0..N]``; step ``j`` (``xs[j] ->
xs[j+1]``) has the commanded displacement ``us[j]`` and the contact forces
``forces[j]``, which balance the configuration the step ends in, so they
belong to knot ``j + 1``. Every reading a low-level controller makes of a
plan is a method here; times outside the plan are clamped to it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from .interpolation import ReferenceInterpolator

if TYPE_CHECKING:
    from ..systems import System


@dataclass(frozen=True)
class MPCResult:
    """One MPC step: the plan over the horizon, as plain arrays.

    ``xs[i]`` is planned at ``times[i]`` (``xs[0]`` = the measured q);
    ``us[i]``, ``forces[i]``, ``lambdas[i]``, ``phi[i]`` belong to the step
    ``xs[i] -> xs[i+1]``: commanded joint displacements, contact forces on
    the object (world frame, N), the duals ``lambda`` of eq. (4) and the
    signed distances at ``xs[i]``, one row per contact pair (`pair_names`).
    `solve_time` is the wall time of the warm start and the solver [s];
    `hand_q` and `fingertips` locate the hand joints in q and the fingertip
    pairs among the contact pairs. `object_wrench` is the world wrench on the
    object the plan was made with (`MPCConfig.disturbance_gain`; zero without).
    """

    t: float
    times: np.ndarray
    xs: np.ndarray
    us: np.ndarray
    forces: np.ndarray
    lambdas: np.ndarray
    phi: np.ndarray
    pair_names: tuple[str, ...]
    cost: float
    iterations: int
    solve_time: float
    interpolator: ReferenceInterpolator = field(repr=False)
    hand_q: np.ndarray = field(repr=False)
    fingertips: np.ndarray = field(repr=False)
    object_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))

    @property
    def u0(self) -> np.ndarray:
        """The input to apply now."""
        return self.us[0]

    @cached_property
    def setpoints(self) -> np.ndarray:
        """``xs[j]_hand + us[j]`` (N, 16): the joint springs' equilibrium over step ``j``,
        what the model's input means (the spring ``K_r`` pulls toward ``q + u``)."""
        return self.xs[:-1, self.hand_q] + self.us

    @cached_property
    def spring_offsets(self) -> np.ndarray:
        """``setpoints[j] - xs[j+1]_hand`` (N, 16): the springs' stretch at knot ``j + 1``,
        whose torque ``K_r`` times it balances the planned forces there."""
        return self.setpoints - self.xs[1:, self.hand_q]

    @cached_property
    def _offset_knots(self) -> np.ndarray:
        return np.concatenate([self.spring_offsets[:1], self.spring_offsets])

    def joints(self, t: float) -> np.ndarray:
        """The planned hand joints X* at ``t`` (the plan's interpolation)."""
        return self.interpolator.joint_positions(t)

    def joint_velocities(self, t: float) -> np.ndarray:
        """Their rate at ``t`` [rad/s]."""
        return self.interpolator.joint_velocities(t)

    def fingertip_forces(self, t: float) -> np.ndarray:
        """The planned forces of the fingertips on the object at ``t``, (4, 3) [N]."""
        return self.interpolator.forces(t)[self.fingertips]

    def joint_rate_command(self, t: float) -> np.ndarray:
        """The commanded joint rate ``us[j] / h`` of the step holding ``t`` [rad/s]: the
        plan's input as a velocity (piecewise constant)."""
        j, _ = self.interpolator.segment(t)
        return self.us[j] / (self.times[j + 1] - self.times[j])

    def setpoint(self, t: float) -> np.ndarray:
        """The set-point of the step holding ``t`` (piecewise constant)."""
        j, _ = self.interpolator.segment(t)
        return self.setpoints[j].copy()

    def spring_offset(self, t: float) -> np.ndarray:
        """The spring stretch at ``t``: linear between knots, held before ``times[1]``
        (like the forces)."""
        j, s = self.interpolator.segment(t)
        return (1.0 - s) * self._offset_knots[j] + s * self._offset_knots[j + 1]

    def to_dict(self) -> dict[str, object]:
        """Plain arrays and numbers (for ``np.savez`` or JSON after ``tolist``)."""
        return {
            "t": self.t, "times": self.times, "xs": self.xs, "us": self.us,
            "forces": self.forces, "lambdas": self.lambdas, "phi": self.phi,
            "pair_names": list(self.pair_names), "cost": self.cost,
            "iterations": self.iterations, "solve_time": self.solve_time,
            "object_wrench": self.object_wrench,
        }


def knot_interval(times: np.ndarray, t: float) -> tuple[int, float]:
    """The knots ``j, j + 1`` of ``times`` around ``t`` (the last two past the end) and ``t``'s
    fraction ``s`` between them: a quantity linear between knots is ``(1 - s) x_j + s x_j+1``."""
    j = min(max(int(np.searchsorted(times, t, side="right")) - 1, 0), len(times) - 2)
    return j, float((t - times[j]) / (times[j + 1] - times[j]))


def synthetic_plan(system: System, xs: np.ndarray, us: np.ndarray, forces: np.ndarray,
                   t: float = 0.0, h: float = 0.1) -> MPCResult:
    """A plan made by hand (tests, holds): knots ``xs`` (N+1, nq), inputs ``us`` (N, 16),
    forces (N, n_pairs, 3); no solver behind it (cost 0, no iterations)."""
    xs, us, forces = (np.asarray(a, dtype=float) for a in (xs, us, forces))
    times = t + h * np.arange(xs.shape[0])
    n, pairs = us.shape[0], forces.shape[1]
    return MPCResult(t=float(t), times=times, xs=xs, us=us, forces=forces,
                     lambdas=np.zeros_like(forces), phi=np.full((n, pairs), np.inf),
                     pair_names=tuple(system.pair_names), cost=0.0, iterations=0, solve_time=0.0,
                     interpolator=ReferenceInterpolator(system.model, system.hand_q, times, xs,
                                                        forces),
                     hand_q=np.asarray(system.hand_q), fingertips=system.fingertip_pairs)


def held_plan(system: System, q: np.ndarray, forces: np.ndarray | None = None, t: float = 0.0,
              horizon: int = 10, h: float = 0.1) -> MPCResult:
    """A plan held still at ``q``: no motion, zero input, constant ``forces`` (4 or n_pairs, 3)."""
    f = np.zeros((len(system.pair_names), 3))
    if forces is not None:
        forces = np.asarray(forces, dtype=float)
        f[:forces.shape[0]] = forces
    return synthetic_plan(system, np.tile(q, (horizon + 1, 1)), np.zeros((horizon, system.nu)),
                          np.tile(f, (horizon, 1, 1)), t, h)

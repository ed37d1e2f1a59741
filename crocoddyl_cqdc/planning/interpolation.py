"""Interpolation of an MPC plan for a low-level controller running between knots.

The plan has knots ``x_0 .. x_N`` at ``times[i] = t + i h`` and, per step,
the contact forces ``forces[i]`` of the step ``x_i -> x_{i+1}``. In the
quasi-dynamic model a step's force balances the configuration the step ends
in, so ``forces[i]`` is the force at knot ``i + 1``; before ``times[1]`` the
force of the first step is held.

`ReferenceInterpolator` gives, at any time (clamped to the plan's span):

- ``q(t)``: the full configuration; the object moves along the geodesic
  between knots (Pinocchio's ``interpolate``, so a quaternion stays unit);
- ``joint_positions(t)``, ``joint_velocities(t)``: the hand joint positions and velocities,
  either ``"linear"`` (the model's own semantics: constant velocity
  ``dq / h`` over each step) or ``"cubic"`` (C1 Hermite with Catmull-Rom
  knot velocities: continuous velocities for a PD tracker);
- ``forces(t)``: contact forces on the object (world frame), piecewise linear.

The work is done in C++ (`PlanInterpolator`): the MPC's step builds each plan's
interpolator there, without a round trip through Python.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np
import pinocchio as pin

from .._core import PlanInterpolator

Method = Literal["linear", "cubic"]


class JointReference(NamedTuple):
    """What a low-level controller tracks at one time."""

    q: np.ndarray  # hand joint positions (16)
    v: np.ndarray  # hand joint velocities (16) [rad/s]
    forces: np.ndarray  # (n_pairs, 3) contact forces on the object, world frame [N]


class ReferenceInterpolator:
    """Positions, velocities and contact forces of a plan at any time between its knots.

    The polynomial coefficients are built once, in C++ (`PlanInterpolator`, the
    ``core``), when the plan is made. The scalar methods (`q`, `joint_positions`,
    ...) take one time; `configurations` and `sample` evaluate many times at once
    (same values as the scalar methods, bit for bit).
    """

    def __init__(self, model: pin.Model, hand_q: np.ndarray, times: np.ndarray,
                 xs: np.ndarray, forces: np.ndarray, method: Method = "cubic") -> None:
        forces = np.asarray(forces, dtype=float)
        if forces.ndim != 3 or forces.shape[2] != 3:
            raise ValueError(f"forces must be (N, n_pairs, 3), got shape {forces.shape}")
        self.core = PlanInterpolator(model, np.asarray(hand_q, dtype=np.int64),
                                     np.asarray(times, dtype=float), np.asarray(xs, dtype=float),
                                     forces.reshape(forces.shape[0], -1), method)
        self._pairs = forces.shape[1]

    @classmethod
    def wrap(cls, core: PlanInterpolator, pairs: int) -> ReferenceInterpolator:
        """The interpolator of a `PlanInterpolator` built in C++ (by the MPC's step)."""
        interpolator = cls.__new__(cls)
        interpolator.core, interpolator._pairs = core, pairs
        return interpolator

    def __reduce__(self) -> tuple:
        """Pickles (and deep-copies) as the arrays it was made from."""
        core = self.core
        steps = np.reshape(core.step_forces, (core.times.size - 1, self._pairs, 3))
        return (ReferenceInterpolator, (core.model, np.array(core.hand_q), core.times,
                                        np.reshape(core.xs, (core.times.size, -1)), steps,
                                        core.method))

    @property
    def times(self) -> np.ndarray:
        """Knot times [s]."""
        return self.core.times

    @property
    def xs(self) -> np.ndarray:
        """Knots, one row each."""
        return self.core.xs

    @property
    def method(self) -> Method:
        return self.core.method

    def segment(self, t: float) -> tuple[int, float]:
        """The segment holding ``t`` (clamped to the plan's span) and the fraction of it elapsed."""
        return self.core.segment(t)

    def q(self, t: float) -> np.ndarray:
        """Full configuration at ``t``: hand joints as `joint_positions`, the object on the geodesic."""
        return self.core.q(t)

    def configurations(self, times: np.ndarray) -> np.ndarray:
        """`q` at each of ``times``, stacked: (T, nq)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return self.core.configurations(times).reshape(times.size, -1)

    def joint_positions(self, t: float) -> np.ndarray:
        """Hand joint positions at ``t``."""
        return self.core.joint_positions(t)

    def joint_velocities(self, t: float) -> np.ndarray:
        """Hand joint velocities at ``t`` [rad/s]; with the linear method, at a knot, the
        velocity of the step that starts there (of the last step at the end)."""
        return self.core.joint_velocities(t)

    def forces(self, t: float) -> np.ndarray:
        """Contact forces on the object at ``t``, (n_pairs, 3), world frame [N]."""
        return self.core.flat_forces(t).reshape(self._pairs, 3)

    def __call__(self, t: float) -> JointReference:
        """Joint positions, velocities and contact forces at ``t``."""
        core = self.core
        return JointReference(core.joint_positions(t), core.joint_velocities(t),
                              core.flat_forces(t).reshape(self._pairs, 3))

    def sample(self, times: np.ndarray) -> JointReference:
        """`__call__` at each of ``times``, stacked: (T, 16), (T, 16), (T, n_pairs, 3)."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        positions, velocities, forces = self.core.flat_sample(times)
        return JointReference(positions.reshape(times.size, -1), velocities.reshape(times.size, -1),
                              forces.reshape(times.size, self._pairs, 3))

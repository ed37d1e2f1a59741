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
"""

from __future__ import annotations

from bisect import bisect_right
from functools import cached_property
from typing import Literal, NamedTuple

import numpy as np
import pinocchio as pin

Method = Literal["linear", "cubic"]


class JointReference(NamedTuple):
    """What a low-level controller tracks at one time."""

    q: np.ndarray  # hand joint positions (16)
    v: np.ndarray  # hand joint velocities (16) [rad/s]
    forces: np.ndarray  # (n_pairs, 3) contact forces on the object, world frame [N]


class ReferenceInterpolator:
    """Positions, velocities and contact forces of a plan at any time between its knots.

    The scalar methods (`q`, `joint_positions`, ...) take one time; `configurations`
    and `sample` evaluate many times at once (vectorized, same values as the
    scalar methods, bit for bit).
    """

    def __init__(self, model: pin.Model, hand_q: np.ndarray, times: np.ndarray,
                 xs: np.ndarray, forces: np.ndarray, method: Method = "cubic") -> None:
        if method not in ("linear", "cubic"):
            raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
        self.model = model
        self.hand_index = np.asarray(hand_q)
        self.times = np.asarray(times, dtype=float)
        self.xs = np.asarray(xs, dtype=float)
        self.step_forces = np.asarray(forces, dtype=float)
        self.method = method
        n = self.times.size - 1
        if n < 1 or self.xs.shape[0] != n + 1 or self.step_forces.shape[0] != n:
            raise ValueError("need N + 1 >= 2 times and knots and N steps of forces, got "
                             f"{self.times.size}, {self.xs.shape[0]}, {self.step_forces.shape[0]}")
        self.h = self.times[1:] - self.times[:-1]
        if (self.h <= 0.0).any():
            raise ValueError("knot times must increase")
        # Plain floats for the scalar lookups (bisect, min/max: no NumPy call per query).
        self._times = self.times.tolist()
        self._h = self.h.tolist()
        self._last = n - 1
        # Configuration spaces with nq == nv are vector spaces, where Pinocchio's
        # interpolate is q0 + s (q1 - q0) exactly: evaluated without Pinocchio.
        self._euclidean = model.nq == model.nv
        # Hand joints per segment as p(s) = c0 + s (c1 + s (c2 + s c3)), s in [0, 1]:
        # Hermite with end tangents m0, m1 (scaled by h), or linear (c2 = c3 = 0).
        joints = self.xs[:, self.hand_index]
        p0, p1 = joints[:-1], joints[1:]
        delta = p1 - p0
        if method == "linear":
            c2 = c3 = np.zeros_like(delta)
            c1 = delta
        else:
            slopes = delta / self.h[:, None]
            tangents = np.empty_like(joints)
            tangents[0], tangents[-1] = slopes[0], slopes[-1]
            tangents[1:-1] = 0.5 * (slopes[:-1] + slopes[1:])
            m0, m1 = tangents[:-1] * self.h[:, None], tangents[1:] * self.h[:, None]
            c1 = m0
            c2 = 3.0 * delta - 2.0 * m0 - m1
            c3 = m0 + m1 - 2.0 * delta
        self._c0, self._c1, self._c2, self._c3 = p0, c1, c2, c3
        # Force knots: the first step's force held from times[0] to times[1].
        self._force_knots = np.concatenate([self.step_forces[:1], self.step_forces])

    def segment(self, t: float) -> tuple[int, float]:
        """The segment holding ``t`` (clamped to the plan's span) and the fraction of it elapsed."""
        times = self._times
        t = min(max(float(t), times[0]), times[-1])
        i = min(max(bisect_right(times, t) - 1, 0), self._last)
        return i, (t - times[i]) / self._h[i]

    def _locate_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`segment` of each of ``times``."""
        t = np.minimum(np.maximum(np.asarray(times, dtype=float), self._times[0]), self._times[-1])
        i = np.minimum(np.maximum(self.times.searchsorted(t, side="right") - 1, 0), self._last)
        return i, (t - self.times[i]) / self.h[i]

    def q(self, t: float) -> np.ndarray:
        """Full configuration at ``t``: hand joints as `joint_positions`, the object on the geodesic."""
        i, s = self.segment(t)
        # At the end pick the knot itself: the geodesic may reach it as -quaternion.
        out = (self.xs[i + 1].copy() if s >= 1.0
               else pin.interpolate(self.model, self.xs[i], self.xs[i + 1], s))
        out[self.hand_index] = self._positions(i, s)
        return out

    def configurations(self, times: np.ndarray) -> np.ndarray:
        """`q` at each of ``times``, stacked: (T, nq)."""
        i, s = self._locate_many(times)
        x0, x1 = self.xs[i], self.xs[i + 1]
        end = s >= 1.0
        if self._euclidean:
            column = s[:, None]
            out = x0 + column * (x1 - x0)
            out[s == 0.0] = x0[s == 0.0]
            out[end] = x1[end]
        else:
            out = x1  # a copy (fancy indexing)
            model = self.model
            for k in np.flatnonzero(~end).tolist():
                out[k] = pin.interpolate(model, x0[k], x1[k], s[k])
            column = s[:, None]
        out[:, self.hand_index] = self._positions(i, column)
        return out

    def _positions(self, i, s):
        """Hand joint positions in segment(s) ``i`` at fraction(s) ``s`` (scalars, or
        index arrays with ``s`` a column)."""
        return self._c0[i] + s * (self._c1[i] + s * (self._c2[i] + s * self._c3[i]))

    @cached_property
    def _velocity_coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """d p / dt = d1 + s (d2 + s d3) per segment (on first use: an MPC step
        that only warm-starts from the plan does not need them)."""
        h = self.h[:, None]
        return self._c1 / h, 2.0 * self._c2 / h, 3.0 * self._c3 / h

    def _velocities(self, i, s):
        """Hand joint velocities in segment(s) ``i`` at fraction(s) ``s`` (as `_positions`)."""
        d1, d2, d3 = self._velocity_coefficients
        return d1[i] + s * (d2[i] + s * d3[i])

    def _forces(self, i, s):
        """Contact forces in segment(s) ``i`` at fraction(s) ``s`` (``s`` (T, 1, 1) for arrays)."""
        return (1.0 - s) * self._force_knots[i] + s * self._force_knots[i + 1]

    def joint_positions(self, t: float) -> np.ndarray:
        """Hand joint positions at ``t``."""
        return self._positions(*self.segment(t))

    def joint_velocities(self, t: float) -> np.ndarray:
        """Hand joint velocities at ``t`` [rad/s]; with the linear method, at a knot, the
        velocity of the step that starts there (of the last step at the end)."""
        return self._velocities(*self.segment(t))

    def forces(self, t: float) -> np.ndarray:
        """Contact forces on the object at ``t``, (n_pairs, 3), world frame [N]."""
        return self._forces(*self.segment(t))

    def __call__(self, t: float) -> JointReference:
        """Joint positions, velocities and contact forces at ``t``."""
        i, s = self.segment(t)
        return JointReference(self._positions(i, s), self._velocities(i, s), self._forces(i, s))

    def sample(self, times: np.ndarray) -> JointReference:
        """`__call__` at each of ``times``, stacked: (T, 16), (T, 16), (T, n_pairs, 3)."""
        i, s = self._locate_many(np.atleast_1d(np.asarray(times, dtype=float)))
        return JointReference(self._positions(i, s[:, None]), self._velocities(i, s[:, None]),
                              self._forces(i, s[:, None, None]))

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
    """Positions, velocities and contact forces of a plan at any time between its knots."""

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
        self.h = np.diff(self.times)
        if np.any(self.h <= 0.0):
            raise ValueError("knot times must increase")
        joints = self.xs[:, self.hand_index]
        self._joints = joints
        slopes = np.diff(joints, axis=0) / self.h[:, None]
        if method == "linear":
            self._tangents = slopes
        else:
            tangents = np.empty_like(joints)
            tangents[0], tangents[-1] = slopes[0], slopes[-1]
            tangents[1:-1] = 0.5 * (slopes[:-1] + slopes[1:])
            self._tangents = tangents
        # Force knots: the first step's force held from times[0] to times[1].
        self._force_knots = np.concatenate([self.step_forces[:1], self.step_forces])

    def _locate(self, t: float) -> tuple[int, float]:
        """The segment holding ``t`` (clamped) and the fraction of it elapsed."""
        t = float(np.clip(t, self.times[0], self.times[-1]))
        i = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.h.size - 1))
        return i, (t - self.times[i]) / self.h[i]

    def q(self, t: float) -> np.ndarray:
        """Full configuration at ``t``: hand joints as `joint_positions`, the object on the geodesic."""
        i, s = self._locate(t)
        # At the end pick the knot itself: the geodesic may reach it as -quaternion.
        out = (self.xs[i + 1].copy() if s >= 1.0
               else pin.interpolate(self.model, self.xs[i], self.xs[i + 1], s))
        out[self.hand_index] = self.joint_positions(t)
        return out

    def joint_positions(self, t: float) -> np.ndarray:
        """Hand joint positions at ``t``."""
        i, s = self._locate(t)
        p0, p1 = self._joints[i], self._joints[i + 1]
        if self.method == "linear":
            return p0 + s * (p1 - p0)
        h = self.h[i]
        m0, m1 = self._tangents[i] * h, self._tangents[i + 1] * h
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * m0
                + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * m1)

    def joint_velocities(self, t: float) -> np.ndarray:
        """Hand joint velocities at ``t`` [rad/s]; with the linear method, at a knot, the
        velocity of the step that starts there (of the last step at the end)."""
        i, s = self._locate(t)
        if self.method == "linear":
            return self._tangents[i].copy()
        p0, p1 = self._joints[i], self._joints[i + 1]
        h = self.h[i]
        m0, m1 = self._tangents[i] * h, self._tangents[i + 1] * h
        s2 = s * s
        return ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * m0
                + (-6 * s2 + 6 * s) * p1 + (3 * s2 - 2 * s) * m1) / h

    def forces(self, t: float) -> np.ndarray:
        """Contact forces on the object at ``t``, (n_pairs, 3), world frame [N]."""
        i, s = self._locate(t)
        return (1.0 - s) * self._force_knots[i] + s * self._force_knots[i + 1]

    def __call__(self, t: float) -> JointReference:
        """Joint positions, velocities and contact forces at ``t``."""
        return JointReference(self.joint_positions(t), self.joint_velocities(t), self.forces(t))

    def sample(self, times: np.ndarray) -> JointReference:
        """`__call__` at each of ``times``, stacked: (T, 16), (T, 16), (T, n_pairs, 3)."""
        refs = [self(t) for t in np.asarray(times, dtype=float)]
        return JointReference(*(np.array(part) for part in zip(*refs, strict=True)))

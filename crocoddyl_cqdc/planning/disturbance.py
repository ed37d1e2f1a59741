"""`ObjectWrenchObserver`: the wrench the plant exerts on the object and the model does not.

Offset-free MPC. At each replan the object's measured configuration is compared with
where the previous plan put it at that time; the velocity it moved faster than planned,
times the model's own mobility ``M_o / h`` (the force that would have given a free object
that velocity), is added to an estimated world wrench, which every node's model then
includes (`ActionModelCQDC.object_wrench`). A bias the model's contacts do not have (a
body the model lacks, a steady force error) is integrated until the plans predict the
object's motion, and then counteract it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .plan import MPCResult, knot_interval

if TYPE_CHECKING:
    from ..systems import System


class ObjectWrenchObserver:
    """An integrating estimate of a constant world wrench ``[f; m]`` on ``system``'s object.

    ``gain`` is the share of each replan's velocity error turned into force (1: what a free
    object would have needed, in one replan); ``rotation``: the moment too (a hinge has only
    the moment about its axis, so without it nothing is estimated there); ``limit`` bounds
    ``|f|`` [N] and ``|m|`` [N m].
    """

    def __init__(self, system: System, h: float, gain: float, rotation: bool,
                 limit: tuple[float, float]) -> None:
        self.h, self.gain, self.rotation = h, gain, rotation
        self.limit = (float(limit[0]), float(limit[1]))
        self.wrench = np.zeros(6)
        self._object_q = np.asarray(system.object_q)
        mass = np.asarray(system.object_mass)
        self._axis: np.ndarray | None = None  # a hinge's, in world axes (fixed)
        if system.free_object:
            self._mass, self._inertia = float(mass[0, 0]), mass[3:, 3:]
        else:
            self._axis = system.object_axis
            self._inertia = float(mass[0, 0])

    def reset(self) -> None:
        self.wrench = np.zeros(6)

    def update(self, previous: MPCResult | None, q: np.ndarray, t: float) -> np.ndarray:
        """The estimate after the measured configuration ``q`` at ``t``, against ``previous``'s
        plan (unchanged without one, or if ``t`` is not within its horizon)."""
        if previous is None:
            return self.wrench
        dt = t - previous.t
        times = previous.times
        if not (0.0 < dt <= times[-1] - times[0]):
            return self.wrench
        j, s = knot_interval(times, t)
        start, end = previous.xs[j, self._object_q], previous.xs[j + 1, self._object_q]
        measured = q[self._object_q]
        scale = self.gain / (self.h * dt)
        if self._axis is None:
            planned = (1.0 - s) * start[:3] + s * end[:3]
            self.wrench[:3] += scale * self._mass * (measured[:3] - planned)
            if self.rotation:
                r_start = pin.Quaternion(start[3:7]).toRotationMatrix()
                r_end = pin.Quaternion(end[3:7]).toRotationMatrix()
                r_planned = r_start @ pin.exp3(s * pin.log3(r_start.T @ r_end))
                r_measured = pin.Quaternion(measured[3:7]).toRotationMatrix()
                inertia = r_measured @ self._inertia @ r_measured.T  # world axes
                self.wrench[3:] += scale * inertia @ pin.log3(r_measured @ r_planned.T)
        elif self.rotation:
            planned = (1.0 - s) * start[0] + s * end[0]
            self.wrench[3:] += scale * self._inertia * (measured[0] - planned) * self._axis
        for part, bound in zip((slice(0, 3), slice(3, 6)), self.limit, strict=True):
            norm = float(np.linalg.norm(self.wrench[part]))
            if norm > bound:
                self.wrench[part] *= bound / norm
        return self.wrench

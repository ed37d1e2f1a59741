"""References of the contact-implicit MPC: where the object and the fingers should go.

A reference is any callable ``reference(q, times) -> array``: given the
measured configuration ``q`` and the times ``times[i] = t + i h`` of the
horizon's nodes ``x_0 .. x_N``, it returns one row per node. An object
reference returns object configurations (``system.object_nq`` columns: the
hinge angle for RotZ systems, ``[x, y, z, qx, qy, qz, qw]`` for the free
object); a finger reference returns hand postures (16 columns, Pinocchio joint
order). Any user function with this signature can be passed to the MPC.

Provided here:

- `YawRate`: constant yaw rate about the vertical axis, receding from the
  measured yaw (the paper's RotZ task; also the Free task's turning sphere);
- `GoalPose`: a goal pose of the free object in SE(3) (orientation in SO(3)),
  optionally approached at a bounded angular rate;
- `ConstantPosture`: the finger reset posture (`system.hand_reset_posture`);
- `SinusoidalPostures`: the valve's finger reset reference, each finger
  oscillating between two postures with different fingertip heights;
- `ObjectFollowingPosture`: a free object's reset reference moved with it: each
  fingertip shifted by the object's offset from its start;
- `default_hand_reference`: the reset reference of a system's specification.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Protocol

import numpy as np
import pinocchio as pin

from ..systems.allegro import FINGERTIP_FRAMES

if TYPE_CHECKING:
    from ..systems import System

YAW_RATE = 0.79
"""The paper's commanded yaw rate [rad/s] (about 45 deg/s)."""


class Reference(Protocol):
    """Rows of references for the nodes at ``times``, from the measured ``q``."""

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray: ...


def _steps_ahead(times: np.ndarray, lead: int) -> np.ndarray:
    """``times - times[0]``, advanced by ``lead`` steps of the horizon."""
    times = np.asarray(times, dtype=float)
    h = times[1] - times[0] if times.size > 1 else 0.0
    return times - times[0] + lead * h


class YawRate:
    """Constant yaw rate about the vertical, receding from the measured pose.

    Node ``i`` is asked for the measured yaw plus ``rate (times[i] - t + lead h)``:
    with ``lead = 1``, ``yaw_ref(i) = yaw + rate h (i + 1)``. For a RotZ system
    the yaw is the hinge angle. For the free object the orientation reference
    is the measured one turned about the world's vertical, and the position
    reference stays at `position` (by default the start position,
    ``system.q0``), which keeps the object under the hand.
    """

    def __init__(self, system: System, rate: float, lead: int = 1,
                 position: np.ndarray | None = None) -> None:
        self.system = system
        self.rate = float(rate)
        self.lead = int(lead)
        self.position = (
            np.array(system.q0[system.object_q[:3]]) if position is None else np.array(position)
        )
        self._up = np.asarray(system.up, dtype=float)
        # cross(up, v) as a product with Pinocchio's skew matrix: np.cross
        # costs ~20 us a call, a third of a free-sphere step's Python.
        self._up_cross = pin.skew(self._up)

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        angles = self.rate * _steps_ahead(times, self.lead)
        q_object = np.asarray(q)[self.system.object_q]
        if not self.system.free_object:
            return (q_object[0] + angles)[:, None]
        # The measured orientation turned about the world's vertical: the
        # quaternion product (sin(a/2) up, cos(a/2)) (x) (v, w), for every node at once.
        quaternion = q_object[3:] / np.sqrt(q_object[3:] @ q_object[3:])
        v, w = quaternion[:3], quaternion[3]
        s, c = np.sin(0.5 * angles)[:, None], np.cos(0.5 * angles)[:, None]
        up = self._up
        rows = np.empty((angles.size, 7))
        rows[:, :3] = self.position
        rows[:, 3:6] = c * v + s * (w * up + self._up_cross @ v)
        rows[:, 6] = c[:, 0] * w - s[:, 0] * (up @ v)
        return rows


class GoalPose:
    """A goal pose of the free object: position and orientation (SO(3)).

    With ``max_rate = None`` every node is asked for the goal. With a rate
    [rad/s], node ``i``'s orientation is the measured one turned towards the
    goal, along the geodesic, by at most ``max_rate (times[i] - t + lead h)``.
    """

    def __init__(self, system: System, position: np.ndarray, quaternion: np.ndarray,
                 max_rate: float | None = None, lead: int = 1) -> None:
        if not system.free_object:
            raise ValueError(f"GoalPose needs a free object, {system.name!r} has a hinge")
        self.system = system
        self.position = np.array(position, dtype=float)
        self.quaternion = pin.Quaternion(np.array(quaternion, dtype=float)).normalized()
        self.max_rate = max_rate
        self.lead = int(lead)

    def angle_to_goal(self, q: np.ndarray) -> float:
        """Geodesic angle [rad] between the orientation in ``q`` and the goal's."""
        current = pin.Quaternion(np.asarray(q)[self.system.object_q[3:]]).normalized()
        return float(current.angularDistance(self.quaternion))

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=float)
        rows = np.empty((times.size, 7))
        rows[:, :3] = self.position
        if self.max_rate is None:
            rows[:, 3:] = self.quaternion.coeffs()
            return rows
        current = pin.Quaternion(np.asarray(q)[self.system.object_q[3:]]).normalized()
        angle = current.angularDistance(self.quaternion)
        for row, allowed in zip(rows, self.max_rate * _steps_ahead(times, self.lead), strict=True):
            fraction = 1.0 if angle <= allowed else allowed / angle
            row[3:] = current.slerp(fraction, self.quaternion).coeffs()
        return rows


class ConstantPosture:
    """The same hand posture at every node (the finger reset posture).

    The rows are built once per horizon length and returned read-only (the MPC
    calls this at every step).
    """

    def __init__(self, posture: np.ndarray) -> None:
        self.posture = np.array(posture, dtype=float)
        self._rows = np.empty((0, self.posture.size))

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        n = np.size(times)
        if self._rows.shape[0] != n:
            self._rows = np.tile(self.posture, (n, 1))
            self._rows.flags.writeable = False
        return self._rows


class SinusoidalPostures:
    """Each finger oscillates between two postures, with its own phase.

    Finger ``f``'s joints follow
    ``low + (high - low) (1 + sin(2 pi t / period + phase_f)) / 2``.
    """

    def __init__(self, system: System, low: np.ndarray, high: np.ndarray, period: float,
                 phases: Mapping[str, float]) -> None:
        self.low = np.array(low, dtype=float)
        self.high = np.array(high, dtype=float)
        self.period = float(period)
        self.phase = np.empty(system.nu)
        for finger, index in system.fingers.items():
            self.phase[index] = phases[finger]

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=float)[:, None]
        blend = 0.5 * (1.0 + np.sin(2 * np.pi * times / self.period + self.phase))
        return self.low + (self.high - self.low) * blend


class ObjectFollowingPosture:
    """A hand reference moved with a free object: every fingertip of ``base``'s posture
    shifted by the object's measured offset from its start position (``system.q0``), so
    that the reset cost keeps the grasp around the object where it has rolled to, rather
    than around where it was.

    Each finger's shift solves its fingertip's position by damped Gauss-Newton on the
    hand's kinematics (Pinocchio), within the joint limits; an object within
    ``tolerance`` of its start leaves ``base`` as it is. A hinged object does not
    translate: for it this is ``base``.
    """

    def __init__(self, system: System, base: Reference, iterations: int = 3,
                 damping: float = 1e-4, tolerance: float = 1e-4) -> None:
        self.system, self.base = system, base
        self.iterations, self.damping = int(iterations), float(damping)
        self.tolerance = float(tolerance)
        self._start = np.array(system.q0[system.object_q[:3]]) if system.free_object else None
        self._data = system.model.createData()
        self._frames = [system.model.getFrameId(name) for name in FINGERTIP_FRAMES]
        self._columns = [np.asarray(system.hand_idx_v)[index] for index in system.fingers.values()]
        hand_q = np.asarray(system.hand_idx_q)
        self._lower = system.model.lowerPositionLimit[hand_q]
        self._upper = system.model.upperPositionLimit[hand_q]
        self._fingers = list(system.fingers.values())

    def offset(self, q: np.ndarray) -> np.ndarray:
        """The object's offset from its start position [m] (world; zero for a hinge)."""
        if self._start is None:
            return np.zeros(3)
        return np.asarray(q)[self.system.object_q[:3]] - self._start

    def shifted(self, posture: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """``posture`` (hand joints) with every fingertip moved by ``offset``."""
        system, data = self.system, self._data
        q = np.array(system.q0, dtype=float)
        hand_q = np.asarray(system.hand_idx_q)
        q[hand_q] = posture
        pin.framesForwardKinematics(system.model, data, q)
        targets = [data.oMf[frame].translation + offset for frame in self._frames]
        for _ in range(self.iterations):
            pin.computeJointJacobians(system.model, data, q)
            pin.updateFramePlacements(system.model, data)
            for frame, columns, index, target in zip(self._frames, self._columns, self._fingers,
                                                     targets, strict=True):
                jacobian = pin.getFrameJacobian(system.model, data, frame,
                                                pin.LOCAL_WORLD_ALIGNED)[:3, columns]
                error = target - data.oMf[frame].translation
                step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T
                                                    + self.damping * np.eye(3), error)
                q[hand_q[index]] = np.clip(q[hand_q[index]] + step, self._lower[index],
                                           self._upper[index])
        return q[hand_q]

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        rows = self.base(q, times)
        offset = self.offset(q)
        if np.linalg.norm(offset) <= self.tolerance:
            return rows
        if np.all(rows == rows[0]):  # a held posture: one solve
            return np.tile(self.shifted(rows[0], offset), (len(rows), 1))
        return np.array([self.shifted(row, offset) for row in rows])


def default_hand_reference(system: System, h: float) -> Reference:
    """The finger reset reference of the system's specification, for MPC steps of ``h`` s.

    One reset posture: held (`ConstantPosture`). Two: each finger oscillates
    between them (`SinusoidalPostures`, the valve's reference).
    """
    spec = system.spec
    if len(spec.reset_postures) == 1:
        return ConstantPosture(system.posture(spec.reset_postures[0]))
    low, high = (system.posture(posture) for posture in spec.reset_postures)
    return SinusoidalPostures(system, low, high, spec.reset_period_steps * h, spec.reset_phases)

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
  oscillating between two postures with different fingertip heights.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np
import pinocchio as pin

from .systems import System

FINGERS = ("index", "middle", "ring", "thumb")

VALVE_POSTURES: tuple[dict[str, tuple[float, ...]], dict[str, tuple[float, ...]]] = (
    {
        "index": (0.0, 0.35, 1.56, 0.55),
        "middle": (0.0, 0.35, 1.56, 0.55),
        "ring": (0.0, 0.35, 1.56, 0.55),
        "thumb": (0.48, 1.42, 1.24, 1.22),
    },
    {
        "index": (0.0, 1.07, 0.77, 0.25),
        "middle": (0.0, 1.07, 0.77, 0.25),
        "ring": (0.0, 1.07, 0.77, 0.25),
        "thumb": (1.05, 1.3, 0.82, 0.57),
    },
)
"""The authors' two valve reset postures, joints 0..3 of each finger. In the
`rotz_valve` scene the first puts the fingertips below the capsule
(height ~0.072 m, the capsule spans 0.09..0.13 m), the second at its level
(~0.108 m), where they push it."""

VALVE_PERIOD_STEPS = 100
"""Period of the valve's reset sinusoid, in MPC steps."""
VALVE_PHASES = {"index": 0.0, "middle": np.pi / 2, "ring": np.pi, "thumb": 3 * np.pi / 2}


class Reference(Protocol):
    """Rows of references for the nodes at ``times``, from the measured ``q``."""

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray: ...


def up_axis(system: System) -> np.ndarray:
    """The world's upward unit vector (opposite to gravity)."""
    g = np.asarray(system.model.gravity.linear)
    return -g / np.linalg.norm(g)


def hand_indices(system: System) -> dict[str, np.ndarray]:
    """For each finger, where its joints 0..3 sit in a 16-vector of hand joints."""
    model = system.model
    hand_q = list(system.hand_q)
    return {
        finger: np.array(
            [hand_q.index(model.idx_qs[model.getJointId(joint)]) for joint in joints]
        )
        for finger, joints in system.scene.finger_joint_names.items()
    }


def finger_posture(system: System, posture: Mapping[str, Sequence[float]]) -> np.ndarray:
    """A finger-wise posture (joints 0..3 of each finger) as a 16-vector of hand joints."""
    out = np.empty(system.nu)
    for finger, index in hand_indices(system).items():
        out[index] = posture[finger]
    return out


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
        self._up = up_axis(system)

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        angles = self.rate * _steps_ahead(times, self.lead)
        q_object = np.asarray(q)[self.system.object_q]
        if self.system.kind == "RotZ":
            return (q_object[0] + angles)[:, None]
        rotation = pin.Quaternion(q_object[3:]).normalized().toRotationMatrix()
        rows = np.empty((angles.size, 7))
        rows[:, :3] = self.position
        for row, angle in zip(rows, angles, strict=True):
            turned = pin.exp3(angle * self._up) @ rotation
            row[3:] = pin.Quaternion(turned).coeffs()
        return rows


class GoalPose:
    """A goal pose of the free object: position and orientation (SO(3)).

    With ``max_rate = None`` every node is asked for the goal. With a rate
    [rad/s], node ``i``'s orientation is the measured one turned towards the
    goal, along the geodesic, by at most ``max_rate (times[i] - t + lead h)``.
    """

    def __init__(self, system: System, position: np.ndarray, quaternion: np.ndarray,
                 max_rate: float | None = None, lead: int = 1) -> None:
        if system.kind != "Free":
            raise ValueError(f"GoalPose needs a free object, {system.name!r} is {system.kind}")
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
    """The same hand posture at every node (the finger reset posture)."""

    def __init__(self, posture: np.ndarray) -> None:
        self.posture = np.array(posture, dtype=float)

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        return np.tile(self.posture, (np.size(times), 1))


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
        for finger, index in hand_indices(system).items():
            self.phase[index] = phases[finger]

    def __call__(self, q: np.ndarray, times: np.ndarray) -> np.ndarray:
        times = np.asarray(times, dtype=float)[:, None]
        blend = 0.5 * (1.0 + np.sin(2 * np.pi * times / self.period + self.phase))
        return self.low + (self.high - self.low) * blend


def valve_reset_reference(system: System, h: float,
                          period_steps: int = VALVE_PERIOD_STEPS) -> SinusoidalPostures:
    """The valve's reset reference: `VALVE_POSTURES`, `VALVE_PHASES`, a period of
    ``period_steps`` MPC steps of ``h`` seconds."""
    low, high = (finger_posture(system, posture) for posture in VALVE_POSTURES)
    return SinusoidalPostures(system, low, high, period_steps * h, VALVE_PHASES)


def default_hand_reference(system: System, h: float) -> Reference:
    """The valve's sinusoid for ``rotz_valve``, else the constant reset posture."""
    if system.name == "rotz_valve":
        return valve_reset_reference(system, h)
    return ConstantPosture(system.hand_reset_posture)

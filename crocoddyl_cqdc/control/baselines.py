"""The paper's baselines (Sec. IV-B, Table I), behind the same `LowLevelController` protocol.

All run at 100 Hz and hand a `JointTarget` to the joint PD (`pd.JointPD`,
eq. 24); none uses the tactile signal.

- ``open-loop-knots`` (``"open-loop"``, the paper's "Ours w/o ctrl"):
  ``q_d(t)`` = the planned hand joints X* interpolated between the knots by the
  plan's `ReferenceInterpolator` (C1 cubic by default), ``qdot_d(t)`` its
  derivative, no feed-forward. It tracks where the MPC predicts the joints
  will BE, so it never presses harder than the plan's motion implies.
- ``open-loop-setpoint``: ``q_d(t) = x*_j + u*_j`` (hand joints) for the step
  ``j`` of the latest plan holding ``t``, held constant over the step,
  ``qdot_d = 0``: what the model means by its input (the joint spring
  ``K_r`` pulled toward ``q + u``). With a plan every 0.05 s only the first
  step's set-point is ever used: ``q_d = q_measured_at_plan + u*_0``.
- ``ff-torque`` ("FF+torque"): ``open-loop-knots`` plus ``tau_ff = Jc(q)'
  Fbar(t)``, with ``Fbar`` the planned fingertip forces on the object (world
  frame) and ``Jc`` the fingertip witness-point Jacobians at the measured q.
- ``ff-pos`` ("FF+pos"): ``open-loop-knots`` with ``q_d + tau_ff / K_ctrl``
  (``K_ctrl`` = the PD's ``kp``, the hand's K_r) and no feed-forward torque.
  With ``K_ctrl = K_r`` and a position offset that does not ramp, this is the
  same torque as ``ff-torque`` through eq. 24 (``K_r (q_d + tau_ff/K_r - q) =
  K_r (q_d - q) + tau_ff``, also in the stable PD): the two differ only when
  ``K_ctrl != K_r``.
- ``contact``: `compliance.ContactController` (the paper's controller).

`make_controller(name, system, params)` builds one by name; `CONTROLLERS`
is the registry.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..systems.allegro import JOINT_STIFFNESS, N_JOINTS
from .compliance import ContactController
from .contact_frames import ContactFrameComputer
from .interface import JointTarget
from .params import CONTROL_DT, ContactControllerParams

NH = N_JOINTS


class _PlanTracker:
    """Common part: the contact frames (for J'F), reset to hold."""

    name = "base"

    def __init__(self, system, dt: float = CONTROL_DT, k_ctrl: float = JOINT_STIFFNESS) -> None:
        self.system = system
        self.dt = float(dt)
        self.k_ctrl = float(k_ctrl)
        self.hand_q = np.asarray(system.hand_q)
        self._frames: ContactFrameComputer | None = None

    def reset(self, obs) -> JointTarget:
        q = np.asarray(obs.q)[self.hand_q].copy()
        return JointTarget(float(obs.t), q, np.zeros(NH), np.zeros(NH))

    def feedforward(self, obs, plan, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``tau_ff = Jc(q)' Fbar(t)`` [N m]: the torque that makes the fingertips exert
        the planned forces ``Fbar(t)`` on the object (statics, eq. 15 without the PD
        terms); and those forces."""
        if self._frames is None:
            self._frames = ContactFrameComputer(self.system)
        frames = self._frames.compute(np.asarray(obs.q))
        forces = plan.fingertip_forces(t)
        return np.einsum("ijk,ij->k", frames.J, forces), forces


class OpenLoopKnots(_PlanTracker):
    """"Ours w/o ctrl": PD on the planned joints X* (knots, interpolated), no force feedback."""

    name = "open-loop-knots"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        return JointTarget(t, plan.joints(t), plan.joint_velocities(t), np.zeros(NH))


class OpenLoopSetpoint(_PlanTracker):
    """Open loop on the model's set-point: ``q_d = x*_j + u*_j`` of the step holding t, ``qdot_d = 0``."""

    name = "open-loop-setpoint"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        return JointTarget(t, plan.setpoint(t), np.zeros(NH), np.zeros(NH))


class FeedForwardTorque(_PlanTracker):
    """"FF+torque": `OpenLoopKnots` plus ``tau_ff = Jc(q)' Fbar(t)`` added to the PD (eq. 24)."""

    name = "ff-torque"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        tau_ff, forces = self.feedforward(obs, plan, t)
        return JointTarget(t, plan.joints(t), plan.joint_velocities(t), tau_ff, forces)


class FeedForwardPosition(_PlanTracker):
    """"FF+pos": `OpenLoopKnots` with ``q_d + Jc(q)' Fbar(t) / K_ctrl``, no feed-forward torque."""

    name = "ff-pos"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        tau_ff, forces = self.feedforward(obs, plan, t)
        return JointTarget(t, plan.joints(t) + tau_ff / self.k_ctrl, plan.joint_velocities(t),
                           np.zeros(NH), forces)


CONTROLLERS = {
    "contact": ContactController,
    "open-loop": OpenLoopKnots,
    "open-loop-knots": OpenLoopKnots,
    "open-loop-setpoint": OpenLoopSetpoint,
    "ff-torque": FeedForwardTorque,
    "ff-pos": FeedForwardPosition,
}
"""Registry name -> controller class; ``"open-loop"`` is ``"open-loop-knots"``."""


def make_controller(name: str, system, params: ContactControllerParams | None = None, **fields):
    """The low-level controller ``name`` (see `CONTROLLERS`) for ``system``; ValueError if unknown.

    The contact controller takes ``params`` (default: its system's,
    ``system.spec.contact``) with ``fields`` replaced; the baselines take none."""
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; valid names: {', '.join(CONTROLLERS)}") from None
    if factory is not ContactController:
        if params is not None or fields:
            raise ValueError(f"the {name} controller takes no parameters")
        return factory(system)
    base = system.spec.contact if params is None else params
    return ContactController(system, replace(base, **fields) if fields else base)

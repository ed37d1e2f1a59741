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
  (``K_ctrl`` = the PD's ``kp``, 200 N m/rad) and no feed-forward torque.
  With ``K_ctrl = K_r`` and a position offset that does not ramp, this is the
  SAME torque as ``ff-torque`` through eq. 24 (``K_r (q_d + tau_ff/K_r - q) =
  K_r (q_d - q) + tau_ff``, also in the stable PD): the two differ only when
  ``K_ctrl != K_r`` (the paper's Table I has them within 1%; measured
  identical in PyBullet).
- ``contact``: `compliance.ContactController` (the paper's controller).

`make_controller(name, system, **kwargs)` builds one by name; `CONTROLLERS`
is the registry.
"""

from __future__ import annotations

import inspect
from dataclasses import fields

import numpy as np

from .compliance import ContactController, ContactControllerParams
from .contact_frames import ContactFrameComputer
from .interface import JointTarget, PlanCache

NH = 16


class _PlanTracker:
    """Common part: the plan cache, the contact frames (for J'F), reset to hold."""

    name = "base"

    def __init__(self, system, dt: float = 0.01, k_ctrl: float = 200.0) -> None:
        self.system = system
        self.dt = float(dt)
        self.k_ctrl = float(k_ctrl)
        self.hand_q = np.asarray(system.hand_q)
        self._plans = PlanCache(self.hand_q)
        self._frames: ContactFrameComputer | None = None
        self.last: dict[str, np.ndarray] = {}

    def reset(self, obs) -> JointTarget:
        q = np.asarray(obs.q)[self.hand_q].copy()
        return JointTarget(float(obs.t), q, np.zeros(NH), np.zeros(NH))

    def feedforward(self, obs, ref, t: float) -> np.ndarray:
        """``tau_ff = Jc(q)' Fbar(t)`` [N m]: the torque that makes the fingertips exert
        the planned forces on the object (statics, eq. 15 without the PD terms)."""
        if self._frames is None:
            self._frames = ContactFrameComputer(self.system)
        frames = self._frames.compute(np.asarray(obs.q))
        Fbar = ref.forces(t)
        self.last = {"Fbar": Fbar.reshape(-1).copy(), "phi": frames.phi.copy()}
        return np.einsum("ijk,ij->k", frames.J, Fbar)


class OpenLoopKnots(_PlanTracker):
    """"Ours w/o ctrl": PD on the planned joints X* (knots, interpolated), no force feedback."""

    name = "open-loop-knots"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        ref = self._plans(plan)
        return JointTarget(t, ref.joints(t), ref.joint_velocities(t), np.zeros(NH))


class OpenLoopSetpoint(_PlanTracker):
    """Open loop on the model's set-point: ``q_d = x*_j + u*_j`` of the step holding t, ``qdot_d = 0``."""

    name = "open-loop-setpoint"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        ref = self._plans(plan)
        return JointTarget(t, ref.setpoint(t), np.zeros(NH), np.zeros(NH))


class FeedForwardTorque(_PlanTracker):
    """"FF+torque": `OpenLoopKnots` plus ``tau_ff = Jc(q)' Fbar(t)`` added to the PD (eq. 24)."""

    name = "ff-torque"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        ref = self._plans(plan)
        tau_ff = self.feedforward(obs, ref, t)
        return JointTarget(t, ref.joints(t), ref.joint_velocities(t), tau_ff)


class FeedForwardPosition(_PlanTracker):
    """"FF+pos": `OpenLoopKnots` with ``q_d + Jc(q)' Fbar(t) / K_ctrl``, no feed-forward torque."""

    name = "ff-pos"

    def update(self, obs, plan) -> JointTarget:
        t = float(obs.t)
        ref = self._plans(plan)
        tau_ff = self.feedforward(obs, ref, t)
        return JointTarget(t, ref.joints(t) + tau_ff / self.k_ctrl, ref.joint_velocities(t),
                           np.zeros(NH))


def _contact(system, dt: float = 0.01, params: ContactControllerParams | None = None, **kw):
    if params is None:
        params = ContactControllerParams(dt=dt, **kw)
    elif kw:
        raise ValueError(f"give the contact controller either params or fields, not both: {sorted(kw)}")
    return ContactController(system, params)


CONTROLLERS = {
    "contact": _contact,
    "open-loop": OpenLoopKnots,
    "open-loop-knots": OpenLoopKnots,
    "open-loop-setpoint": OpenLoopSetpoint,
    "ff-torque": FeedForwardTorque,
    "ff-pos": FeedForwardPosition,
}
"""Registry name -> factory ``(system, **kwargs)``; ``"open-loop"`` is ``"open-loop-knots"``."""


def controller_parameters(name: str) -> tuple[str, ...]:
    """The keyword arguments `make_controller` takes for controller ``name``."""
    if name == "contact":
        return tuple(f.name for f in fields(ContactControllerParams))
    factory = CONTROLLERS.get(name)
    if factory is None:
        return ()
    return tuple(p for p in inspect.signature(factory).parameters if p != "system")


def make_controller(name: str, system, **kwargs):
    """The low-level controller ``name`` (see `CONTROLLERS`) for ``system``; ValueError if unknown.

    ``kwargs`` go over the system's own defaults for that controller
    (``system.spec.controller_defaults``; ``rotz_valve``'s contact controller
    anchors ``q_d`` on the plan's set-point); an explicit ``params`` object is
    complete and takes none of them."""
    try:
        factory = CONTROLLERS[name]
    except KeyError:
        raise ValueError(f"unknown controller {name!r}; valid names: {', '.join(CONTROLLERS)}") from None
    spec = getattr(system, "spec", None)
    if spec is not None and kwargs.get("params") is None:
        kwargs = {**spec.controller_defaults.get(name, {}), **kwargs}
    return factory(system, **kwargs)

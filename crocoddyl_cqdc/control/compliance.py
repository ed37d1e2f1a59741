"""The paper's compliance-based contact controller (Sec. III-B, eqs. 10-23), at 100 Hz.

Per tick, from the measured configuration ``q`` and the tactile forces ``F``
(`Observation.tactile`: force of each fingertip on the object, world frame):

1. contact geometry per fingertip (`ContactFrameComputer`): ``phi_i``,
   normal ``n_i`` (object -> fingertip), ``J_i`` (3 x 16), ``G_i`` (3 x n_o);
2. compliant contact model (eq. 10) ``f_n(phi, phidot) = sigma k log(1 +
   exp(-phi/sigma)) d_n(phidot)`` and its stiffness (eq. 11)
   ``|df_n/dphi| = k d_n / (1 + exp(phi/sigma))``, with ``phidot = n'(J v_r
   - G v_o)`` measured; ``K_c,i = |df_n/dphi| n_i n_i'`` (eq. 12; normal
   stiffness only), set to 0 for a fingertip out of contact (``phi >=
   contact_distance``);
3. object stiffness ``K_o = Gc' Kblk Gc`` (eq. 13). It is singular in
   general (a sphere on a hinge: normal forces exert no torque, so ``K_o =
   0``; few contacts on a free object). It only enters through ``Gbar
   K_o^-1 Gc'`` with ``Gbar = Kblk Gc``, and ``Gbar`` vanishes on the null
   space of ``K_o`` (``w' K_o w = |Kblk^1/2 Gc w|^2``), so we use the
   Moore-Penrose pseudo-inverse (eigenvalues below ``rcond * max`` dropped):
   the ``eps -> 0`` limit of ``(K_o + eps I)^-1`` in that product;
4. force-motion model (eqs. 18-22): ``M = I + kp^-1 Kbar Jc' + Gbar K_o^+
   Gc'``, ``Kbar = Kblk Jc``, ``Fdot = M^-1 Kbar qdot_d``; joint row (eq. 21)
   ``qdot = qdot_d + kd^-1 (kp (q_d - q) - Jc' F)``;
5. linear-quadratic problem (eq. 23) over ``horizon`` steps of ``dt``, state
   ``x = [q; q_d; F]`` (16 + 16 + 12: all four fingertips always, zero
   force weight for those out of contact), input ``u~ = qdot_d``, solved by
   one DDP iteration on a `crocoddyl.ShootingProblem` of `ActionModelLQ`
   nodes built once and rewritten in place (`set_lq_nodes`: Crocoddyl's
   `ActionModelLQR` numbers, without its positive-semidefiniteness check per
   write); one Newton step solves an LQ problem exactly;
6. ``q_d <- q_d + dt u~_0``, ``qdot_d = u~_0``.

Discretization (J, K_c, M frozen over the horizon: the paper's assumption 2).
The ``q_d`` and ``F`` rows are integrators (exact for a held input). The
``q`` row is a first-order lag of rate ``a = kp/kd`` driven by ``q_d``,
``u~`` and ``F``; ``"euler"`` is the explicit Euler step (stable only
for ``dt a < 2``), ``"exact"`` (default) the zero-order-hold solution with
``q_d`` and ``F`` ramping within the step: with ``alpha = exp(-a dt)``,
``beta = 1 - alpha``, ``g0 = beta/a``, ``g1 = dt beta/a - (beta - a dt
alpha)/a^2``::

    q+ = alpha q + beta q_d - g0 kd^-1 Jc' F + ((a g1 + g0) I - g1 kd^-1 Jc' P) u~,
    P = M^-1 Kbar.

Cost per node k (time ``t + k dt``): ``|q - qbar|^2_{w_q} + |q_d - qbar_d|^2_{w_qd}
+ |F - Fbar|^2_{w_F} + |u~ - ubar|^2_{w_u}`` (halved, as Crocoddyl's LQR
writes it; the terminal node without ``u~``, weights times
``terminal_scale``). References from the latest plan (`MPCResult`'s readings):
``qbar`` the planned joints X*, ``Fbar`` the planned fingertip forces (or,
with ``force_reference="net_wrench"``, the least forces in friction cones with
their generalized force on the object: `net_wrench`) scaled per finger to what
the actuators can produce (``torque_limit``),
``qbar_d`` the planned joints (default, ``qd_reference="planned"``) or the
planned set-point ``qbar + spring_offset``, and ``ubar`` the rate of
``qbar_d``. The PD gets eq. 24's feed-forward ``Jc' Fbar``
(``feedforward``), and ``q_d`` stays within ``torque_limit / kp`` of the
measured joints (``max_offset``). The parameters are `ContactControllerParams`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import crocoddyl
import numpy as np

from .._core import ActionModelLQ, set_lq_nodes
from ..systems.allegro import N_FINGERS, N_JOINTS
from .contact_frames import ContactFrameComputer, ContactFrames
from .interface import JointTarget
from .net_wrench import net_wrench_forces, nnls_solver
from .params import ContactControllerParams

NH = N_JOINTS
NF = 3 * N_FINGERS


def dissipation(phidot, v_d: float):
    """d_n of eq. 10: ``1 - phidot/v_d`` below 0, ``(phidot/v_d - 2)^2 / 4`` on ``[0, 2 v_d)``, 0 above."""
    phidot = np.asarray(phidot, dtype=float)
    s = phidot / v_d
    return np.where(s < 0.0, 1.0 - s, np.where(s < 2.0, 0.25 * (s - 2.0) ** 2, 0.0))


def normal_force(phi, phidot, sigma: float, k: float, v_d: float):
    """Compliant normal force, eq. 10 [N]: ``sigma k log(1 + exp(-phi/sigma)) d_n(phidot)``."""
    return sigma * k * np.logaddexp(0.0, -np.asarray(phi, dtype=float) / sigma) * dissipation(phidot, v_d)


def normal_stiffness(phi, phidot, sigma: float, k: float, v_d: float):
    """``|df_n/dphi| = k d_n(phidot) / (1 + exp(phi/sigma))`` [N/m] (eq. 11)."""
    x = np.asarray(phi, dtype=float) / sigma
    return k * dissipation(phidot, v_d) * np.exp(-np.logaddexp(0.0, x))


@dataclass
class ForceMotionModel:
    """Eqs. 12-22 at one configuration; ``x = [q; q_d; F]``, ``u~ = qdot_d``."""

    stiffness: np.ndarray  # (4,) |df_n/dphi| [N/m], 0 out of contact
    active: np.ndarray  # (4,) bool
    Kblk: np.ndarray  # (12, 12)
    Jc: np.ndarray  # (12, 16)
    Gc: np.ndarray  # (12, n_o)
    Ko: np.ndarray  # (n_o, n_o)
    M: np.ndarray  # (12, 12)
    P: np.ndarray  # (12, 16) = M^-1 Kbar: dF/dt per unit qdot_d
    A: np.ndarray  # (44, 44)
    B: np.ndarray  # (44, 16)
    drift_q: np.ndarray = field(default_factory=lambda: np.zeros((NH, NF)))  # q-row gain on F_ff


def force_motion_model(frames: ContactFrames, stiffness: np.ndarray, params: ContactControllerParams
                       ) -> ForceMotionModel:
    """Build K_c, K_o, M (eq. 20/22) and the discrete (A, B) from frozen geometry and stiffness."""
    p = params
    n = frames.normal
    Kblk = np.zeros((NF, NF))
    for i in range(N_FINGERS):
        Kblk[3 * i:3 * i + 3, 3 * i:3 * i + 3] = stiffness[i] * np.outer(n[i], n[i])
    Jc = frames.J.reshape(NF, NH)
    Gc = frames.G.reshape(NF, -1)
    Kbar = Kblk @ Jc
    Gbar = Kblk @ Gc
    Ko = Gc.T @ Gbar
    Ko = 0.5 * (Ko + Ko.T)
    w, V = np.linalg.eigh(Ko)
    keep = w > p.rcond * max(w.max(initial=0.0), 0.0)
    Ko_pinv = (V[:, keep] / w[keep]) @ V[:, keep].T if keep.any() else np.zeros_like(Ko)
    M = np.eye(NF) + Kbar @ Jc.T / p.kp + Gbar @ Ko_pinv @ Gc.T
    P = np.linalg.solve(M, Kbar)
    A, B, drift_q = discretize(Jc, P, p)
    return ForceMotionModel(stiffness=np.asarray(stiffness, float).copy(), active=stiffness > 0,
                            Kblk=Kblk, Jc=Jc, Gc=Gc, Ko=Ko, M=M, P=P, A=A, B=B, drift_q=drift_q)


def discretize(Jc: np.ndarray, P: np.ndarray, params: ContactControllerParams
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete (A, B) of eqs. 21-22 over ``dt``, and the q-row gain on a held feed-forward force."""
    a, c, dt = params.kp / params.kd, 1.0 / params.kd, params.dt
    I = np.eye(NH)
    JcT = Jc.T
    A = np.eye(2 * NH + NF)
    B = np.zeros((2 * NH + NF, NH))
    if params.discretization == "euler":
        A[:NH, :NH] -= dt * a * I
        A[:NH, NH:2 * NH] = dt * a * I
        A[:NH, 2 * NH:] = -dt * c * JcT
        B[:NH] = dt * I
        g0 = dt
    else:
        alpha = np.exp(-a * dt)
        beta = 1.0 - alpha
        g0 = beta / a
        g1 = dt * beta / a - (beta - a * dt * alpha) / a ** 2
        A[:NH, :NH] = alpha * I
        A[:NH, NH:2 * NH] = beta * I
        A[:NH, 2 * NH:] = -g0 * c * JcT
        B[:NH] = (a * g1 + g0) * I - g1 * c * JcT @ P
    B[NH:2 * NH] = dt * I
    B[2 * NH:] = dt * P
    return A, B, g0 * c * JcT


class ContactController:
    """The paper's contact controller (eqs. 10-23) behind the `LowLevelController` protocol."""

    name = "contact"

    def __init__(self, system, params: ContactControllerParams | None = None) -> None:
        self.system = system
        self.params = p = params if params is not None else ContactControllerParams()
        if p.force_reference == "net_wrench":
            nnls_solver()  # a missing scipy says so before the run starts
        self.dt = p.dt
        self.frames = ContactFrameComputer(system)
        self.hand_q = np.asarray(system.hand_q)
        self.hand_v = np.asarray(system.hand_v)
        self.object_v = np.asarray(system.object_v)
        nx = 2 * NH + NF
        self.nx = nx
        zero = np.zeros
        self.nodes = [ActionModelLQ(nx, NH) for _ in range(p.horizon + 1)]
        self.problem = crocoddyl.ShootingProblem(zero(nx), self.nodes[:-1], self.nodes[-1])
        # One thread: an OpenMP region per calc costs far more than six 1-us LQ nodes.
        self.problem.nthreads = 1
        self.solver = crocoddyl.SolverDDP(self.problem)
        self.solver.th_stop = 1e-16
        self.solver.reg_min = 1e-12
        self._R = p.w_u * np.eye(NH)
        self._R0 = zero((NH, NH))
        self._N = zero((nx, NH))
        self._f = zero((p.horizon + 1, nx))  # rows of f, q, r per node (set_problem)
        self._q = zero((p.horizon + 1, nx))
        self._r = zero((p.horizon + 1, NH))
        self._xs = [zero(nx) for _ in range(p.horizon + 1)]
        self._us = [zero(NH) for _ in range(p.horizon)]
        self.q_d = np.array(system.q0)[self.hand_q].copy()
        self.qdot_d = zero(NH)
        if p.max_offset is not None:
            self.max_offset = p.max_offset
        else:
            self.max_offset = 0.05 if p.torque_limit is None else p.torque_limit / p.kp
        self.model: ForceMotionModel | None = None
        self._anchored: object | None = None  # the plan q_d was last anchored on

    # -- the protocol ---------------------------------------------------------
    def reset(self, obs) -> JointTarget:
        self.q_d = np.asarray(obs.q)[self.hand_q].copy()
        self.qdot_d = np.zeros(NH)
        self._anchored = None
        return JointTarget(float(obs.t), self.q_d.copy(), self.qdot_d.copy(), np.zeros(NH))

    def update(self, obs, plan) -> JointTarget:
        p = self.params
        t = float(obs.t)
        q = np.asarray(obs.q)
        v = np.asarray(obs.v)
        F = np.asarray(obs.tactile, dtype=float).reshape(NF)
        frames = self.frames.compute(q)
        phidot = frames.normal_velocity(v[self.hand_v], v[self.object_v])
        stiff = normal_stiffness(frames.phi, phidot, p.sigma, p.k, p.v_d)
        stiff = np.where(frames.phi < p.contact_distance, stiff, 0.0)
        self.model = model = force_motion_model(frames, stiff, p)
        times = t + p.dt * np.arange(p.horizon + 1)
        qbar, qbar_d, Fbar, ubar = self.references(plan, times)
        q_hand = q[self.hand_q]
        if p.force_reference == "net_wrench":
            Fbar = self.net_wrench(Fbar, frames)
        Fbar = self.limit_forces(Fbar, frames.J)
        tau_ff = model.Jc.T @ Fbar[0] if p.feedforward else np.zeros(NH)
        low, high = self.setpoint_bounds(q_hand, tau_ff)
        if p.qd_anchor and plan is not self._anchored:
            self._anchored = plan
            self.q_d = np.clip(qbar_d[0], low, high)
        x0 = np.concatenate([q_hand, self.q_d, F])
        self.set_problem(x0, model, qbar, qbar_d, Fbar, ubar, Fbar[:-1])
        u0 = self.solve()
        u0 = np.clip(u0, -p.max_rate, p.max_rate)
        q_next = np.clip(self.q_d + p.dt * u0, low, high)
        self.qdot_d = (q_next - self.q_d) / p.dt
        target = JointTarget(t, self.q_d.copy(), self.qdot_d.copy(), tau_ff,
                             Fbar[0].reshape(N_FINGERS, 3))
        self.q_d = q_next
        return target

    def setpoint_bounds(self, q_hand: np.ndarray, tau_ff: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Where q_d may be (anti-windup): within ``max_offset`` of q (``windup="offset"``),
        or where ``kp (q_d - q) + tau_ff`` is within the torque limit (``"torque"``)."""
        p = self.params
        if p.windup == "offset" or p.torque_limit is None:
            offset = self.max_offset if p.windup == "offset" else np.inf
            return q_hand - offset, q_hand + offset
        return (q_hand + (-p.torque_limit - tau_ff) / p.kp,
                q_hand + (p.torque_limit - tau_ff) / p.kp)

    # -- the LQ problem ---------------------------------------------------------
    def references(self, plan, times: np.ndarray):
        """(qbar, qbar_d, Fbar, ubar) of ``plan`` at the horizon's knots ``times``."""
        qbar = np.array([plan.joints(s) for s in times])
        if self.params.qd_reference == "setpoint":
            qbar_d = qbar + np.array([plan.spring_offset(s) for s in times])
        else:
            qbar_d = qbar.copy()
        Fbar = np.array([plan.fingertip_forces(s).reshape(NF) for s in times])
        if self.params.u_reference == "input":
            ubar = np.array([plan.joint_rate_command(s) for s in times[:-1]])
        else:
            ubar = np.diff(qbar_d, axis=0) / self.params.dt
        return qbar, qbar_d, Fbar, ubar

    def net_wrench(self, Fbar: np.ndarray, frames: ContactFrames) -> np.ndarray:
        """Each knot's planned forces (knots x 12) without their internal squeeze
        (`net_wrench_forces`, at the measured contact geometry, frozen like J)."""
        forces = net_wrench_forces(Fbar.reshape(-1, N_FINGERS, 3), frames.normal, frames.G,
                                   self.system.friction)
        return forces.reshape(Fbar.shape)

    def limit_forces(self, Fbar: np.ndarray, J: np.ndarray) -> np.ndarray:
        """Scale each finger's planned force (knots x 12) so ``max |J_i' Fbar_i| <= torque_limit``."""
        limit = self.params.torque_limit
        if limit is None:
            return Fbar
        F = Fbar.reshape(Fbar.shape[0], N_FINGERS, 3)
        tau = np.abs(np.einsum("fjk,nfj->nfk", J, F)).max(axis=2)  # (knots, fingers)
        scale = np.minimum(1.0, limit / np.maximum(tau, 1e-12))
        if self.params.force_scaling == "common":  # the net wrench keeps its direction
            scale = np.repeat(scale.min(axis=1, keepdims=True), N_FINGERS, axis=1)
        return (F * scale[:, :, None]).reshape(Fbar.shape)

    def set_problem(self, x0, model: ForceMotionModel, qbar, qbar_d, Fbar, ubar, F_ff) -> None:
        """Write eq. 23 into the LQ nodes in place (`set_lq_nodes`)."""
        p = self.params
        wF = np.repeat(np.where(model.active, p.w_F, 0.0), 3)
        wdiag = np.concatenate([np.full(NH, p.w_q), np.full(NH, p.w_qd), wF])
        R = self._R
        N = self._N
        Qrun = np.diag(wdiag)
        Qterm = Qrun if p.terminal_scale == 1.0 else np.diag(p.terminal_scale * wdiag)
        f, qv, r = self._f, self._q, self._r
        f[:] = 0.0
        r[-1] = 0.0
        for k in range(len(self.nodes)):
            scale = 1.0 if k < p.horizon else p.terminal_scale
            qv[k, :NH] = qbar[k]
            qv[k, NH:2 * NH] = qbar_d[k]
            qv[k, 2 * NH:] = Fbar[k]
            qv[k] *= -(scale * wdiag)
            if p.feedforward and k < p.horizon:
                f[k, :NH] = model.drift_q @ F_ff[k]
            if k < p.horizon:
                r[k] = -R @ ubar[k]
        # One binding call for the horizon (a call per node converted every matrix again).
        set_lq_nodes(self.nodes, model.A, model.B, N, Qrun, R, Qterm, self._R0, f, qv, r)
        self._written = (model, Qrun, Qterm)
        self.problem.x0 = x0

    def lq(self) -> list[tuple[np.ndarray, ...]]:
        """``(A, B, f, Q, q, R, r)`` of each node as `set_problem` last wrote them."""
        model, Qrun, Qterm = self._written
        last = self.params.horizon
        return [(model.A, model.B, self._f[k].copy(), Qrun if k < last else Qterm,
                 self._q[k].copy(), self._R if k < last else self._R0, self._r[k].copy())
                for k in range(last + 1)]

    def solve(self) -> np.ndarray:
        """One DDP iteration (exact for the LQ problem); returns ``u~_0``."""
        x0 = self.problem.x0
        for x in self._xs:
            x[:] = x0
        self.solver.solve(self._xs, self._us, 1, False, 1e-12)
        return np.array(self.solver.us[0])

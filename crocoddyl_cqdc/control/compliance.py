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
``terminal_scale``). References from the latest plan (`PlanReference`):
``qbar`` the planned joints X*, ``Fbar`` the planned fingertip forces
scaled per finger to what the actuators can produce (``torque_limit``),
``qbar_d`` the planned joints (default, ``qd_reference="planned"``) or the
planned set-point ``qbar + spring_offset``, and ``ubar`` the rate of
``qbar_d`` (``u_reference``). The PD gets eq. 24's feed-forward ``Jc' Fbar``
(``feedforward``), and ``q_d`` stays within ``torque_limit / kp`` of the
measured joints (``max_offset``).

Defaults for the PyBullet plant, each from a measurement (see each
parameter's docstring): ``k = 1e6`` (rigid contact), ``w_F = 1e-4``,
``torque_limit = 0.7``; the authors' values are kept for the rest.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import crocoddyl
import numpy as np

from .._core import ActionModelLQ, set_lq_nodes
from .contact_frames import N_FINGERS, ContactFrameComputer, ContactFrames
from .interface import JointTarget, PlanCache

NH = 16
NF = 3 * N_FINGERS


@dataclass(frozen=True)
class ContactControllerParams:
    """Parameters of `ContactController` (defaults: the paper's and its authors' values where they give one)."""

    sigma: float = 1e-3
    """Smoothing length of the compliant model, eq. 10 [m] (authors: 0.001)."""
    k: float = 1e6
    """Stiffness of the compliant model, eq. 10 [N/m] (authors: 500), set from a measurement
    of the plant: a fingertip pressed into the held sphere in PyBullet stays at a
    penetration of 0.010 mm while its normal force rises from 1.1 to 10.1 N (joint offset
    0.02 -> 0.06 rad), i.e. dF/dphi > 9e5 N/m: PyBullet's contact is rigid next to the
    joint spring (K_r / |J|^2 ~ 4e4-8e4 N/m at the fingertip), and eq. 18's series
    compliance is then the joint's, as in the plant. With the authors' 500 N/m the model
    predicted ~12 N/rad of fingertip force where the plant gives thousands; the LQ
    over-commanded, the contacts chattered and the sphere turned backwards (-0.1 to -0.3
    rad/s)."""
    v_d: float = 0.1
    """Dissipation velocity of d_n, eq. 10 [m/s] (authors: 0.1)."""
    kp: float = 200.0
    """Joint stiffness K_r = kp I of eqs. 15-22 [N m/rad] (the model's K_r = 200)."""
    kd: float = 2.0
    """Joint damping D_r = kd I of eqs. 15-22 [N m s/rad]. Not given by the paper; 2 makes
    the joint lag kd/kp = 10 ms = one controller step (dt kp/kd = 1, so even the explicit
    discretization is stable). Use the same value in the joint PD."""
    dt: float = 0.01
    """Controller step [s] (paper: 100 Hz)."""
    horizon: int = 5
    """Steps of the linear MPC, eq. 23 (authors: 5)."""
    w_q: float = 1e-3
    """Weight on q - qbar [1/rad^2] (authors: 1e-3)."""
    w_qd: float = 0.5
    """Weight on q_d - qbar_d [1/rad^2] (authors: 0.5)."""
    w_F: float = 1e-4
    """Weight on F - Fbar per fingertip in contact [1/N^2] (authors: 1.0, with k = 500).
    The authors' 1.0 balanced force against motion for a soft contact (1 N of error = 2-4
    mm of displacement at k = 500); with the rigid contact (``k`` above) a force error is
    corrected by micro-radians of q_d, so at 1.0 the force term (tens of N^2) outweighs the
    set-point term (0.5 x (0.01 rad)^2) by ~1e5 and the LQ became a pure force loop that
    pinned the joints at the torque limit and stopped the motion (0.02-0.19 rad/s). 1e-4
    makes 1 N of force error cost as much as a 0.014 rad set-point error. Chosen from
    {1, 1e-2, 1e-4} on two 4 s runs (0.10/0.14/0.42 rad/s mean): partly tuned, see the
    report."""
    w_u: float = 0.5
    """Weight on u~ - ubar [s^2/rad^2] (authors: 0.5)."""
    terminal_scale: float = 1.0
    """Terminal weights W_qN, W_qdN, W_FN = this times the running ones (not given; 1)."""
    contact_distance: float = 3e-3
    """A fingertip is in contact when phi < this [m] (the paper's contact events, Fig. 6)."""
    rcond: float = 1e-9
    """Relative eigenvalue cutoff of the pseudo-inverse of K_o (eq. 13) [-]."""
    discretization: Literal["exact", "euler"] = "exact"
    """Discretization of the q row (eq. 21), see the module docstring."""
    qd_reference: Literal["setpoint", "planned"] = "planned"
    """Reference of q_d: the planned q* (default) or the planned set-point q* + offset.
    With the feed-forward on, the set-point counts the planned squeeze twice: the model's
    spring offset IS the torque that balances the planned forces (K_r (q + u - q+) = J'
    lambda), and tau_ff = J' Fbar adds it again. "planned" + feed-forward is the FF+torque
    baseline's target with the force feedback on top. Measured (rotz_sphere, 10 s, seeds
    0/1): 0.42/0.31 rad/s, slippage 0.26/0.19 x 1e-3; set-point: 0.46/0.39, 0.23/0.51."""
    qd_anchor: bool = False
    """When a new plan arrives, set q_d to its reference ``qbar_d`` at that time (within
    ``max_offset`` of q), and let the LQ move it from there (not in the paper). The model's
    input is a set-point relative to the joints measured at the plan's start (the spring
    pulled toward ``q + u*_0``), so with ``qd_reference="setpoint"`` q_d's reference steps
    by up to ``u_bound`` at every plan; the LQ's rate cost (``w_u`` on ``u~ - ubar``, ``ubar``
    the reference's rate within the plan) does not follow such steps, and without the anchor
    q_d lags the set-point the plan's pushes need. Off by default (``rotz_valve`` turns it
    on, `SceneSpec.controller_defaults`). Measured with ``qd_reference="setpoint"``, no
    feed-forward (the set-point already holds the squeeze) and ``max_offset=0.05``: rotz_valve
    20 s, seeds 0-19: 1.10 turns (0.69-1.41) with the anchor; seeds 0-4: 1.05 with it, 0.66
    without it (these defaults: 0.57 over seeds 0-9). 10 s, seeds 0-9: rotz_sphere 0.59 rad/s
    slipping 0.15e-3 m^2/s^2 (these defaults: 0.31, 0.04e-3), rotz_cuboid 0.54 rad/s, 0.36e-3
    (0.26, 0.15e-3), free_sphere's SO(3) goal 0.71 rad off at the end (0.34)."""
    u_reference: Literal["setpoint_rate", "command"] = "setpoint_rate"
    """Reference ``ubar`` of the input ``u~ = qdot_d``. ``"setpoint_rate"`` (default): the
    rate of q_d's own reference, ``(qbar_d(t + dt) - qbar_d(t)) / dt``. ``"command"``:
    ``u*/h`` (a literal reading of eq. 23). The model's input is a displacement of the spring's
    set-point RELATIVE to the current joints (set-point ``q + u``), not a set-point
    increment, so ``u*/h`` is no velocity of anything: tracking it made q_d run away at up
    to 0.5 rad/s per joint until the anti-windup clamp (``max_offset``) held it 0.05 rad
    (10 N m on K_r = 200) from q, which saturated the 0.7 N m joints."""
    feedforward: bool = True
    """Add tau_ff = Jc' Fbar (eq. 24's feed-forward) to the PD, and model it in the q row
    (drift kd^-1 Jc' Fbar). On by default: the paper's eq. 24 has it ("we add the
    feed-forward torque used in baseline methods"), though its eq. 15 omits it. Fbar is the
    actuator-limited reference (``torque_limit``). Measured on rotz_sphere (10 s, seeds 0
    and 1): 0.46 / 0.39 rad/s with it, 0.43 / 0.26 without; slippage 0.23 / 0.51 vs 0.32 /
    0.38 (x 1e-3)."""
    max_rate: float = 10.0
    """Clamp on |qdot_d| per joint [rad/s]: a safety net, not part of the paper."""
    max_offset: float | None = None
    """Anti-windup: q_d is kept within q +- this [rad] (not in the paper). A finger that is
    blocked (or torque-limited) otherwise integrates q_d without bound while its measured
    force stays short of the plan. None (default): ``torque_limit / kp`` (0.0035 rad for
    0.7 N m on K_r = 200), the largest offset whose PD torque the actuator can deliver;
    beyond it the torque saturates and a larger offset only adds windup (0.05 without a
    torque limit). Measured on rotz_sphere (10 s, seeds 0/1/4): with 0.05 the joints sat at
    the limit (RMS 0.25-0.37 N m), 0.18-0.42 rad/s, slippage 0.19-0.61 x 1e-3; with
    0.0035: RMS 0.04 N m, 0.33 rad/s, slippage 0.04 x 1e-3."""

    contact_reference: Literal["surface", "planned"] = "planned"
    """What a fingertip with a planned contact tracks. ``"planned"`` (default): the planned
    joints X* as they are. ``"surface"``: X* moved, per finger and knot, along the contact
    normal until the fingertip touches the MEASURED object (`ContactController.surface_shift`)
    when the finger's actuator-limited planned normal force exceeds ``approach_force``.
    Motivation: the MPC's smoothed model (kappa = 100 /m) transmits force at a distance, so
    X* holds the pushing fingertips 7-17 mm (median, plan's first knot, rotz_valve seed 0)
    off the object, where the rigid plant transmits nothing; with X* as the reference a
    finger that touches is pulled back: its q_d sits at q - 0.0035 rad (the ``max_offset``
    bound) and its PD torque cancels the feed-forward (ring finger in contact: Fbar 9.8 N,
    tau_ff up to 0.7 N m, net joint torque 0.1 N m, measured force 0.14 N). NOT the default
    because it made the valve worse: rotz_valve 20 s seed 0, 3.81 rad with "planned", 0.70
    rad with "surface" (approach_force 0.1 N) and 0.97 rad (1.0 N): the fingers then stay
    on the valve (ring/thumb 1 make, 0 breaks), the MPC, seeing them close, keeps planning
    large forces for them, and the valve is pinched instead of turned. (Measured before the
    valve's tactile friction sign was corrected; with it, seeds 0-9: 0.34 turn against
    0.57.)"""
    approach_force: float = 0.1
    """A finger has a planned contact (``contact_reference="surface"``, ``no_retract``) when
    its planned normal force (after ``torque_limit``) exceeds this [N]."""
    no_retract: bool = False
    """For a finger with a planned contact, drop the part of ``q_d - q`` that pulls the
    fingertip off the object (``J_i' n_i`` direction), so the PD cannot cancel the planned
    push. Off by default: rotz_valve 20 s seed 0 gave 0.51 rad (approach_force 0.1 N) and
    1.15 rad (1.0 N) against 3.81 rad without it; same failure as ``"surface"`` (fingers
    pinned on the valve, 0-1 breaks for three fingers). With the valve's corrected tactile
    friction sign, seeds 0-9: 0.19 turn against 0.57."""

    torque_limit: float | None = 0.7
    """Actuator limit per joint [N m] that the force references must respect (None: no
    limit). Each finger's planned force is scaled down, at every knot, so that the joint
    torque producing it, ``|J_i' Fbar_i|``, is within this limit (statics with J frozen,
    the paper's assumption 2). Physical reason: the CQDC plan squeezes with 30-130 N in
    total (set-point offsets of up to 0.05 rad on K_r = 200), while 0.7 N m per joint (the
    real Allegro, `PyBulletSettings.torque_limit`) holds at most ~14 N at a fingertip;
    tracking an unreachable force saturates every joint of the finger and leaves no torque
    for the planned motion. Set it to the plant's limit. The per-finger scaling changes the
    net force on the object: on rotz_valve (20 s, seed 0) the plan's fingertip forces give
    the hinge +0.009 N m (mean over the controller ticks) out of 0.35 N m of per-finger
    torques, the scaled ones -0.070 N m, against the motion. A limit that kept the net
    wrench (the internal squeeze cut to the friction cones first, then one factor for all
    fingers) was tried and dropped: valve 0.49 turn (seeds 0-9, against 0.56), rotz_sphere
    0.30 rad/s (seeds 0-4, against 0.33), measured while the valve's tactile friction had
    the wrong sign. With it corrected, no limit (and ``max_offset=0.0035``) turns the valve
    0.99 / 0.79 turn (seeds 0-9 / 10-19) against 0.57 / 0.63 with the limit, with 10 times
    the slippage, and slips more than ff-pos on rotz_sphere (0.18e-3 m^2/s^2): the limit
    stays the default (README, complex tasks)."""

    def __post_init__(self) -> None:
        optional = [name for name in ("max_offset", "torque_limit") if getattr(self, name) is not None]
        for name in ("sigma", "k", "v_d", "kp", "kd", "dt", "contact_distance", "rcond",
                     "max_rate", *optional):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name} must be positive and finite, got {getattr(self, name)}")
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {self.horizon}")
        for name in ("w_q", "w_qd", "w_F", "terminal_scale", "approach_force"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) >= 0.0):
                raise ValueError(f"{name} must be >= 0 and finite, got {getattr(self, name)}")
        if not (np.isfinite(self.w_u) and self.w_u > 0.0):
            raise ValueError(f"w_u must be positive and finite (the LQ problem needs it), got {self.w_u}")
        if self.discretization not in ("exact", "euler"):
            raise ValueError(f"discretization must be 'exact' or 'euler', got {self.discretization!r}")
        if self.u_reference not in ("setpoint_rate", "command"):
            raise ValueError(f"u_reference must be 'setpoint_rate' or 'command', got {self.u_reference!r}")
        if self.contact_reference not in ("surface", "planned"):
            raise ValueError(f"contact_reference must be 'surface' or 'planned', got {self.contact_reference!r}")
        if self.qd_reference not in ("setpoint", "planned"):
            raise ValueError(f"qd_reference must be 'setpoint' or 'planned', got {self.qd_reference!r}")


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
        self.dt = p.dt
        self.frames = ContactFrameComputer(system)
        self.hand_q = np.asarray(system.hand_q)
        self.hand_v = np.asarray(system.hand_v)
        self.object_v = np.asarray(system.object_v)
        self._plans = PlanCache(self.hand_q)
        nx = 2 * NH + NF
        self.nx = nx
        zero = np.zeros
        self.nodes = [ActionModelLQ(nx, NH) for _ in range(p.horizon + 1)]
        self.problem = crocoddyl.ShootingProblem(zero(nx), self.nodes[:-1], self.nodes[-1])
        # One thread: Crocoddyl's default (2 here) opens an OpenMP region per calc/calcDiff,
        # which for six 1-us LQR nodes cost 12-25 ms per solve on a loaded two-core machine
        # (measured: 26 ms per tick with 2 threads, 0.3-0.8 ms with 1).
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
        self.last: dict[str, np.ndarray] = {}
        self.model: ForceMotionModel | None = None
        self._anchored: object | None = None  # the plan reference q_d was last anchored on

    # -- the protocol ---------------------------------------------------------
    def reset(self, obs) -> JointTarget:
        self.q_d = np.asarray(obs.q)[self.hand_q].copy()
        self.qdot_d = np.zeros(NH)
        self.last = {}
        self._anchored = None
        return JointTarget(float(obs.t), self.q_d.copy(), self.qdot_d.copy(), np.zeros(NH))

    def update(self, obs, plan) -> JointTarget:
        p = self.params
        t = float(obs.t)
        q = np.asarray(obs.q)
        v = np.asarray(obs.v)
        F = np.asarray(obs.tactile, dtype=float)[:N_FINGERS].reshape(NF)
        frames = self.frames.compute(q)
        phidot = frames.normal_velocity(v[self.hand_v], v[self.object_v])
        stiff = normal_stiffness(frames.phi, phidot, p.sigma, p.k, p.v_d)
        stiff = np.where(frames.phi < p.contact_distance, stiff, 0.0)
        self.model = model = force_motion_model(frames, stiff, p)
        ref = self._plans(plan)
        times = t + p.dt * np.arange(p.horizon + 1)
        qbar, qbar_d, Fbar, ubar = self.references(ref, times)
        q_hand = q[self.hand_q]
        offset = self.max_offset
        Fbar = self.limit_forces(Fbar, frames.J)
        if p.contact_reference == "surface":
            shift = self.surface_shift(frames, q_hand, qbar, Fbar)
            qbar, qbar_d = qbar + shift, qbar_d + shift
            if p.u_reference == "setpoint_rate":
                ubar = np.diff(qbar_d, axis=0) / p.dt
        else:
            shift = np.zeros_like(qbar)
        if p.qd_anchor and ref is not self._anchored:
            self._anchored = ref
            self.q_d = np.clip(qbar_d[0], q_hand - offset, q_hand + offset)
        x0 = np.concatenate([q_hand, self.q_d, F])
        self.set_problem(x0, model, qbar, qbar_d, Fbar, ubar, Fbar[:-1])
        u0 = self.solve()
        u0 = np.clip(u0, -p.max_rate, p.max_rate)
        tau_ff = model.Jc.T @ Fbar[0] if p.feedforward else np.zeros(NH)
        self.last = {"phi": frames.phi.copy(), "stiffness": stiff, "F": F.copy(),
                     "Fbar": Fbar[0].copy(), "u0": u0.copy(), "active": model.active.copy(),
                     "shift": shift[0].copy()}
        q_next = np.clip(self.q_d + p.dt * u0, q_hand - offset, q_hand + offset)
        if p.no_retract:
            q_next = self.no_retract(frames, q_hand, q_next, Fbar[0])
        self.qdot_d = (q_next - self.q_d) / p.dt
        target = JointTarget(t, self.q_d.copy(), self.qdot_d.copy(), tau_ff)
        self.q_d = q_next
        return target

    # -- the LQ problem ---------------------------------------------------------
    def references(self, ref, times: np.ndarray):
        """(qbar, qbar_d, Fbar, ubar) at the horizon's knots ``times``."""
        qbar = np.array([ref.joints(s) for s in times])
        if self.params.qd_reference == "setpoint":
            qbar_d = qbar + np.array([ref.spring_offset(s) for s in times])
        else:
            qbar_d = qbar.copy()
        Fbar = np.array([ref.forces(s).reshape(NF) for s in times])
        if self.params.u_reference == "setpoint_rate":
            ubar = np.diff(qbar_d, axis=0) / self.params.dt
        else:
            ubar = np.array([ref.command_velocity(s) for s in times[:-1]])
        return qbar, qbar_d, Fbar, ubar

    def surface_shift(self, frames: ContactFrames, q_hand: np.ndarray, qbar: np.ndarray,
                      Fbar: np.ndarray) -> np.ndarray:
        """Joint shift (knots x 16) that puts each planned contact's fingertip on the measured surface.

        For finger ``i`` at knot ``k`` with an actuator-limited planned normal force ``-n_i'
        Fbar_ik`` above ``approach_force``, the distance the fingertip would have at the
        planned joints (measured object, geometry frozen: assumption 2) is ``phi_hat = phi_i +
        g_i' (qbar_k - q)``, ``g_i = J_i' n_i``; if positive, the shift is the minimum-norm
        joint motion that closes it, ``-g_i phi_hat / |g_i|^2`` (finger i's joints only, as
        ``J_i`` is). Linear in ``qbar`` and independent of ``q`` to first order, so it is a
        target, not a feedback on ``phi`` of gain -1 (which would oscillate)."""
        p = self.params
        shift = np.zeros_like(qbar)
        F = Fbar.reshape(Fbar.shape[0], N_FINGERS, 3)
        for i in range(N_FINGERS):
            g = frames.J[i].T @ frames.normal[i]
            gg = float(g @ g)
            if gg < 1e-12:
                continue
            fn = -F[:, i] @ frames.normal[i]  # (knots,) planned push along -n
            gap = frames.phi[i] + (qbar - q_hand) @ g
            gap = np.where(fn > p.approach_force, np.maximum(gap, 0.0), 0.0)
            shift -= np.outer(gap, g / gg)
        return shift

    def no_retract(self, frames: ContactFrames, q_hand, q_next, Fbar0) -> np.ndarray:
        """Remove, for each finger with a planned push, the part of ``q_d - q`` that pulls the
        fingertip off the object (``g_i' (q_d - q) < 0``, ``g_i = J_i' n_i``)."""
        F = Fbar0.reshape(N_FINGERS, 3)
        q_next = q_next.copy()
        for i in range(N_FINGERS):
            g = frames.J[i].T @ frames.normal[i]
            gg = float(g @ g)
            if gg < 1e-12 or -F[i] @ frames.normal[i] <= self.params.approach_force:
                continue
            c = float(g @ (q_next - q_hand))  # phi grows along +g: c > 0 retracts the fingertip
            if c > 0.0:
                q_next -= g * c / gg
        return q_next

    def limit_forces(self, Fbar: np.ndarray, J: np.ndarray) -> np.ndarray:
        """Scale each finger's planned force (knots x 12) so ``max |J_i' Fbar_i| <= torque_limit``."""
        limit = self.params.torque_limit
        if limit is None:
            return Fbar
        F = Fbar.reshape(Fbar.shape[0], N_FINGERS, 3)
        tau = np.abs(np.einsum("fjk,nfj->nfk", J, F)).max(axis=2)  # (knots, fingers)
        scale = np.minimum(1.0, limit / np.maximum(tau, 1e-12))
        return (F * scale[:, :, None]).reshape(Fbar.shape)

    def set_problem(self, x0, model: ForceMotionModel, qbar, qbar_d, Fbar, ubar, F_ff) -> None:
        """Write eq. 23 into the LQ nodes in place (`set_lq_nodes`)."""
        p = self.params
        wF = np.repeat(np.where(model.active, p.w_F, 0.0), 3)
        wdiag = np.concatenate([np.full(NH, p.w_q), np.full(NH, p.w_qd), wF])
        R = self._R
        N = self._N
        # (A, B, f, Q, q, R, r) per node, for tests and diagnostics (f, q, r are rows
        # of buffers: valid until the next call).
        self.lq = []
        Qrun = np.diag(wdiag)
        Qterm = Qrun if p.terminal_scale == 1.0 else np.diag(p.terminal_scale * wdiag)
        f, qv, r = self._f, self._q, self._r
        f[:] = 0.0
        r[-1] = 0.0
        for k in range(len(self.nodes)):
            scale = 1.0 if k < p.horizon else p.terminal_scale
            Q = Qrun if k < p.horizon else Qterm
            qv[k, :NH] = qbar[k]
            qv[k, NH:2 * NH] = qbar_d[k]
            qv[k, 2 * NH:] = Fbar[k]
            qv[k] *= -(scale * wdiag)
            if p.feedforward and k < p.horizon:
                f[k, :NH] = model.drift_q @ F_ff[k]
            if k < p.horizon:
                r[k] = -R @ ubar[k]
            self.lq.append((model.A, model.B, f[k], Q, qv[k], R if k < p.horizon else self._R0, r[k]))
        # One binding call for the horizon (a call per node converted every matrix again).
        set_lq_nodes(self.nodes, model.A, model.B, N, Qrun, R, Qterm, self._R0, f, qv, r)
        self.problem.x0 = x0

    def solve(self) -> np.ndarray:
        """One DDP iteration (exact for the LQ problem); returns ``u~_0``."""
        x0 = self.problem.x0
        for x in self._xs:
            x[:] = x0
        self.solver.solve(self._xs, self._us, 1, False, 1e-12)
        return np.array(self.solver.us[0])

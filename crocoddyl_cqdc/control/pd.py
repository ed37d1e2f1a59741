"""The joint PD with gravity compensation and feed-forward (eq. 24), at 1 kHz, in stable form.

Eq. 24: ``tau = tau_g + K_r (q_d - q) + D_r (qdot_d - qdot) + tau_ff``.

The Allegro hand's joint-space inertia is tiny (distal joints ~1.4e-5 kg m^2,
smallest eigenvalue of the hand's mass matrix ~5e-6 kg m^2). Explicit PD on a
plant integrated with (semi-implicit) Euler at ``dt`` is stable only for
``kp dt^2 / I < 4`` (about 4 dt D / I too, for the damping): with ``K_r =
200`` and ``dt = 1e-3`` that needs ``I > 5e-5``, so it saturates bang-bang.

`JointPD` (``mode="implicit"``, default) evaluates the PD at the NEXT state
predicted with the hand's mass matrix ``M`` (stable PD, Tan, Liu and Turk
2011, with the spring taken at ``q + dt (v + dt a)``, i.e. consistent with a
semi-implicit Euler plant ``v+ = v + dt a``, ``q+ = q + dt v+``)::

    (M + dt D + dt^2 K) a = K (q_d+ - q - dt v) + D (qdot_d - v) + tau_ff
    tau_pd = K (q_d+ - q - dt (v + dt a)) + D (qdot_d - (v + dt a))
    tau    = tau_g + tau_pd + tau_ff

with ``q_d+`` the target at ``t + dt``. On the linear model ``M a = tau -
tau_g`` this is backward Euler of the spring-damper: unconditionally stable
(`closed_loop_matrix`). Tan et al.'s original drops the ``dt^2 K`` term in
the left-hand side; it is then stable for ``dt K < D`` roughly, which the
default gains meet too, but the form above needs no condition.

What the prediction leaves out: a link blocked by a contact does not move,
while the prediction lets it (free motion), so for a blocked finger
``tau - tau_g = M (M + dt D + dt^2 K)^-1 (K e + D ed + tau_ff)``, a fraction
of the spring torque ``K e`` (and of the feed-forward) that eq. 24 means,
as small as the joint's inertia is next to ``dt D``. ``prediction="contact"``
keeps every fingertip that touches the object (the plant's
`blocked_directions`, rows ``g = J(p)' n``) on it in the prediction when the
free prediction would push it in: the least change of ``a`` (in the metric
of ``M + dt D + dt^2 K``) with ``g' (v + dt a) = 0``. Along a blocked
direction the PD then gives eq. 24's torque as written; free directions keep
the stable form. ``"free"`` (Tan et al.'s prediction) is the default.
``prediction="tactile"`` does the same with what a robot has, not the
simulator's contact points (`TactileBlocking`): a fingertip whose measured
force exceeds ``contact_force`` is blocked along that force, ``g = -J' F /
|F|``; one the hand's model puts within ``contact_gap`` of the estimated
object is blocked along the model's normal, ``g = J' n`` (a touch too light
for the sensors, which the free prediction would never press harder). ``J``
is the fingertip's Jacobian from the hand's model at the measured ``q``.

Gains: ``K_r = kp I`` and ``D_r = kd I``, the hand's `allegro.JOINT_STIFFNESS`
(the model's, so that a set-point offset produces the torque the MPC planned
with) and `allegro.JOINT_DAMPING` (the contact controller's eq. 21 value).
Over a control tick the target ramps:
``q_d(t) = target.q_d + (t - target.t) target.qdot_d`` (`JointTarget.position`).

The mass matrix and gravity come from the plant (`PyBulletEnv.hand_mass_matrix()`,
`hand_gravity()`, ``dynamics="plant"``) or from the hand's own model, the same URDF
through Pinocchio (`PinocchioHandDynamics`, ``dynamics="model"``): `torque` takes them
as arrays, so either works.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from ..systems.allegro import JOINT_DAMPING, JOINT_STIFFNESS
from ..systems.kinematics import tangent_basis
from .interface import JointTarget


@dataclass(frozen=True)
class JointPDParams:
    """Gains of the joint PD (eq. 24)."""

    kp: float = JOINT_STIFFNESS
    """K_r = kp I [N m/rad]."""
    kd: float = JOINT_DAMPING
    """D_r = kd I [N m s/rad]."""
    dt: float = 1e-3
    """PD step [s]: the plant's (1 kHz)."""
    mode: Literal["implicit", "explicit"] = "implicit"
    """``implicit``: stable PD with the mass matrix; ``explicit``: eq. 24 as written."""
    prediction: Literal["free", "contact", "tactile"] = "free"
    """Implicit mode's predicted next state: ``"free"`` (default: free motion, Tan et al.),
    ``"contact"`` (fingertips touching the object, by the plant's contact points, stay on
    it) or ``"tactile"`` (fingertips measuring a force stay on it); see the module
    docstring."""
    dynamics: Literal["plant", "model"] = "plant"
    """Where the mass matrix and gravity come from: the plant, or the hand's model."""
    contact_force: float = 0.15
    """A measured fingertip force above this blocks the finger (``"tactile"``) [N]: 3 sigma
    of a run's tactile noise (0.05 N a component)."""
    contact_gap: float = 1e-3
    """A fingertip the model puts closer to the object than this is blocked too
    (``"tactile"``) [m]."""
    stick: bool | Literal["coulomb"] = False
    """With ``"tactile"``: True, a fingertip felt in contact is also held along the two
    directions across its force (it sticks), so the PD gives the full torque of eq. 24 for
    the tangential force asked of it too; ``"coulomb"``, held on the model's normal and
    across it within the friction cone of the scene's ``mu`` (it slides beyond); False,
    along its force only (it may slide)."""

    def __post_init__(self) -> None:
        if not (self.kp >= 0 and self.kd >= 0 and self.dt > 0):
            raise ValueError(f"need kp, kd >= 0 and dt > 0, got {self.kp}, {self.kd}, {self.dt}")
        if self.mode not in ("implicit", "explicit"):
            raise ValueError(f"mode must be 'implicit' or 'explicit', got {self.mode!r}")
        if self.prediction not in ("free", "contact", "tactile"):
            raise ValueError("prediction must be 'free', 'contact' or 'tactile', got "
                             f"{self.prediction!r}")
        if self.dynamics not in ("plant", "model"):
            raise ValueError(f"dynamics must be 'plant' or 'model', got {self.dynamics!r}")
        if not (isinstance(self.stick, (bool, np.bool_)) or self.stick == "coulomb"):
            raise ValueError(f"stick must be true, false or 'coulomb', got {self.stick!r}")
        for name in ("contact_force", "contact_gap"):
            if not (np.isfinite(getattr(self, name)) and getattr(self, name) > 0.0):
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")


class JointPD:
    """Eq. 24 at 1 kHz; `torque(q, v, target, t, mass_matrix, gravity)` -> 16 torques [N m]."""

    def __init__(self, params: JointPDParams | None = None, *, kp: float | None = None,
                 kd: float | None = None, dt: float | None = None, mode: str | None = None,
                 prediction: str | None = None) -> None:
        base = params if params is not None else JointPDParams()
        over = {k: v for k, v in dict(kp=kp, kd=kd, dt=dt, mode=mode,
                                      prediction=prediction).items() if v is not None}
        self.params = JointPDParams(**{**base.__dict__, **over})
        self.dt = self.params.dt
        self._mass: object = None
        self._mass_inv: np.ndarray | None = None
        self._reactions: np.ndarray | None = None  # the last Coulomb prediction's

    @property
    def needs_contacts(self) -> bool:
        """Whether `torque` uses the plant's blocked directions (``prediction="contact"``)."""
        return self.params.mode == "implicit" and self.params.prediction == "contact"

    @property
    def needs_tactile(self) -> bool:
        """Whether `torque` uses blocked directions from the tactile forces
        (``prediction="tactile"``, `TactileBlocking`)."""
        return self.params.mode == "implicit" and self.params.prediction == "tactile"

    def torque(self, q: np.ndarray, v: np.ndarray, target: JointTarget, t: float,
               mass_matrix: np.ndarray | None = None, gravity: np.ndarray | None = None,
               blocked: np.ndarray | None = None) -> np.ndarray:
        """Joint torques at time ``t`` from the hand's ``q``, ``v`` (16 each).

        ``mass_matrix`` (16 x 16, required in implicit mode) and ``gravity``
        (16, the generalized gravity torque ``tau_g`` to compensate; zeros if None).
        ``blocked`` (m x 16, `PyBulletEnv.blocked_directions` or `TactileBlocking.rows`, or
        `FrictionCones`) is used with ``prediction="contact"`` or ``"tactile"`` only.
        """
        p = self.params
        K, D, dt = p.kp, p.kd, p.dt
        tau_g = np.zeros(np.size(q)) if gravity is None else np.asarray(gravity, dtype=float)
        tau_ff = target.tau_ff
        if p.mode == "explicit":
            return tau_g + K * (target.position(t) - q) + D * (target.qdot_d - v) + tau_ff
        if mass_matrix is None:
            raise ValueError("the implicit (stable) PD needs the hand's mass matrix")
        e = target.position(t + dt) - q - dt * v
        ed = target.qdot_d - v
        inverse = self._inverse(mass_matrix)
        a = inverse @ (K * e + D * ed + tau_ff)
        if p.prediction != "free" and isinstance(blocked, FrictionCones):
            a = self._keep_in_cones(a, v, blocked, inverse)
        elif p.prediction != "free" and blocked is not None and len(blocked):
            a = self._keep_contacts(a, v, np.asarray(blocked, dtype=float), inverse)
        tau_pd = K * (e - dt * dt * a) + D * (ed - dt * a)
        return tau_g + tau_pd + tau_ff

    def _keep_contacts(self, a: np.ndarray, v: np.ndarray, blocked: np.ndarray,
                       inverse: np.ndarray) -> np.ndarray:
        """``a`` changed least (metric ``inverse^-1``) so that the fingertips the free
        prediction pushes into the object keep ``g' (v + dt a) = 0``."""
        dt = self.params.dt
        rate = blocked @ (v + dt * a)
        into = rate < 0.0
        if not into.any():
            return a
        G = blocked[into]
        # Parallel rows (fingertips blocked along one joint direction) make S singular.
        S = G @ inverse @ G.T
        multiplier = np.linalg.lstsq(S, rate[into] / dt, rcond=1e-12)[0]
        return a - inverse @ (G.T @ multiplier)

    def _keep_in_cones(self, a: np.ndarray, v: np.ndarray, cones: "FrictionCones",
                       inverse: np.ndarray) -> np.ndarray:
        """``a`` plus the reactions ``G' lambda`` of the fingertips in `cones`, with
        ``lambda`` the Coulomb reactions of the prediction's velocities ``G (v + dt a)``
        (normal first, then the two tangents, per fingertip), by projected Gauss-Seidel."""
        if not len(cones.mu):
            return a
        dt = self.params.dt
        G = cones.rows.reshape(-1, a.size)
        free = G @ (v + dt * a)
        if np.all(free[0::3] >= 0.0):  # every fingertip leaves the object: no reaction
            return a
        S = dt * (G @ inverse @ G.T)
        # warm start: over a control tick the same fingertips are held, 1 ms apart
        last = self._reactions
        lam = last.copy() if last is not None and last.shape == (G.shape[0],) else np.zeros(G.shape[0])
        count = len(cones.mu)
        rows_of = [S[3 * i:3 * i + 3] for i in range(count)]
        normal_gain = [1.0 / S[3 * i, 3 * i] if S[3 * i, 3 * i] > 0.0 else 0.0
                       for i in range(count)]
        tangent_inv = [_inverse_2x2(S[3 * i + 1:3 * i + 3, 3 * i + 1:3 * i + 3])
                       for i in range(count)]
        for _ in range(CONE_ITERATIONS):
            change = 0.0
            for i in range(count):
                k = 3 * i
                w = free[k:k + 3] + rows_of[i] @ lam
                normal = max(0.0, lam[k] - w[0] * normal_gain[i])
                # the tangents' velocity with the new normal reaction, then their reaction
                w_t = w[1:] + rows_of[i][1:, k] * (normal - lam[k])
                t = lam[k + 1:k + 3] - tangent_inv[i] @ w_t
                bound = cones.mu[i] * normal
                size = float(np.hypot(t[0], t[1]))
                if size > bound:  # beyond the cone: slide on its edge
                    t = t * (bound / size)
                change = max(change, abs(normal - lam[k]), float(np.max(np.abs(t - lam[k + 1:k + 3]))))
                lam[k] = normal
                lam[k + 1:k + 3] = t
            if change <= CONE_TOLERANCE * max(1e-300, float(np.max(np.abs(lam)))):
                break
        self._reactions = lam
        return a + inverse @ (G.T @ lam)

    def _inverse(self, mass_matrix) -> np.ndarray:
        """``(M + dt D + dt^2 K)^-1``, computed once per mass matrix object (the loop fetches
        M once per 100 Hz tick and uses it for the tick's ten 1 kHz steps)."""
        if mass_matrix is not self._mass or self._mass_inv is None:
            p = self.params
            M = np.asarray(mass_matrix, dtype=float)
            lhs = M + (p.dt * p.kd + p.dt * p.dt * p.kp) * np.eye(M.shape[0])
            self._mass, self._mass_inv = mass_matrix, np.linalg.inv(lhs)
        return self._mass_inv

    def closed_loop_matrix(self, mass_matrix: np.ndarray) -> np.ndarray:
        """State-transition matrix of ``[q; v]`` (target 0) for the plant ``M a = tau - tau_g``
        stepped by semi-implicit Euler: its spectral radius < 1 means stable."""
        M = np.asarray(mass_matrix, dtype=float)
        n = M.shape[0]
        dt = self.dt
        Minv = np.linalg.inv(M)
        T = np.zeros((2 * n, 2 * n))
        zero = JointTarget(0.0, np.zeros(n), np.zeros(n), np.zeros(n))
        for j in range(2 * n):
            x = np.zeros(2 * n)
            x[j] = 1.0
            q, v = x[:n], x[n:]
            tau = self.torque(q, v, zero, 0.0, M, None)
            v1 = v + dt * Minv @ tau
            T[:, j] = np.concatenate([q + dt * v1, v1])
        return T


def _inverse_2x2(A: np.ndarray) -> np.ndarray:
    """A symmetric positive semi-definite 2 x 2 matrix's inverse, written out (a fingertip's
    tangential block, inverted 10 times a tick); its pseudo-inverse where it is singular."""
    det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    if det > 1e-12 * (A[0, 0] + A[1, 1]) ** 2:
        return np.array([[A[1, 1], -A[0, 1]], [-A[1, 0], A[0, 0]]]) / det
    return np.linalg.pinv(A, rcond=1e-12)


class PinocchioHandDynamics:
    """The hand's mass matrix (16 x 16) and gravity torques (16) from Pinocchio, at a full ``q``."""

    def __init__(self, system) -> None:
        self.model = system.model
        self.data = self.model.createData()
        self.hand_v = np.asarray(system.hand_v)
        self._block = np.ix_(self.hand_v, self.hand_v)

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        M = pin.crba(self.model, self.data, q)
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        g = pin.computeGeneralizedGravity(self.model, self.data, q)
        return M[self._block].copy(), g[self.hand_v].copy()


CONE_ITERATIONS = 30
"""Projected Gauss-Seidel sweeps of `JointPD`'s Coulomb prediction, at most."""
CONE_TOLERANCE = 1e-8
"""It stops when no reaction changes by more than this, relative to the largest."""


@dataclass(frozen=True)
class FrictionCones:
    """The fingertips a Coulomb prediction holds (`TactileBlocking` with ``stick="coulomb"``):
    ``rows[i]`` (3 x 16) is ``[n; t1; t2]' J_i`` with ``n`` the model's normal from the
    object to fingertip ``i`` and ``t1``, ``t2`` across it, and ``mu[i]`` the friction
    coefficient of its cone (0 for a fingertip near the object but not felt)."""

    rows: np.ndarray  # (m, 3, 16)
    mu: np.ndarray  # (m,)


class TactileBlocking:
    """Blocked directions of the fingertips the hand senses in contact (``prediction="tactile"``).

    `update(q)` evaluates the fingertips' Jacobians, distances and normals
    with the hand's model at the measured ``q`` (once per control tick);
    `rows(tactile)` gives one row per sensed fingertip: ``-J_i' F_i / |F_i|``
    if its measured force exceeds ``contact_force`` (moving along its own
    force on the object pushes into it), else ``J_i' n_i`` if the model puts
    it within ``contact_gap`` of the object. With ``stick``, a felt fingertip
    also gives ``+-J_i' t`` for the two directions ``t`` across its force: of
    each pair, the one the free prediction moves along is held, so the
    fingertip keeps its place on the surface in the prediction. With
    ``stick="coulomb"``, `rows` gives `FrictionCones` instead: the model's normal and the
    two directions across it for every felt or near fingertip, with the scene's friction
    coefficient for a felt one and none for one only near.
    """

    def __init__(self, system, contact_force: float, contact_gap: float,
                 stick: bool | str = False) -> None:
        from .contact_frames import ContactFrameComputer

        self.frames = ContactFrameComputer(system)
        self.contact_force, self.contact_gap = contact_force, contact_gap
        self.coulomb = stick == "coulomb"
        self.stick = bool(stick) and not self.coulomb
        self.mu = float(system.friction)
        self._J: np.ndarray | None = None
        self._normal_rows: np.ndarray | None = None
        self._cone_rows: np.ndarray | None = None
        self._near: np.ndarray | None = None

    def update(self, q: np.ndarray) -> None:
        frames = self.frames.compute(q)
        self._J = frames.J.copy()
        self._near = frames.phi < self.contact_gap
        if self.coulomb:
            axes = np.concatenate([frames.normal[:, None], tangent_basis(frames.normal)], axis=1)
            self._cone_rows = np.einsum("iak,ikj->iaj", axes, self._J)
        else:
            self._normal_rows = np.einsum("ik,ikj->ij", frames.normal, self._J)

    def rows(self, tactile: np.ndarray) -> np.ndarray | FrictionCones:
        if self._J is None:
            raise ValueError("TactileBlocking.rows before update(q)")
        F = np.asarray(tactile, dtype=float)
        size = np.linalg.norm(F, axis=1)
        felt = size > self.contact_force
        if self.coulomb:
            held = felt | self._near
            return FrictionCones(self._cone_rows[held], np.where(felt[held], self.mu, 0.0))
        rows = self._normal_rows.copy()
        if not felt.any():
            return rows[self._near]
        direction = -F[felt] / size[felt, None]
        rows[felt] = np.einsum("ik,ikj->ij", direction, self._J[felt])
        rows = rows[felt | self._near]
        if not self.stick:
            return rows
        across = tangent_basis(direction)  # (felt, 2, 3)
        tangential = np.einsum("itk,ikj->itj", across, self._J[felt]).reshape(-1, rows.shape[1])
        return np.vstack([rows, tangential, -tangential])

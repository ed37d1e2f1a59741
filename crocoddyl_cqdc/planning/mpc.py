"""Contact-implicit MPC over the CQDC model (paper Sec. III-A.3, III-A.4).

`ContactImplicitMPC` builds, once, a Crocoddyl `ShootingProblem` of ``N``
nodes, each its own C++ `ActionModelCQDC` with C++ costs

- ``"object"``: ``C_o = ||q_o (-) q_o,ref||^2_Wo`` (tangent space, with the
  exact Jacobian of `ResidualModelConfiguration`: on SE(3), so on SO(3) for
  the free object's orientation),
- ``"reset"``: ``C_r = ||q_r - q_r,ref||^2_Wr`` (finger reset posture,
  ``W_r`` growing near the end of the horizon),
- ``"control"``: ``C_u = W_u ||u||^2`` (running nodes only),

and a `SolverBoxDDP` (`SolverBoxDDPRecentStep` by default, see
`MPCConfig.line_search`; or `SolverBoxFDDP`). Each `step` writes the measured
configuration and the new references into the existing models, warm-starts
from the previous solution shifted by the elapsed time (its inputs, and its
states as a multiple-shooting guess whose gaps the forward pass closes),
runs a set number of iterations, and returns an
`MPCResult`: planned configurations ``X*``, inputs ``U*``, contact forces
``Lambda*`` and a `ReferenceInterpolator` for a low-level controller. Nothing
is rebuilt inside the loop, and the solver loop runs in C++ only.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import crocoddyl
import numpy as np

from .._core import (ActionModelCQDC, ResidualModelConfiguration, SolverBoxDDPRecentStep, shift_rows,
                     solve_step)
from ..systems.allegro import TORQUE_LIMIT
from .config import MPCConfig
from .disturbance import ObjectWrenchObserver
from .interpolation import ReferenceInterpolator
from .plan import MPCResult
from .references import ObjectFollowingPosture, Reference, default_hand_reference

if TYPE_CHECKING:
    from ..systems import System

_SOLVERS = {"BoxDDP": crocoddyl.SolverBoxDDP, "BoxFDDP": crocoddyl.SolverBoxFDDP}


TOUCH_FORCE = (0.1, 0.5)
"""[N]: `ContactImplicitMPC.touching_knots` moves a fingertip onto the object from none at
the first force to fully at the second."""


def configure_model(system: System, config: MPCConfig) -> None:
    """Set on ``system`` the model parameters ``config`` decides: its friction distance,
    stiffness and friction where given, whether its table has friction, and the actuator
    limit (the hand's unless given). The MPC does it on its own system; a step of the
    MPC's model elsewhere (calibration's predictions) needs it too."""
    if config.friction_distance is not None:
        system.friction_distance = config.friction_distance
    if config.stiffness is not None:
        system.stiffness = np.full(system.nu, config.stiffness)
    if config.friction is not None:
        system.friction = config.friction
    system.environment_friction = config.environment_friction
    system.actuator_limit = np.full(
        system.nu, TORQUE_LIMIT if config.actuator_limit is None else config.actuator_limit)


def default_config(system: System, **overrides: Any) -> MPCConfig:
    """The MPC's parameters for ``system``: its scene's (`SceneSpec.mpc`) with ``overrides``."""
    return replace(system.spec.mpc, **overrides)


class ContactImplicitMPC:
    """Receding-horizon BoxDDP over `ActionModelCQDC`, driven by `step(q, t)`.

    ``object_reference`` and ``hand_reference`` are `Reference` callables
    (see `crocoddyl_cqdc.references`); the hand reference defaults to the
    system's (the valve's sinusoid, else ``system.hand_reset_posture``).
    """

    def __init__(self, system: System, object_reference: Reference,
                 hand_reference: Reference | None = None, config: MPCConfig | None = None) -> None:
        self.system = system
        self.config = config if config is not None else default_config(system)
        cfg = self.config
        cfg.validate(system)
        configure_model(system, cfg)
        self.object_reference = object_reference
        if hand_reference is None:
            hand_reference = default_hand_reference(system, cfg.h)
            if cfg.reset_follows_object and system.free_object:
                hand_reference = ObjectFollowingPosture(system, hand_reference)
        self.hand_reference = hand_reference
        bound = system.u_bound if cfg.u_bound is None else cfg.u_bound
        self._residuals: list[ResidualModelConfiguration] = []  # a list: solve_step takes one
        running = [
            self._node(cfg.object_weight, weight, True, bound) for weight in cfg.reset_weights
        ]
        terminal = self._node(cfg.object_terminal_weight, cfg.reset_terminal_weight, False, bound)
        self.problem = crocoddyl.ShootingProblem(system.q0.copy(), running, terminal)
        if cfg.nthreads is not None:
            self.problem.nthreads = cfg.nthreads
        recent = cfg.recent_line_search
        self.solver = (SolverBoxDDPRecentStep(self.problem, cfg.line_search_window) if recent
                       else _SOLVERS[cfg.solver](self.problem))
        if recent:
            # The MPC's node costs (weighted squared residuals and forces) are
            # nonnegative, so a trial's rollout may stop where its partial cost
            # already fails the Armijo test: the same iterates, fewer calcs.
            self.solver.early_rejection = True
        if cfg.th_stop is not None:
            self.solver.th_stop = cfg.th_stop
        if cfg.regularization_min is not None:
            self.solver.reg_min = cfg.regularization_min
        self.pair_names = tuple(system.pair_names)
        self._sharp: tuple[ActionModelCQDC, Any] | None = None
        if cfg.reference_kappa is not None:
            sharp = ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu), cfg.h,
                                    cfg.reference_kappa)
            self._sharp = (sharp, sharp.createData())
        self.disturbance = (ObjectWrenchObserver(system, cfg.h, cfg.disturbance_gain,
                                                 cfg.disturbance_rotation, cfg.disturbance_limit)
                            if cfg.disturbance_gain > 0.0 else None)
        """The offset-free MPC's observer (`MPCConfig.disturbance_gain`; None: off): its
        ``wrench`` is the one the last `step` planned with."""
        self._references = np.tile(system.q0, (cfg.horizon + 1, 1))
        self._previous: MPCResult | None = None
        self._warm_plan: Any = None  # the last plan's own interpolator (PlanInterpolator)
        # Fixed for the MPC's life (nothing is rebuilt): the knot offsets, the
        # index slices of the object and the hand in q.
        self._offsets = cfg.h * np.arange(cfg.horizon + 1)
        self._object_q = _as_slice(system.object_q)
        self._hand_q = _as_slice(system.hand_q)
        self._hand_index = np.asarray(system.hand_q)
        self._hand_v = np.asarray(system.hand_v)
        self._bound = bound
        self._limits = (np.asarray(system.model.lowerPositionLimit)[self._hand_index],
                        np.asarray(system.model.upperPositionLimit)[self._hand_index])
        # The plans' interpolators are made in C++ by solve_step, as replans of this one.
        self._interpolation = ReferenceInterpolator(
            system.model, system.hand_q, self._offsets, self._references,
            np.zeros((cfg.horizon, len(system.pair_names), 3)), cfg.interpolation).core
        self.timings: dict[str, float] = {}
        """Wall times of the last `step`'s parts [s]: ``references`` (the object and
        hand references evaluated), ``warm_start`` (the steps elapsed since the
        previous solution), ``solver`` (the C++ call `solve_step`: the shifted
        inputs and initial states, references and x0 written into the problem,
        ``solver.solve``, the plan read out), ``result`` (the `MPCResult` and its
        interpolator)."""

    def _node(self, object_weight: float | tuple[float, ...], reset_weight: float,
              running: bool, bound: float) -> ActionModelCQDC:
        """One node: its own model, costs and configuration residual (shared by C_o, C_r)."""
        system, cfg = self.system, self.config
        weights_o = np.zeros(system.nv)
        weights_o[system.object_v] = object_weight
        weights_r = np.zeros(system.nv)
        weights_r[system.hand_v] = reset_weight
        residual = ResidualModelConfiguration(system.state, system.q0.copy(), system.nu)
        self._residuals.append(residual)
        costs = crocoddyl.CostModelSum(system.state, system.nu)
        for name, weights in (("object", weights_o), ("reset", weights_r)):
            activation = crocoddyl.ActivationModelWeightedQuad(weights)
            cost = crocoddyl.CostModelResidual(system.state, activation, residual)
            costs.addCost(name, cost, 1.0)
        if running:
            control = crocoddyl.ResidualModelControl(system.state, system.nu)
            costs.addCost("control", crocoddyl.CostModelResidual(system.state, control),
                          cfg.control_weight)
        if cfg.joint_limit_weight > 0.0:
            costs.addCost("joint_limits", self._joint_limit_cost(), cfg.joint_limit_weight)
        model = ActionModelCQDC(system, costs, cfg.h, cfg.kappa)
        if running:
            model.force_weight = cfg.force_weight
            model.torque_weight = cfg.torque_weight
            model.torque_limit = TORQUE_LIMIT if cfg.torque_limit is None else cfg.torque_limit
            if cfg.derivative_kappa is not None:
                model.derivative_kappa = cfg.derivative_kappa
            model.coulomb_iterations = cfg.coulomb_iterations
        model.u_lb = np.full(system.nu, -bound)
        model.u_ub = np.full(system.nu, bound)
        return model

    def _joint_limit_cost(self) -> crocoddyl.CostModelResidual:
        """``1/2 sum_j (q_j - clamp(q_j, limits))^2`` over the hand's joints at the node's
        state: the states of later nodes, whose input bounds come from the warm start's."""
        system = self.system
        hand = np.asarray(system.hand_v)
        residual = ResidualModelConfiguration(system.state, system.q0.copy(), system.nu)
        q0 = system.q0[np.asarray(system.hand_q)]
        lower = np.full(system.nv, -1e3)
        upper = np.full(system.nv, 1e3)
        lower[hand] = np.asarray(system.model.lowerPositionLimit)[system.hand_q] - q0
        upper[hand] = np.asarray(system.model.upperPositionLimit)[system.hand_q] - q0
        weights = np.zeros(system.nv)
        weights[hand] = 1.0
        activation = crocoddyl.ActivationModelWeightedQuadraticBarrier(
            crocoddyl.ActivationBounds(lower, upper), weights)
        return crocoddyl.CostModelResidual(system.state, activation, residual)

    @property
    def horizon(self) -> int:
        return self.config.horizon

    @property
    def references(self) -> np.ndarray:
        """The state references of nodes 0..N written by the last `step` (a copy)."""
        return self._references.copy()

    def reset(self) -> None:
        """Forget the previous solution (the next `step` starts from zero inputs) and the
        line search's recent step lengths and the disturbance's estimate: the next step is
        a fresh MPC's."""
        self._previous = None
        if self.disturbance is not None:
            self.disturbance.reset()
            self._set_object_wrench(self.disturbance.wrench)
        if isinstance(self.solver, SolverBoxDDPRecentStep):
            self.solver.reset()

    def _elapsed_steps(self, t: float) -> float | None:
        """Steps of ``h`` from the previous solution to ``t``; None at a cold start or
        if time went backwards."""
        previous = self._previous
        if previous is None or t < previous.t:
            return None
        shift = (t - previous.t) / self.config.h
        if abs(shift - round(shift)) < 1e-9:  # a whole number of steps, up to rounding
            shift = round(shift)
        return float(shift)

    def shifted_inputs(self, t: float) -> np.ndarray:
        """The inputs a `step` at time ``t`` starts from: the previous solution shifted
        by the elapsed time (linear between knots, zero past its end); zeros at a
        cold start or if time went backwards."""
        shift = self._elapsed_steps(t)
        if shift is None:
            return np.zeros((self.horizon, self.system.nu))
        return shift_rows(self._previous.us, shift).reshape(self.horizon, self.system.nu)

    def step(self, q: np.ndarray, t: float) -> MPCResult:
        """Plan from the measured configuration ``q`` at time ``t`` [s]."""
        clock = time.perf_counter
        begin = clock()
        q = np.asarray(q, dtype=float)
        if q.shape != (self.system.nq,):
            raise ValueError(f"q has shape {q.shape}, expected ({self.system.nq},)")
        times = t + self._offsets
        refs = self._references
        refs[:, self._object_q] = self.object_reference(q, times)
        refs[:, self._hand_q] = self.hand_reference(q, times)
        start = clock()
        # C++ forms the warm start: the previous inputs shifted by `shift` and
        # the previous plan's states at the new knots (at a cold start, zero
        # inputs and their rollout).
        shift = self._elapsed_steps(t)
        previous_us = previous_plan = None
        if shift is None:
            shift = 0.0
        else:
            previous_us = self._previous.us
            previous_plan = self._warm_plan
        if self.config.joint_limits:
            self._bound_inputs(q, None if previous_us is None else shift)
        if self.disturbance is not None:
            self._set_object_wrench(self.disturbance.update(self._previous, q, t))
        solve = clock()
        # The warm start, references, x0, the solve, the plan's arrays, its
        # interpolator and the fallback rollout (if the nodes hold a rejected
        # trial) in one C++ call.
        (xs, us, cost, iterations, errors, terminal_error, forces, lambdas, phi,
         interpolator) = solve_step(self.solver, self._residuals, refs, q, previous_us, shift,
                                    previous_plan, self.config.iterations,
                                    self.config.regularization, times, self._interpolation)
        solved = clock()
        # Inside Crocoddyl's parallel loop a node records its error instead of raising.
        messages = [f"node {i}: {error}" for i, error in errors]
        if terminal_error:
            messages.append(f"terminal node: {terminal_error}")
        if messages:
            raise ValueError("the MPC problem could not be evaluated: " + "; ".join(messages))
        n, pairs = self.config.horizon, len(self.pair_names)
        # eigenpy gives a one-row matrix as a vector: the reshapes restore the rows.
        xs, us = xs.reshape(n + 1, self.system.nq), us.reshape(n, self.system.nu)
        forces = forces.reshape(n, pairs, 3)
        if self._sharp is not None:
            forces = self.sharp_forces(xs, us)
            interpolator = ReferenceInterpolator(self.system.model, self._hand_index, times, xs,
                                                 forces)
        else:
            interpolator = ReferenceInterpolator.wrap(interpolator, pairs)
        self._warm_plan = interpolator.core
        if self.config.touch_references:
            interpolator = ReferenceInterpolator(self.system.model, self._hand_index, times,
                                                 self.touching_knots(xs), forces,
                                                 self.config.interpolation)
        self._previous = MPCResult(
            t=float(t), times=times, xs=xs, us=us, forces=forces,
            lambdas=lambdas.reshape(n, pairs, 3), phi=phi.reshape(n, pairs),
            pair_names=self.pair_names, cost=float(cost), iterations=int(iterations),
            solve_time=solved - start,
            interpolator=interpolator,
            hand_q=self._hand_index, fingertips=self.system.fingertip_pairs,
            object_wrench=(np.zeros(6) if self.disturbance is None
                           else self.disturbance.wrench.copy()),
        )
        self.timings = {"references": start - begin, "warm_start": solve - start,
                        "solver": solved - solve, "result": clock() - solved}
        return self._previous

    def _set_object_wrench(self, wrench: np.ndarray) -> None:
        """``wrench`` on the object in every running node's model and the sharp one."""
        for model in self.problem.runningModels:
            model.object_wrench = wrench
        if self._sharp is not None:
            self._sharp[0].object_wrench = wrench

    def _bound_inputs(self, q: np.ndarray, shift: float | None) -> None:
        """Each running node's input bounds, so that its commanded joint positions ``q_k + u``
        stay within the hand's joint limits: ``q_k`` the measured ``q`` at node 0, at the
        others the previous plan's knots ``shift`` steps on, linear between them and its
        last knot held (``q`` itself at a cold start): close to the warm start's states,
        which the plan's cubic interpolator gives. The model has no joint limits of its
        own, and the plants do."""
        hand = self._hand_index
        bound = self._bound
        states = np.tile(q[hand], (self.horizon, 1))
        if shift is not None:
            previous = self._previous.xs[:, hand]
            knots = np.clip(shift + np.arange(1, self.horizon), 0.0, len(previous) - 1.0)
            low = np.floor(knots).astype(int)
            high = np.minimum(low + 1, len(previous) - 1)
            weight = (knots - low)[:, None]
            states[1:] = (1.0 - weight) * previous[low] + weight * previous[high]
        lower = np.maximum(-bound, self._limits[0] - states)
        upper = np.maximum(lower, np.minimum(bound, self._limits[1] - states))
        for model, lb, ub in zip(self.problem.runningModels, lower, upper):
            model.u_lb = lb
            model.u_ub = ub

    def touching_knots(self, xs: np.ndarray) -> np.ndarray:
        """The plan's knots ``xs`` with each fingertip that carries force in step ``j`` moved,
        at knot ``j + 1``, along its normal onto the object by the distance the step leaves
        it at, ``d = h s - offset`` (`ContactData`; the relaxation's ``mu h |v_t|`` layer at
        a sliding fingertip): the least joint motion of its finger that closes it,
        ``-d J' / (J J')`` with ``J = n'W`` on the hand's joints, scaled from 0 at 0.1 N of
        force to 1 at 0.5 N. What a rigid contact would need of the hand to transmit the
        planned force; the problem's nodes hold the plan's steps (`solve_step`)."""
        knots = np.array(xs, dtype=float)
        for j, (model, data) in enumerate(zip(self.problem.runningModels,
                                              self.problem.runningDatas, strict=True)):
            contacts = data.contacts  # one conversion of the node's pairs
            for i in self.system.fingertip_pairs:
                contact = contacts[i]
                if not contact.active:
                    continue
                force = contact.force
                share = min(max((math.sqrt(force @ force) - TOUCH_FORCE[0])
                                / (TOUCH_FORCE[1] - TOUCH_FORCE[0]), 0.0), 1.0)
                gap = model.h * contact.s - contact.offset  # the step's end distance
                if share == 0.0 or gap <= 0.0:
                    continue
                row = (contact.normal @ contact.jacobian)[self._hand_v]
                knots[j + 1, self._hand_index] -= (share * gap / (row @ row)) * row
        return knots

    def sharp_forces(self, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
        """(N, pairs, 3) contact forces of the steps ``xs[j], us[j]`` by the model at
        ``reference_kappa``; a step it cannot evaluate keeps zero forces."""
        model, data = self._sharp
        forces = np.zeros((len(us), len(self.pair_names), 3))
        for j, (x, u) in enumerate(zip(xs[:-1], us, strict=True)):
            try:
                model.calc(data, x, u)
            except ValueError:
                continue
            for i, contact in enumerate(data.contacts):
                if contact.active:
                    forces[j, i] = contact.force
        return forces


def _as_slice(index: Any) -> slice | np.ndarray:
    """``index`` (an array of positions) as a slice if it is a contiguous range."""
    index = np.asarray(index)
    if index.ndim == 1 and index.size > 0 and np.array_equal(
            index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index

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
from the previous solution shifted by the elapsed time (`MPCConfig.warm_start`
says how),
runs a set number of iterations, and returns an
`MPCResult`: planned configurations ``X*``, inputs ``U*``, contact forces
``Lambda*`` and a `ReferenceInterpolator` for a low-level controller. Nothing
is rebuilt inside the loop, and the solver loop runs in C++ only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import crocoddyl
import numpy as np

from .._core import (ActionModelCQDC, ResidualModelConfiguration, SolverBoxDDPRecentStep, shift_rows,
                     solve_step)
from ..systems import System
from .interpolation import Method, ReferenceInterpolator
from .references import Reference, default_hand_reference

SolverName = Literal["BoxDDP", "BoxFDDP"]
WarmStart = Literal["rollout", "shift"]
LineSearch = Literal["recent", "full"]
_SOLVERS = {"BoxDDP": crocoddyl.SolverBoxDDP, "BoxFDDP": crocoddyl.SolverBoxFDDP}


def reset_weight_schedule(horizon: int, early: float = 1e-2,
                          late: float = 1.0) -> tuple[float, ...]:
    """``W_r`` per running node: ``early`` up to 3/4 of the horizon, ``late`` after.

    For ``N = 10``: 1e-2 on nodes 0..7, 1 on nodes 8 and 9 (the authors').
    """
    return tuple(late if i > 0.75 * horizon else early for i in range(horizon))


@dataclass(frozen=True)
class MPCConfig:
    """Parameters of the MPC; `default_config` gives each system's.

    Object weights are a scalar or one weight per object tangent coordinate
    (``system.object_nv``: the hinge angle, or ``[linear (3), angular (3)]``
    in the free object's local frame). `reset_weights` holds one ``W_r`` per
    running node (None: `reset_weight_schedule` of `reset_weight` and
    `reset_weight_late`). `u_bound` None means
    ``system.u_bound``; `nthreads` None keeps Crocoddyl's default (the number of
    cores). The default is one thread: a horizon of 10 nodes of 20-90 us gains
    little from two, and on a loaded two-core machine an OpenMP region per
    calc made a step of about 1 ms take 14 ms (measured on the demo beside the
    test suite).

    `force_weight` is the running nodes' contact-force regularization
    (`ActionModelCQDC.force_weight`, ``1/2 w sum |f_i|^2``; 0 by default):
    it penalizes plans that squeeze the object harder than the motion needs.

    `warm_start`: both start from the previous solution shifted by the
    elapsed time. ``"shift"`` (default) shifts its states and inputs and
    starts from the measured q: a multiple-shooting guess whose gaps the
    solver's nonlinear forward pass closes (it accepts the first descent
    step). ``"rollout"`` (the authors') rolls the shifted inputs out from the
    measured q and solves from that feasible guess (single shooting, Armijo
    line search): one more rollout and, here, typically 3 rejected
    line-search trials per iteration; it also turns the objects more slowly
    in closed loop (measured on the CQDC plant).

    `line_search`: ``"recent"`` (`SolverBoxDDPRecentStep`, BoxDDP only)
    starts each iteration's line search at the step length the last 10
    steps accepted there; ``"full"`` tries Crocoddyl's step lengths from 1
    down every time; None (default) is ``"recent"`` for BoxDDP and
    ``"full"`` for BoxFDDP. They differ only past the first iteration (from
    the shifted warm start BoxDDP takes its first trial): on the free
    sphere's second one, 3.0 rollouts of the horizon instead of 4.7, with
    the SO(3) goal held as well in PyBullet (README).

    `line_search_window`: how many recent solves ``"recent"`` looks back
    over (it starts at the longest step accepted among them; 1: the last
    one's).

    `regularization` is the solver's initial regularization at each step;
    Crocoddyl divides it by 10 after a step longer than 1/2 (its
    ``th_stepDec``), so after the first iteration's full step the second
    runs at a tenth of it.
    `regularization_min` (None: Crocoddyl's 1e-9) floors it there. The free
    sphere's defaults set both to 2: its second iteration's direction is
    then shorter and its line search accepts longer steps.

    `th_stop`: Crocoddyl's stopping threshold on the solver's criterion (the
    squared norm of the free subspace's ``Qu``, summed over the nodes); None
    keeps Crocoddyl's 1e-9, which no step reaches. It needs ``"recent"``
    (a ValueError otherwise); with more than one iteration, a step whose
    first iteration leaves the criterion below it skips the rest. The free
    sphere's default is 500: with the floored regularization, about a third
    of the PyBullet goal task's steps and most of the CQDC plant's skip the
    second iteration, and the SO(3) goal is held as well as with both
    iterations at every step (README).

    With ``"recent"`` the solver's `early_rejection` is on: a line-search
    trial stops at the node where its partial cost already fails the Armijo
    test (the nodes' costs are nonnegative, so the plans are the same).
    """

    horizon: int = 10
    h: float = 0.1
    kappa: float = 100.0
    iterations: int = 1
    solver: SolverName = "BoxDDP"
    object_weight: float | tuple[float, ...] = 10.0
    object_terminal_weight: float | tuple[float, ...] = 100.0
    reset_weight: float = 1e-2
    reset_weight_late: float = 1.0
    reset_weights: tuple[float, ...] | None = None
    reset_terminal_weight: float = 1e3
    control_weight: float = 0.04
    force_weight: float = 0.0
    u_bound: float | None = None
    regularization: float = 1.0
    regularization_min: float | None = None
    nthreads: int | None = 1
    interpolation: Method = "cubic"
    warm_start: WarmStart = "shift"
    line_search: LineSearch | None = None
    line_search_window: int = 10
    th_stop: float | None = None

    def validate(self, system: System) -> None:
        """Raise ValueError naming the first field that ``system``'s MPC cannot use."""
        def fail(name: str, value: Any, need: str) -> None:
            raise ValueError(f"MPCConfig.{name} must be {need}, got {value!r}")

        if not isinstance(self.horizon, (int, np.integer)) or self.horizon < 1:
            fail("horizon", self.horizon, "an integer >= 1")
        for name in ("iterations", "line_search_window"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value < 1:
                fail(name, value, "an integer >= 1")
        for name in ("h", "kappa"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                fail(name, value, "positive and finite")
        if self.u_bound is not None and not (np.isfinite(self.u_bound) and self.u_bound > 0.0):
            fail("u_bound", self.u_bound, "None or positive and finite")
        for name in ("reset_weight", "reset_weight_late", "reset_terminal_weight",
                     "control_weight", "force_weight", "regularization"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                fail(name, value, ">= 0 and finite")
        for name in ("object_weight", "object_terminal_weight"):
            weights = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            if weights.ndim != 1 or weights.size not in (1, system.object_nv):
                fail(name, getattr(self, name),
                     f"a scalar or {system.object_nv} weights (system.object_nv of {system.name})")
            if not (np.all(np.isfinite(weights)) and np.all(weights >= 0.0)):
                fail(name, getattr(self, name), ">= 0 and finite")
        if self.reset_weights is not None:
            weights = np.asarray(self.reset_weights, dtype=float)
            if not (np.all(np.isfinite(weights)) and np.all(weights >= 0.0)):
                fail("reset_weights", self.reset_weights, ">= 0 and finite")
        if self.nthreads is not None and (not isinstance(self.nthreads, (int, np.integer))
                                          or self.nthreads < 1):
            fail("nthreads", self.nthreads, "None or an integer >= 1")
        for name, valid in (("solver", tuple(_SOLVERS)), ("interpolation", ("linear", "cubic")),
                            ("warm_start", ("shift", "rollout")), ("line_search", (None, "recent", "full"))):
            if getattr(self, name) not in valid:
                fail(name, getattr(self, name), "one of " + ", ".join(map(str, valid)))
        if self.line_search == "recent" and self.solver != "BoxDDP":
            fail("line_search", self.line_search, "'full' with solver " + repr(self.solver))
        if self.regularization_min is not None and not (
                np.isfinite(self.regularization_min) and self.regularization_min > 0.0):
            fail("regularization_min", self.regularization_min, "None or positive and finite")
        if self.th_stop is not None and not (np.isfinite(self.th_stop) and self.th_stop > 0.0):
            fail("th_stop", self.th_stop, "None or positive and finite")
        if self.th_stop is not None and (self.line_search == "full" or self.solver != "BoxDDP"):
            # Crocoddyl's own solvers mark the MPC's first iterate feasible one
            # iteration late, so th_stop could never end a step after it.
            fail("th_stop", self.th_stop, "None with line_search 'full' or solver "
                 + repr(self.solver) + " (it needs SolverBoxDDPRecentStep; "
                 "pass th_stop=None, which the free sphere's defaults set to 500)")


def default_config(system: System, **overrides: Any) -> MPCConfig:
    """The MPC's parameters for ``system``: `MPCConfig`'s defaults (the authors'
    RotZ setting: 1 BoxDDP iteration per step, ``W_o`` = 10 / 100 terminal),
    then the system's own (``system.spec.mpc_defaults``), then ``overrides``."""
    return replace(MPCConfig(), **{**system.spec.mpc_defaults, **overrides})


@dataclass(frozen=True)
class MPCResult:
    """One MPC step: the plan over the horizon, as plain arrays.

    ``xs[i]`` is planned at ``times[i]`` (``xs[0]`` = the measured q);
    ``us[i]``, ``forces[i]``, ``lambdas[i]``, ``phi[i]`` belong to the step
    ``xs[i] -> xs[i+1]``: commanded joint displacements, contact forces on
    the object (world frame, N), the duals ``lambda`` of eq. (4) and the
    signed distances at ``xs[i]``, one row per contact pair (`pair_names`).
    `solve_time` is the wall time of the warm start and the solver [s].
    """

    t: float
    times: np.ndarray
    xs: np.ndarray
    us: np.ndarray
    forces: np.ndarray
    lambdas: np.ndarray
    phi: np.ndarray
    pair_names: tuple[str, ...]
    cost: float
    iterations: int
    solve_time: float
    interpolator: ReferenceInterpolator = field(repr=False)

    @property
    def u0(self) -> np.ndarray:
        """The input to apply now."""
        return self.us[0]

    def to_dict(self) -> dict[str, object]:
        """Plain arrays and numbers (for ``np.savez`` or JSON after ``tolist``)."""
        return {
            "t": self.t, "times": self.times, "xs": self.xs, "us": self.us,
            "forces": self.forces, "lambdas": self.lambdas, "phi": self.phi,
            "pair_names": list(self.pair_names), "cost": self.cost,
            "iterations": self.iterations, "solve_time": self.solve_time,
        }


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
        self.object_reference = object_reference
        self.hand_reference = (
            hand_reference if hand_reference is not None else default_hand_reference(system, cfg.h)
        )
        reset_weights = (
            cfg.reset_weights if cfg.reset_weights is not None
            else reset_weight_schedule(cfg.horizon, cfg.reset_weight, cfg.reset_weight_late)
        )
        if len(reset_weights) != cfg.horizon:
            raise ValueError(f"reset_weights has {len(reset_weights)} entries, "
                             f"the horizon has {cfg.horizon} running nodes")
        bound = system.u_bound if cfg.u_bound is None else cfg.u_bound
        self._residuals: list[ResidualModelConfiguration] = []  # a list: solve_step takes one
        running = [
            self._node(cfg.object_weight, weight, True, bound) for weight in reset_weights
        ]
        terminal = self._node(cfg.object_terminal_weight, cfg.reset_terminal_weight, False, bound)
        self.problem = crocoddyl.ShootingProblem(system.q0.copy(), running, terminal)
        if cfg.nthreads is not None:
            self.problem.nthreads = cfg.nthreads
        recent = cfg.line_search == "recent" or (cfg.line_search is None and cfg.solver == "BoxDDP")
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
        self._references = np.tile(system.q0, (cfg.horizon + 1, 1))
        self._previous: MPCResult | None = None
        # Fixed for the MPC's life (nothing is rebuilt): the knot offsets, the
        # index slices of the object and the hand in q.
        self._offsets = cfg.h * np.arange(cfg.horizon + 1)
        self._object_q = _as_slice(system.object_q)
        self._hand_q = _as_slice(system.hand_q)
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
        model = ActionModelCQDC(system, costs, cfg.h, cfg.kappa)
        if running:
            model.force_weight = cfg.force_weight
        model.u_lb = np.full(system.nu, -bound)
        model.u_ub = np.full(system.nu, bound)
        return model

    @property
    def horizon(self) -> int:
        return self.config.horizon

    @property
    def references(self) -> np.ndarray:
        """The state references of nodes 0..N written by the last `step` (a copy)."""
        return self._references.copy()

    def reset(self) -> None:
        """Forget the previous solution: the next `step` starts from zero inputs."""
        self._previous = None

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
        # C++ forms the warm start: the previous inputs shifted by `shift`
        # (zeros without them) and, with the "shift" warm start, the previous
        # plan's states at the new knots (without a plan, the inputs' rollout).
        shift = self._elapsed_steps(t)
        previous_us = previous_plan = None
        if shift is None:
            shift = 0.0
        else:
            previous_us = self._previous.us
            if self.config.warm_start == "shift":
                previous_plan = self._previous.interpolator.core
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
        self._previous = MPCResult(
            t=float(t), times=times, xs=xs, us=us, forces=forces,
            lambdas=lambdas.reshape(n, pairs, 3), phi=phi.reshape(n, pairs),
            pair_names=self.pair_names, cost=float(cost), iterations=int(iterations),
            solve_time=solved - start,
            interpolator=ReferenceInterpolator.wrap(interpolator, pairs),
        )
        self.timings = {"references": start - begin, "warm_start": solve - start,
                        "solver": solved - solve, "result": clock() - solved}
        return self._previous


def _as_slice(index: Any) -> slice | np.ndarray:
    """``index`` (an array of positions) as a slice if it is a contiguous range."""
    index = np.asarray(index)
    if index.ndim == 1 and index.size > 0 and np.array_equal(
            index, np.arange(index[0], index[0] + index.size)):
        return slice(int(index[0]), int(index[0]) + index.size)
    return index

"""`MPCConfig`: every parameter of the contact-implicit MPC, as one typed value.

A leaf module (it imports nothing of the package), so that a scene
specification can hold its system's MPC settings (`SceneSpec.mpc`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

if TYPE_CHECKING:
    from ..systems import System

SolverName = Literal["BoxDDP", "BoxFDDP"]
LineSearch = Literal["recent", "full"]
Interpolation = Literal["linear", "cubic"]
SOLVER_NAMES: tuple[str, ...] = ("BoxDDP", "BoxFDDP")


def reset_weight_schedule(horizon: int, early: float = 1e-2,
                          late: float = 1.0) -> tuple[float, ...]:
    """``W_r`` per running node: ``early`` up to 3/4 of the horizon, ``late`` after.

    For ``N = 10``: 1e-2 on nodes 0..7, 1 on nodes 8 and 9 (the authors').
    """
    return tuple(late if i > 0.75 * horizon else early for i in range(horizon))


@dataclass(frozen=True)
class MPCConfig:
    """Parameters of the MPC. The defaults are the authors' RotZ setting; a scene's
    own are `SceneSpec.mpc` (`default_config(system)`).

    Weights
        ``object_weight`` / ``object_terminal_weight``: ``W_o``, a scalar or one
        weight per object tangent coordinate (``system.object_nv``: the hinge
        angle, or ``[linear (3), angular (3)]`` in the free object's frame).
        ``reset_weight`` / ``reset_weight_late``: ``W_r`` of the running nodes up
        to 3/4 of the horizon and after (`reset_weight_schedule`);
        ``reset_terminal_weight`` the terminal node's. ``reset_follows_object``:
        the reset posture moved with a free object, each fingertip shifted by
        the object's offset from its start (`ObjectFollowingPosture`), so that
        a sphere rolled away is grasped where it is (no effect on a hinge, nor
        on a hand reference given to the MPC). ``control_weight``:
        ``W_u``. ``force_weight``: ``1/2 w sum |f_i|^2`` on the running nodes'
        hand contact forces (the table's reaction left out), against plans that
        squeeze harder than the motion needs.
        ``torque_weight``: ``1/2 w sum_j (|tau_j| - torque_limit)_+^2`` on the
        running nodes' planned joint torques ``tau = K_r (q + u - q+)`` (the
        joint springs, which balance the contact forces on the hand), so that a
        plan asks of each joint no more than its actuator gives
        (``torque_limit`` None: the hand's, `allegro.TORQUE_LIMIT`).
    Model
        ``horizon`` N nodes of ``h`` seconds at smoothing ``kappa``; ``u_bound``
        bounds each commanded joint displacement (None: ``system.u_bound``).
        ``reference_kappa``: the plan's contact forces (the controllers' force
        references) evaluated by a sharper model at the plan's states and
        inputs, so that no force is referenced across a gap (None: the
        planning model's own, at ``kappa``); the derivatives and the rollout
        stay the smoothed model's. ``friction_distance``: the model's pairs
        further apart than this at a step's start have no friction in it
        (`QuasiDynamicSystem.friction_distance`, which the MPC sets on its
        system; None: leave the system's, by default friction at every
        active pair), against the convex relaxation's friction across gaps.
        ``environment_friction``: whether the model's table has friction
        (`QuasiDynamicSystem.environment_friction`, set by the MPC on its
        system); False: its cones are frictionless, so that no plan balances
        the fingertips' forces by a friction the hand neither controls nor
        senses.
        ``derivative_kappa``: smoothing only where it helps: the solver's
        derivatives are those of the smoothed model (this kappa, friction at
        every active pair) while the rollout, the plan and its forces are the
        step at ``kappa`` and ``friction_distance`` (None: the derivatives of
        the rollout's own model; `ActionModelCQDC.derivative_kappa`).
        ``coulomb_iterations``: every running node's step re-solved this many
        times with each sliding pair's gap shifted by the relaxation's boundary
        layer ``mu h |v_t|``, so that a sliding pair carries force only where it
        ends the step touching, as in a rigid plant; the velocity's derivatives
        are the convex step's (`ActionModelCQDC.coulomb_iterations`; 0: the convex
        step).
        ``stiffness`` (every joint's K_r) and ``friction`` (mu): the model's
        contact parameters, set by the MPC on its system (None: the
        system's); calibrated values come from `experiments.calibration`.
        The plants keep the scene's friction (`SceneSpec.friction`).
        ``actuator_limit``: every hand joint's actuator gives at most this torque
        [N m] in the model (`QuasiDynamicSystem.actuator_limit`, set by the MPC
        on its system): the joint springs saturate, so the planned joint torques
        and the contact forces they balance stay below it. None (default): the
        hand's, `allegro.TORQUE_LIMIT`; ``inf``: no limit (the plans before
        docs/plan-plant.md's measurement).
        ``joint_limits`` (default): each step's input bounds keep the commanded
        joint positions ``q + u`` within the hand's joint limits, at every node
        from the state the warm start puts there (the model itself has none;
        the plants stop the joints there; docs/plan-plant.md measures it).
        ``joint_limit_weight``: ``1/2 w sum_j (q_j - clamp(q_j))^2`` on every
        node's hand joints beyond their limits, for the nodes whose bounds the
        warm start's states set.
        ``disturbance_gain``: offset-free MPC (`ObjectWrenchObserver`): > 0
        estimates, at each step, a world wrench on the object that the model's
        contacts do not exert, from how far the object moved from the previous
        plan, and every node's model includes it
        (`ActionModelCQDC.object_wrench`); the gain is the share of a free
        object's force for the velocity error taken per step (0: off).
        ``disturbance_rotation``: the moment too (the only part on a hinge),
        else the force alone. ``disturbance_limit``: bounds of ``|f|`` [N] and
        ``|m|`` [N m].
    Solver
        ``iterations`` per step of ``solver``. ``line_search``: ``"recent"``
        (`SolverBoxDDPRecentStep`, BoxDDP only) starts each iteration's line
        search at the longest step accepted there over the last
        ``line_search_window`` solves; ``"full"`` tries Crocoddyl's step
        lengths from 1 every time; None is ``"recent"`` for BoxDDP.
        ``regularization`` is the initial regularization of each step and
        ``regularization_min`` its floor (None: Crocoddyl's). ``th_stop`` ends
        a step after an iteration whose stopping criterion falls below it
        (None: Crocoddyl's 1e-9, never reached; needs ``"recent"``).
        ``nthreads``: Crocoddyl's threads over the nodes (None: its default);
        one, since nodes of tens of microseconds gain nothing from an OpenMP
        region per call.
    Plan
        ``interpolation``: how a low-level controller reads the plan between
        knots (`ReferenceInterpolator`). ``touch_references``: the controllers'
        knots have each force-carrying fingertip moved onto the object by the
        distance the relaxed step leaves it at (`ContactImplicitMPC.touching_knots`);
        the plan itself (``MPCResult.xs``, the warm start) is unchanged.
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
    reset_terminal_weight: float = 1e3
    reset_follows_object: bool = False
    control_weight: float = 0.04
    force_weight: float = 0.0
    torque_weight: float = 0.0
    torque_limit: float | None = None
    u_bound: float | None = None
    reference_kappa: float | None = None
    friction_distance: float | None = None
    environment_friction: bool = True
    stiffness: float | None = None
    friction: float | None = None
    actuator_limit: float | None = None
    joint_limits: bool = True
    joint_limit_weight: float = 0.0
    derivative_kappa: float | None = None
    coulomb_iterations: int = 0
    regularization: float = 1.0
    regularization_min: float | None = None
    nthreads: int | None = 1
    interpolation: Interpolation = "cubic"
    touch_references: bool = False
    line_search: LineSearch | None = None
    line_search_window: int = 10
    th_stop: float | None = None
    disturbance_gain: float = 0.0
    disturbance_rotation: bool = False
    disturbance_limit: tuple[float, float] = (1.0, 0.05)

    @property
    def recent_line_search(self) -> bool:
        """Whether the solver is `SolverBoxDDPRecentStep` (``line_search`` resolved)."""
        return self.line_search == "recent" or (self.line_search is None and self.solver == "BoxDDP")

    @property
    def reset_weights(self) -> tuple[float, ...]:
        """``W_r`` of each running node."""
        return reset_weight_schedule(self.horizon, self.reset_weight, self.reset_weight_late)

    def validate(self, system: System) -> None:
        """Raise ValueError naming the first field that ``system``'s MPC cannot use."""
        def fail(name: str, value: Any, need: str) -> None:
            raise ValueError(f"MPCConfig.{name} must be {need}, got {value!r}")

        def number(name: str) -> float:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                fail(name, value, "a number")
            return float(value)

        for name in ("horizon", "iterations", "line_search_window"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                fail(name, value, "an integer >= 1")
        value = self.coulomb_iterations
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            fail("coulomb_iterations", value, "an integer >= 0")
        for name in ("h", "kappa"):
            if not (np.isfinite(number(name)) and number(name) > 0.0):
                fail(name, getattr(self, name), "positive and finite")
        for name in ("reset_weight", "reset_weight_late", "reset_terminal_weight",
                     "control_weight", "force_weight", "torque_weight", "regularization",
                     "joint_limit_weight", "disturbance_gain"):
            if not (np.isfinite(number(name)) and number(name) >= 0.0):
                fail(name, getattr(self, name), ">= 0 and finite")
        for name in ("u_bound", "regularization_min", "th_stop", "torque_limit",
                     "reference_kappa", "friction_distance", "derivative_kappa", "stiffness"):
            if getattr(self, name) is not None and not (np.isfinite(number(name)) and number(name) > 0.0):
                fail(name, getattr(self, name), "None or positive and finite")
        if self.actuator_limit is not None and not number("actuator_limit") > 0.0:
            fail("actuator_limit", self.actuator_limit, "None or positive (inf: no limit)")
        for name in ("joint_limits", "touch_references", "reset_follows_object",
                     "disturbance_rotation", "environment_friction"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                fail(name, getattr(self, name), "True or False")
        if self.friction is not None and not (np.isfinite(number("friction"))
                                              and number("friction") >= 0.0):
            fail("friction", self.friction, "None or >= 0 and finite")
        for name in ("object_weight", "object_terminal_weight"):
            try:
                weights = np.atleast_1d(np.asarray(getattr(self, name), dtype=float))
            except (TypeError, ValueError):
                fail(name, getattr(self, name), "a number or a list of numbers")
            if weights.ndim != 1 or weights.size not in (1, system.object_nv):
                fail(name, getattr(self, name),
                     f"a scalar or {system.object_nv} weights (system.object_nv of {system.name})")
            if not (np.all(np.isfinite(weights)) and np.all(weights >= 0.0)):
                fail(name, getattr(self, name), ">= 0 and finite")
        try:
            limit = np.asarray(self.disturbance_limit, dtype=float)
        except (TypeError, ValueError):
            limit = np.zeros(0)
        if limit.shape != (2,) or not (np.all(np.isfinite(limit)) and np.all(limit > 0.0)):
            fail("disturbance_limit", self.disturbance_limit,
                 "two positive finite bounds (force [N], moment [N m])")
        if self.nthreads is not None and (isinstance(self.nthreads, bool) or not isinstance(
                self.nthreads, (int, np.integer)) or self.nthreads < 1):
            fail("nthreads", self.nthreads, "None or an integer >= 1")
        for name, valid in (("solver", SOLVER_NAMES), ("interpolation", ("linear", "cubic")),
                            ("line_search", (None, "recent", "full"))):
            if getattr(self, name) not in valid:
                fail(name, getattr(self, name), "one of " + ", ".join(map(str, valid)))
        if self.line_search == "recent" and self.solver != "BoxDDP":
            fail("line_search", self.line_search, "'full' with solver " + repr(self.solver))
        if self.th_stop is not None and not self.recent_line_search:
            # Crocoddyl's own solvers mark the MPC's first iterate feasible one
            # iteration late, so th_stop could never end a step after it.
            fail("th_stop", self.th_stop, "None with line_search 'full' or solver "
                 + repr(self.solver) + " (it needs SolverBoxDDPRecentStep)")

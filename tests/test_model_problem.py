"""ActionModelCQDC inside crocoddyl.ShootingProblem and SolverBoxDDP."""

from __future__ import annotations

import crocoddyl
import numpy as np
from conftest import make_model

import crocoddyl_cqdc as cq

HORIZON = 10


def make_problem(system: cq.System, bound: float) -> crocoddyl.ShootingProblem:
    models = []
    for _ in range(HORIZON):
        model = make_model(system)
        model.u_lb = np.full(system.nu, -bound)
        model.u_ub = np.full(system.nu, bound)
        models.append(model)
    return crocoddyl.ShootingProblem(system.q0, models, make_model(system))


def test_boxddp_respects_bounds_and_decreases_cost(system: cq.System) -> None:
    problem = make_problem(system, bound=0.01)
    # Pull the hand towards the reset posture, which is out of reach in one step.
    target = system.q0.copy()
    target[system.hand_q] = system.hand_reset_posture
    for model in [*problem.runningModels, problem.terminalModel]:
        model.costs.costs["state"].cost.residual.reference = target
    solver = crocoddyl.SolverBoxDDP(problem)
    xs = [system.q0] * (HORIZON + 1)
    us = [np.zeros(system.nu)] * HORIZON
    problem.calc(xs, us)
    initial_cost = sum(d.cost for d in problem.runningDatas) + problem.terminalData.cost
    solver.solve(xs, us, 10, False)
    assert solver.cost < initial_cost
    for u in solver.us:
        assert np.all(np.abs(u) <= 0.01 + 1e-9)
    # The rollout of the solution is the CQDC dynamics.
    for model, data, x, u, x_next in zip(problem.runningModels, problem.runningDatas, solver.xs, solver.us, solver.xs[1:]):
        model.calc(data, x, u)
        np.testing.assert_allclose(system.state.diff(data.xnext, x_next), 0.0, atol=1e-8)


def test_parallel_and_serial_evaluation_agree(free_sphere: cq.System, rng: np.random.Generator) -> None:
    problem = make_problem(free_sphere, bound=0.2)
    us = [rng.uniform(-0.05, 0.05, free_sphere.nu) for _ in range(HORIZON)]
    xs = problem.rollout(us)
    results = []
    for threads in (1, 2):
        problem.nthreads = threads
        problem.calc(xs, us)
        problem.calcDiff(xs, us)
        results.append(
            [(d.cost, d.xnext.copy(), d.Fx.copy(), d.Fu.copy(), d.Lx.copy()) for d in problem.runningDatas]
        )
    for serial, parallel in zip(*results):
        for a, b in zip(serial, parallel):
            np.testing.assert_array_equal(a, b)


def test_problem_nodes_keep_their_data(rotz_sphere: cq.System) -> None:
    """Each node's data is its own: the contact outputs are per node."""
    problem = make_problem(rotz_sphere, bound=0.05)
    us = [np.full(rotz_sphere.nu, 0.01 * k) for k in range(HORIZON)]
    xs = problem.rollout(us)
    problem.calc(xs, us)
    phis = [tuple(c.phi for c in d.contacts) for d in problem.runningDatas]
    assert len(set(phis)) == HORIZON
    assert all(isinstance(d, cq.ActionDataCQDC) for d in problem.runningDatas)


def test_keyword_arguments(rotz_sphere: cq.System) -> None:
    costs = crocoddyl.CostModelSum(rotz_sphere.state, rotz_sphere.nu)
    model = cq.ActionModelCQDC(rotz_sphere, costs, kappa=1e3)
    assert (model.h, model.kappa) == (0.1, 1e3)
    model = cq.ActionModelCQDC(rotz_sphere, costs, h=0.05)
    assert (model.h, model.kappa) == (0.05, 100.0)


def test_copy_and_deepcopy(free_sphere: cq.System) -> None:
    """copy.copy / copy.deepcopy give working, independent models (as
    Crocoddyl's own models do); the system, owner of the contact parameters,
    stays shared."""
    import copy

    model = make_model(free_sphere)
    model.barrier_direct_iterations = 3
    model.custom_tag = "node"  # Python attributes travel with the copy
    u = np.full(free_sphere.nu, 0.01)
    expected = model.createData()
    model.calc(expected, free_sphere.q0, u)
    for duplicate in (copy.copy(model), copy.deepcopy(model)):
        assert isinstance(duplicate, cq.ActionModelCQDC) and duplicate is not model
        assert duplicate.custom_tag == "node" and duplicate.barrier_direct_iterations == 3
        assert duplicate.system is not None and duplicate.system.friction == free_sphere.friction
        data = duplicate.createData()
        duplicate.calc(data, free_sphere.q0, u)
        np.testing.assert_array_equal(data.xnext, expected.xnext)
        duplicate.kappa = 1e3
        duplicate.h = 0.05
        duplicate.barrier_direct_iterations = 0
        assert (model.kappa, model.h, model.barrier_direct_iterations) == (100.0, 0.1, 3)
        problem = crocoddyl.ShootingProblem(free_sphere.q0, [duplicate, copy.copy(model)], duplicate)
        problem.calc([free_sphere.q0] * 3, [u, u])
        assert np.isfinite(problem.runningDatas[1].cost)
    # deepcopy: the cost sum is its own, so switching a cost off stays local.
    deep = copy.deepcopy(model)
    deep.costs.changeCostStatus("control", False)
    assert "control" in model.costs.active_set and "control" not in deep.costs.active_set

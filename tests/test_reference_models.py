"""The C++ models against small Python reference models of the same maths, in the
style of Crocoddyl's unittest/bindings/test_actions.py: a ``crocoddyl.*Abstract``
subclass written with numpy (and pinocchio), compared at many random points.

- `ActionModelLQ` against `LQDerived`: ``x+ = A x + B u + f``,
  ``l = 1/2 x'Qx + x'Nu + 1/2 u'Ru + q'x + r'u`` (terminal: ``x+ = x``,
  ``l = 1/2 x'Qx + q'x``), and the DDP solutions of one problem made of each;
- `ResidualModelConfiguration` against `ConfigurationDerived`:
  ``r = q (-) q_ref`` (pinocchio's difference), ``Rx`` its derivative in ``q``,
  on a hinged and a free object's systems, alone and as a weighted cost.
"""

from __future__ import annotations

import crocoddyl
import numpy as np
import pinocchio as pin
import pytest
from test_action_lq import NU, NX, lq_node, random_lq

import crocoddyl_cqdc as cq

POINTS = 50
"""Random points per comparison."""
ATOL = RTOL = 1e-10


def assert_close(ours: np.ndarray | float, reference: np.ndarray | float, name: str) -> None:
    np.testing.assert_allclose(ours, reference, rtol=RTOL, atol=ATOL, err_msg=name)


class LQDerived(crocoddyl.ActionModelAbstract):
    """x+ = A x + B u + f, l = 1/2 x'Qx + x'Nu + 1/2 u'Ru + q'x + r'u, in numpy."""

    def __init__(self, m: dict[str, np.ndarray]) -> None:
        crocoddyl.ActionModelAbstract.__init__(self, crocoddyl.StateVector(NX), NU)
        self.m = m

    def calc(self, data: crocoddyl.ActionDataAbstract, x: np.ndarray,
             u: np.ndarray | None = None) -> None:
        m = self.m
        if u is None:
            data.xnext[:] = x
            data.cost = 0.5 * x @ m["Q"] @ x + m["q"] @ x
            return
        data.xnext[:] = m["A"] @ x + m["B"] @ u + m["f"]
        data.cost = (0.5 * x @ m["Q"] @ x + x @ m["N"] @ u + 0.5 * u @ m["R"] @ u
                     + m["q"] @ x + m["r"] @ u)

    def calcDiff(self, data: crocoddyl.ActionDataAbstract, x: np.ndarray,
                 u: np.ndarray | None = None) -> None:
        m = self.m
        data.Lxx[:, :] = m["Q"]
        if u is None:
            data.Lx[:] = m["q"] + m["Q"] @ x
            return
        data.Fx[:, :] = m["A"]
        data.Fu[:, :] = m["B"]
        data.Lx[:] = m["q"] + m["Q"] @ x + m["N"] @ u
        data.Lu[:] = m["r"] + m["N"].T @ x + m["R"] @ u
        data.Luu[:, :] = m["R"]
        data.Lxu[:, :] = m["N"]


RUNNING = ("xnext", "cost", "Fx", "Fu", "Lx", "Lu", "Lxx", "Lxu", "Luu")
TERMINAL = ("xnext", "cost", "Lx", "Lxx")


def test_lq_node_matches_its_reference_at_random_points() -> None:
    rng = np.random.default_rng(10)
    for _ in range(POINTS):
        m = random_lq(rng)
        models = lq_node(m), LQDerived(m)
        datas = [model.createData() for model in models]
        x, u = 3.0 * rng.standard_normal(NX), 3.0 * rng.standard_normal(NU)
        for model, data in zip(models, datas):
            model.calc(data, x, u)
            model.calcDiff(data, x, u)
        for name in RUNNING:
            assert_close(getattr(datas[0], name), getattr(datas[1], name), name)
        for model, data in zip(models, datas):
            model.calc(data, x)
            model.calcDiff(data, x)
        for name in TERMINAL:
            assert_close(getattr(datas[0], name), getattr(datas[1], name), f"terminal {name}")


def test_ddp_solves_the_same_problem_with_either() -> None:
    rng = np.random.default_rng(11)
    horizon = 6
    lqs = [random_lq(rng) for _ in range(horizon + 1)]
    x0 = rng.standard_normal(NX)
    solutions = []
    for make in (lq_node, LQDerived):
        nodes = [make(m) for m in lqs]
        problem = crocoddyl.ShootingProblem(x0, nodes[:-1], nodes[-1])
        solver = crocoddyl.SolverDDP(problem)
        assert solver.solve([x0] * (horizon + 1), [np.zeros(NU)] * horizon, 10, False, 1e-12)
        solutions.append({"xs": np.array(solver.xs), "us": np.array(solver.us),
                          "cost": solver.cost, "iterations": solver.iter})
    for name in ("xs", "us", "cost", "iterations"):
        assert_close(solutions[0][name], solutions[1][name], name)


class ConfigurationDerived(crocoddyl.ResidualModelAbstract):
    """r = q (-) q_ref = pin.difference(model, q_ref, q), Rx = its derivative in q."""

    def __init__(self, system: cq.System, reference: np.ndarray) -> None:
        crocoddyl.ResidualModelAbstract.__init__(self, system.state, system.nv, system.nu,
                                                 True, False, False)
        self.model, self.reference = system.model, reference

    def calc(self, data: crocoddyl.ResidualDataAbstract, x: np.ndarray,
             u: np.ndarray | None = None) -> None:
        data.r[:] = pin.difference(self.model, self.reference, x)

    def calcDiff(self, data: crocoddyl.ResidualDataAbstract, x: np.ndarray,
                 u: np.ndarray | None = None) -> None:
        data.Rx[:, :] = pin.dDifference(self.model, self.reference, x, pin.ARG1)


def random_configuration(system: cq.System) -> np.ndarray:
    """A configuration within the joint limits; a free flyer's position within 0.1 m."""
    lower = system.model.lowerPositionLimit.copy()
    upper = system.model.upperPositionLimit.copy()
    free = (lower < -1e10) | (upper > 1e10)  # the free flyer's limits are +-DBL_MAX
    lower[free], upper[free] = -0.1, 0.1
    return pin.randomConfiguration(system.model, lower, upper)


@pytest.fixture(scope="module", params=("rotz_sphere", "free_sphere"))
def configured(request: pytest.FixtureRequest) -> cq.System:
    return cq.load_system(request.param)


def test_configuration_residual_matches_its_reference_at_random_points(
        configured: cq.System, rng: np.random.Generator) -> None:
    system = configured
    pin.seed(20)
    collector = crocoddyl.DataCollectorAbstract()
    for _ in range(POINTS):
        reference, q = random_configuration(system), random_configuration(system)
        u = rng.standard_normal(system.nu)
        residuals = (cq.ResidualModelConfiguration(system.state, reference, system.nu),
                     ConfigurationDerived(system, reference))
        datas = [residual.createData(collector) for residual in residuals]
        for residual, data in zip(residuals, datas):
            residual.calc(data, q, u)
            residual.calcDiff(data, q, u)
        for name in ("r", "Rx", "Ru"):
            assert_close(getattr(datas[0], name), getattr(datas[1], name), name)


def test_configuration_cost_matches_its_reference(configured: cq.System,
                                                  rng: np.random.Generator) -> None:
    """As the MPC weighs it: a weighted quadratic of the residual (Lx = Rx' W r, Lxx = Rx' W Rx)."""
    system = configured
    pin.seed(21)
    collector = crocoddyl.DataCollectorAbstract()
    activation = crocoddyl.ActivationModelWeightedQuad(rng.uniform(0.5, 2.0, system.nv))
    for _ in range(POINTS // 5):
        reference, q = random_configuration(system), random_configuration(system)
        u = rng.standard_normal(system.nu)
        costs = [crocoddyl.CostModelResidual(system.state, activation, residual) for residual in
                 (cq.ResidualModelConfiguration(system.state, reference, system.nu),
                  ConfigurationDerived(system, reference))]
        datas = [cost.createData(collector) for cost in costs]
        for cost, data in zip(costs, datas):
            cost.calc(data, q, u)
            cost.calcDiff(data, q, u)
        for name in ("cost", "Lx", "Lxx", "Lu", "Luu", "Lxu"):
            assert_close(getattr(datas[0], name), getattr(datas[1], name), name)

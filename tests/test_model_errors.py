"""Bad input raises a clear Python exception; nothing crashes or returns NaN."""

from __future__ import annotations

import crocoddyl
import numpy as np
import pytest
from conftest import make_model

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.systems import build_scene


@pytest.fixture(scope="module")
def free_model() -> tuple[cq.System, cq.ActionModelCQDC]:
    system = cq.load_system("free_sphere")
    return system, make_model(system)


def test_wrong_dimensions(free_model) -> None:
    system, model = free_model
    data = model.createData()
    with pytest.raises(ValueError, match="x has wrong dimension"):
        model.calc(data, np.zeros(5), np.zeros(system.nu))
    with pytest.raises(ValueError, match="u has wrong dimension"):
        model.calc(data, system.q0, np.zeros(3))
    with pytest.raises(ValueError, match="u has wrong dimension"):
        model.calcDiff(data, system.q0, np.zeros(17))


def test_nan_and_quaternion(free_model) -> None:
    system, model = free_model
    data = model.createData()
    q = system.q0.copy()
    q[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        model.calc(data, q, np.zeros(system.nu))
    u = np.zeros(system.nu)
    u[3] = np.inf
    with pytest.raises(ValueError, match="NaN or infinite"):
        model.calc(data, system.q0, u)
    q = system.q0.copy()
    q[3:7] *= 1.1
    with pytest.raises(ValueError, match="quaternion"):
        model.calc(data, q, np.zeros(system.nu))


def test_unknown_names() -> None:
    with pytest.raises(ValueError, match="unknown system 'rotz_banana'"):
        cq.load_system("rotz_banana")
    scene = build_scene("rotz_cuboid")
    with pytest.raises(ValueError, match="unknown geometry 'no_such_link'"):
        cq.QuasiDynamicSystem(scene.model, scene.collision_model, scene.object_joint, [("cuboid_0", "no_such_link")], 200.0)
    with pytest.raises(ValueError, match="unknown object joint"):
        cq.QuasiDynamicSystem(scene.model, scene.collision_model, "hinge?", [], 200.0)
    with pytest.raises(ValueError, match="must belong to the object"):
        cq.QuasiDynamicSystem(scene.model, scene.collision_model, scene.object_joint, [("link_3.0_tip_0", "cuboid_0")], 200.0)


def test_bad_parameters(free_model) -> None:
    system, model = free_model
    for name, value in [("kappa", 0.0), ("kappa", np.nan), ("h", -0.1)]:
        with pytest.raises(ValueError, match=name.split("_")[0]):
            setattr(model, name, value)
    # The contact parameters are the system's: checked there, refused on the model.
    for name, value in [("friction", -1.0), ("detection_distance", 0.0)]:
        with pytest.raises(ValueError, match=name.split("_")[0]):
            setattr(system, name, value)
    with pytest.raises(ValueError, match="stiffness has wrong dimension"):
        system.stiffness = np.ones(3)
    for name, value in [("friction", 0.5), ("detection_distance", 0.1), ("stiffness", np.ones(system.nu))]:
        with pytest.raises(ValueError, match=f"set model.system.{name} instead"):
            setattr(model, name, value)
    assert (model.friction, model.detection_distance) == (system.friction, system.detection_distance)
    with pytest.raises(ValueError, match="barrier tolerance"):
        model.barrier_tolerance = -1.0
    with pytest.raises(ValueError, match="reference has wrong dimension"):
        cq.ResidualModelConfiguration(system.state, np.zeros(4), system.nu)
    costs = crocoddyl.CostModelSum(system.state, 3)
    with pytest.raises(ValueError, match="nu"):
        cq.ActionModelCQDC(system, costs)


def test_bad_state_inside_a_parallel_problem(free_model) -> None:
    """Exceptions cannot cross OpenMP: the node records the error instead."""
    system, model = free_model
    problem = crocoddyl.ShootingProblem(system.q0, [model] * 4, model)
    problem.nthreads = 2
    xs = [system.q0.copy() for _ in range(5)]
    xs[2][3:7] *= 2.0
    us = [np.zeros(system.nu)] * 4
    problem.calc(xs, us)
    assert "quaternion" in problem.runningDatas[2].error
    assert problem.runningDatas[2].cost == np.inf
    assert problem.runningDatas[1].error == ""


def random_input(system: cq.System, rng: np.random.Generator, trial: int) -> tuple[np.ndarray, np.ndarray]:
    """A random or extreme (x, u): kinds cycle with the trial number."""
    extremes = [0.0, 1e-300, 1e300, -1e300, np.nan, np.inf, -np.inf, 1e6, -1e6]
    kind = trial % 6
    q = system.state.rand()
    u = rng.uniform(-system.u_bound, system.u_bound, system.nu)
    if kind == 1:  # extreme values at random places
        q[rng.integers(system.nq)] = rng.choice(extremes)
        u[rng.integers(system.nu)] = rng.choice(extremes)
    elif kind == 2:  # deep penetration: the object inside the fingers or the table
        q[: system.object_nq] = system.q0[: system.object_nq]
        q[: min(3, system.object_nq)] += rng.normal(0.0, 0.03, min(3, system.object_nq))
        u = rng.uniform(-1.0, 1.0, system.nu)
    elif kind == 3:  # wrong sizes
        q = q[: rng.integers(system.nq + 5)] if rng.random() < 0.5 else np.concatenate([q, [0.0]])
    elif kind == 4:  # unnormalized quaternions (a hinge has none: scaled angles then)
        q[system.object_q[-4:]] *= rng.uniform(0.0, 2.0)
    elif kind == 5:  # every entry extreme, as a whole (x = 1e300 everywhere)
        value = rng.choice(extremes)
        q = np.full(system.nq, value) if rng.random() < 0.5 else q
        u = np.full(system.nu, rng.choice(extremes)) if rng.random() < 0.5 else u
    return q, u


def check_finite(data, terminal: bool) -> None:
    """Whatever an entry point returns without raising is finite."""
    fields = ["Lx", "Lxx"] if terminal else ["xnext", "Fx", "Fu", "Lx", "Lu", "Lxx", "Luu"]
    assert np.isfinite(data.cost)
    for name in fields:
        assert np.all(np.isfinite(getattr(data, name))), name


def fuzz(system: cq.System, model: cq.ActionModelCQDC, rng: np.random.Generator, calls: int,
         terminal_share: float) -> dict[str, int]:
    """Random and extreme calls, running and terminal: a finite result or a
    ValueError; every 50th running input also inside Crocoddyl's parallel
    loop, where the node records data.error instead."""
    data = model.createData()
    problem = crocoddyl.ShootingProblem(system.q0, [model] * 2, model)
    problem.nthreads = 2
    outcomes = {"ok": 0, "error": 0, "terminal_ok": 0, "terminal_error": 0, "parallel": 0}
    for trial in range(calls):
        q, u = random_input(system, rng, trial)
        terminal = rng.random() < terminal_share
        key = "terminal_" if terminal else ""
        try:
            if terminal:
                model.calc(data, q)
                model.calcDiff(data, q)
            else:
                model.calc(data, q, u)
                model.calcDiff(data, q, u)
        except ValueError:
            outcomes[key + "error"] += 1
        else:
            outcomes[key + "ok"] += 1
            check_finite(data, terminal)
        if trial % 50 == 0 and q.size == system.nq and u.size == system.nu:
            outcomes["parallel"] += 1
            # The terminal node runs after the loop (it raises): keep it valid.
            xs, us = [system.q0, q, system.q0], [u, u]
            problem.calc(xs, us)
            problem.calcDiff(xs, us)
            node = problem.runningDatas[1]
            if node.error == "":
                check_finite(node, terminal=False)
            else:
                assert node.cost == np.inf
    return outcomes


def test_random_and_extreme_inputs(free_model, rng: np.random.Generator) -> None:
    """10,000 random and extreme inputs, a third of them terminal calls: a
    finite result or a ValueError."""
    system, model = free_model
    outcomes = fuzz(system, model, rng, 10_000, terminal_share=0.3)
    assert outcomes["ok"] > 2000 and outcomes["error"] > 2000, outcomes
    assert outcomes["terminal_ok"] > 1000 and outcomes["terminal_error"] > 1000, outcomes


@pytest.mark.slow
@pytest.mark.parametrize("kappa", [1.0, 100.0, 1e6])
@pytest.mark.parametrize("name", cq.SYSTEM_NAMES)
def test_random_and_extreme_inputs_everywhere(name: str, kappa: float, rng: np.random.Generator) -> None:
    """100,000 calls over the four systems and three kappa, 10% terminal."""
    system = cq.load_system(name)
    model = make_model(system, kappa=kappa)
    calls = -(-100_000 // (len(cq.SYSTEM_NAMES) * 3))
    outcomes = fuzz(system, model, rng, calls, terminal_share=0.1)
    assert outcomes["ok"] > calls // 5 and outcomes["terminal_ok"] > 0, outcomes


def test_infeasible_step_is_reported() -> None:
    """A fixed wall 5.5 cm inside the hinged sphere: rotating cannot separate them, and
    the largest relaxation (5.12 cm) is not enough."""
    system, q0 = wall_system(0.055)
    model = cq.ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu))
    data = model.createData()
    with pytest.raises(ValueError, match=r"No strictly feasible velocity.*sphere_0/wall \(phi = -0.055"):
        model.calc(data, q0, np.zeros(system.nu))


@pytest.mark.parametrize("depth, relaxation", [(0.005, 0.0064), (0.0003, 0.0004), (0.03, 0.0512)])
def test_wedged_step_is_relaxed(depth: float, relaxation: float) -> None:
    """A fixed wall `depth` inside the hinged sphere: no velocity changes phi, so the
    step needs gap = phi + relaxation > 0: the smallest 0.1 mm 2^k above the depth (and
    a quarter of 0.1 mm), which the model takes; the sphere turns as it would unblocked."""
    system, q0 = wall_system(depth)
    model = cq.ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu))
    data = model.createData()
    model.calc(data, q0, np.zeros(system.nu))
    assert data.contacts[0].phi == pytest.approx(-depth, abs=1e-12)
    assert data.relaxation == relaxation
    assert data.barrier_status == "converged"
    model.calcDiff(data, q0, np.zeros(system.nu))
    assert np.all(np.isfinite(data.Fx)) and np.all(np.isfinite(data.Fu))


def test_terminal_calc_checks_the_quaternion(free_model) -> None:
    system, model = free_model
    data = model.createData()
    q = system.q0.copy()
    q[3:7] *= 0.5
    with pytest.raises(ValueError, match="quaternion"):
        model.calc(data, q)
    with pytest.raises(ValueError, match="x has wrong dimension"):
        model.calcDiff(data, q[:4])


def test_unreachable_barrier_tolerance(free_model) -> None:
    _, model = free_model
    with pytest.raises(ValueError, match="unreachable in double precision"):
        model.barrier_tolerance = 1e-30


@pytest.mark.parametrize("nthreads", [1, 2])
def test_mpc_reports_a_bad_measured_state(nthreads: int) -> None:
    """Also with one thread: Crocoddyl's loop is then an inactive parallel region,
    which an exception must not leave either (it aborted the process)."""
    system = cq.load_system("free_sphere")
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79),
                                config=cq.default_config(system, nthreads=nthreads))
    mpc.step(system.q0, 0.0)
    q = system.q0.copy()
    q[3:7] *= 3.0  # not a unit quaternion
    with pytest.raises(ValueError, match="quaternion"):
        mpc.step(q, 0.1)


def wall_system(depth: float = 0.055) -> tuple[cq.QuasiDynamicSystem, np.ndarray]:
    """The hinged sphere (radius 6 cm) with a fixed wall `depth` inside it: no velocity
    separates them (by default deeper than the largest relaxation: no step at all)."""
    import coal
    import pinocchio as pin

    scene = build_scene("rotz_sphere")
    geometry = scene.collision_model.copy()
    centre = scene.model.jointPlacements[scene.model.getJointId(scene.object_joint)].translation
    wall = pin.GeometryObject("wall", 0, pin.SE3(np.eye(3), centre + [0.0, 0.0, 0.06 + 0.01 - depth]), coal.Box(0.2, 0.2, 0.02))
    geometry.addGeometryObject(wall)
    return cq.QuasiDynamicSystem(scene.model, geometry, scene.object_joint, [("sphere_0", "wall")], 200.0), scene.q0


def test_failed_calc_keeps_its_message_through_calcDiff() -> None:
    """In the parallel loop, calcDiff of a node whose calc failed keeps the
    calc's cause (it was replaced by 'derivatives are not finite')."""
    system, q0 = wall_system()
    model = cq.ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu))
    problem = crocoddyl.ShootingProblem(q0, [model] * 4, model)
    problem.nthreads = 2
    xs, us = [q0] * 5, [np.zeros(system.nu)] * 4
    problem.calc(xs, us)
    problem.calcDiff(xs, us)
    for data in problem.runningDatas:
        assert "No strictly feasible velocity" in data.error and "sphere_0/wall" in data.error, data.error
        assert data.cost == np.inf
    # Outside the loop: the calc raises, and a calcDiff after it raises the same cause.
    data = model.createData()
    with pytest.raises(ValueError, match="No strictly feasible velocity"):
        model.calc(data, q0, us[0])
    with pytest.raises(ValueError, match="No strictly feasible velocity.*sphere_0/wall"):
        model.calcDiff(data, q0, us[0])


def test_crocoddyl_state_residual_is_refused_on_a_free_object(free_sphere: cq.System) -> None:
    """crocoddyl.ResidualModelState takes an identity Jacobian on this state:
    wrong on the object's SE(3) block, so it is refused by name."""
    costs = crocoddyl.CostModelSum(free_sphere.state, free_sphere.nu)
    residual = crocoddyl.ResidualModelState(free_sphere.state, free_sphere.q0, free_sphere.nu)
    costs.addCost("posture", crocoddyl.CostModelResidual(free_sphere.state, residual), 1.0)
    with pytest.raises(ValueError, match="'posture'.*ResidualModelState.*use ResidualModelConfiguration"):
        cq.ActionModelCQDC(free_sphere, costs)
    # A weighted-activation cost and a control residual do not trip the check.
    ok = crocoddyl.CostModelSum(free_sphere.state, free_sphere.nu)
    configuration = cq.ResidualModelConfiguration(free_sphere.state, free_sphere.q0, free_sphere.nu)
    activation = crocoddyl.ActivationModelWeightedQuad(np.ones(free_sphere.nv))
    ok.addCost("posture", crocoddyl.CostModelResidual(free_sphere.state, activation, configuration), 1.0)
    ok.addCost("control", crocoddyl.CostModelResidual(free_sphere.state, crocoddyl.ResidualModelControl(free_sphere.state, free_sphere.nu)), 1.0)
    cq.ActionModelCQDC(free_sphere, ok)


def test_a_data_not_made_by_the_model_is_a_value_error(free_model) -> None:
    """The model casts its data statically: another model's data was read as its own
    (a segmentation fault with crocoddyl.ActionModelLQR's data, boost::bad_get with a
    free_sphere data on rotz_sphere)."""
    free_system, free = free_model
    rotz = cq.load_system("rotz_sphere")
    model = make_model(rotz)
    cuboid = make_model(cq.load_system("rotz_cuboid"))
    u = np.zeros(rotz.nu)
    for wrong in (crocoddyl.ActionModelLQR(rotz.nq, rotz.nu).createData(), free.createData(),
                  cuboid.createData(), None):
        for call in (lambda d: model.calc(d, rotz.q0, u), lambda d: model.calcDiff(d, rotz.q0, u),
                     lambda d: model.calc(d, rotz.q0), lambda d: model.calcDiff(d, rotz.q0)):
            with pytest.raises(ValueError, match="data was not created by this model"):
                call(wrong)
    # A data of an equal model (same system and costs) is still accepted.
    model.calc(make_model(rotz).createData(), rotz.q0, u)


def test_residual_with_no_data_is_a_value_error(free_model) -> None:
    """None as the residual's data was dereferenced (a segmentation fault)."""
    system, _ = free_model
    residual = cq.ResidualModelConfiguration(system.state, system.q0, system.nu)
    for call in (residual.calc, residual.calcDiff):
        with pytest.raises(ValueError, match="data is None"):
            call(None, system.q0, np.zeros(system.nu))

"""The contact-implicit MPC: references, interpolation, in-place updates, closed loop.

The default tests take well under a minute; the 200-step closed-loop
floors on all four systems are marked ``slow`` (``pytest -m slow``).
"""

from __future__ import annotations

import copy
import gc
import pickle
import time
from dataclasses import replace

import crocoddyl
import numpy as np
import pinocchio as pin
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc._core import PlanInterpolator, problem_contacts, shift_rows, solve_step, solver_trajectory
from crocoddyl_cqdc.loop import ClosedLoopLog, run_closed_loop
from crocoddyl_cqdc.metrics import CONTACT_THRESHOLD, contact_events, object_yaw, pair_labels
from crocoddyl_cqdc.planning.interpolation import Method, ReferenceInterpolator
from crocoddyl_cqdc.planning.mpc import (
    ContactImplicitMPC,
    MPCConfig,
    MPCResult,
    default_config,
)
from crocoddyl_cqdc.planning import reset_weight_schedule
from crocoddyl_cqdc.planning.references import (
    ConstantPosture,
    ObjectFollowingPosture,
    GoalPose,
    YawRate,
    default_hand_reference,
)
from crocoddyl_cqdc.sim import CQDCPlant
from crocoddyl_cqdc.systems import SPECS
from crocoddyl_cqdc.systems.allegro import START_POSTURE

VALVE_RESET_POSTURES = SPECS["rotz_valve"].reset_postures

RATE = 0.79  # commanded yaw rate [rad/s]


@pytest.fixture(scope="module")
def valve() -> cq.System:
    return cq.load_system("rotz_valve")


def test_joint_limit_cost_is_zero_inside_and_grows_beyond(free_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE),
                             config=default_config(free_sphere, joint_limit_weight=10.0))
    model = mpc.problem.runningModels[0]
    data = model.createData()
    u = np.zeros(free_sphere.nu)
    model.calc(data, free_sphere.q0, u)
    assert data.costs.costs["joint_limits"].cost == 0.0
    q = free_sphere.q0.copy()
    joint = free_sphere.hand_q[0]
    q[joint] = free_sphere.model.upperPositionLimit[joint] + 0.1
    model.calc(data, q, u)
    # Crocoddyl's cost data holds the unweighted cost; the sum weighs it (10).
    np.testing.assert_allclose(data.costs.costs["joint_limits"].cost, 0.5 * 0.1 ** 2, rtol=1e-9)
    assert "joint_limits" not in ContactImplicitMPC(
        free_sphere, YawRate(free_sphere, RATE)).problem.runningModels[0].costs.costs.todict()


def turned(system: cq.System, q: np.ndarray, angle: float) -> np.ndarray:
    """The quaternion (xyzw) of the free object in ``q`` turned by ``angle`` about the vertical."""
    rotation = pin.Quaternion(q[system.object_q[3:]]).toRotationMatrix()
    return pin.Quaternion(pin.exp3(angle * system.up) @ rotation).coeffs()


# --- references --------------------------------------------------------------------------------


def test_yaw_rate_recedes_from_the_measured_yaw(rotz_sphere: cq.System) -> None:
    q = rotz_sphere.q0.copy()
    q[rotz_sphere.object_q] = 0.3
    times = 2.0 + 0.1 * np.arange(11)
    refs = YawRate(rotz_sphere, RATE)(q, times)
    assert refs.shape == (11, 1)
    np.testing.assert_allclose(refs[:, 0], 0.3 + RATE * 0.1 * np.arange(1, 12))


def test_yaw_rate_of_the_free_object_turns_about_the_vertical(free_sphere: cq.System) -> None:
    times = 0.1 * np.arange(11)
    refs = YawRate(free_sphere, RATE)(free_sphere.q0, times)
    np.testing.assert_allclose(refs[:, :3], np.tile(free_sphere.q0[:3], (11, 1)))
    for i, row in enumerate(refs):
        np.testing.assert_allclose(row[3:], turned(free_sphere, free_sphere.q0, RATE * 0.1 * (i + 1)), atol=1e-12)


def test_goal_pose_bounded_rate_follows_the_geodesic(free_sphere: cq.System) -> None:
    goal = turned(free_sphere, free_sphere.q0, np.pi / 2)
    times = 0.1 * np.arange(11)
    reference = GoalPose(free_sphere, free_sphere.q0[:3], goal, max_rate=1.0)
    refs = reference(free_sphere.q0, times)
    angles = [reference.angle_to_goal(np.concatenate([row, free_sphere.q0[7:]])) for row in refs]
    expected = np.maximum(np.pi / 2 - 0.1 * np.arange(1, 12), 0.0)
    np.testing.assert_allclose(angles, expected, atol=1e-9)
    np.testing.assert_allclose(GoalPose(free_sphere, free_sphere.q0[:3], goal)(free_sphere.q0, times)[:, 3:],
                               np.tile(pin.Quaternion(goal).normalized().coeffs(), (11, 1)))
    with pytest.raises(ValueError):
        GoalPose(cq.load_system("rotz_cuboid"), free_sphere.q0[:3], goal)


def test_finger_posture_matches_the_scene_order() -> None:
    cuboid = cq.load_system("rotz_cuboid")  # the authors' start posture is already clear there
    np.testing.assert_array_equal(cuboid.posture(START_POSTURE), cuboid.hand_start_posture)


def test_valve_reset_reference_alternates_fingers_with_phases(valve: cq.System) -> None:
    h = 0.1
    reference = default_hand_reference(valve, h)
    low, high = (valve.posture(p) for p in VALVE_RESET_POSTURES)
    times = h * np.arange(100)  # one period
    refs = reference(valve.q0, times)
    blend = (refs - low) / np.where(high != low, high - low, 1.0)
    moving = np.flatnonzero(high != low)
    assert np.all((blend[:, moving] > -1e-12) & (blend[:, moving] < 1 + 1e-12))
    np.testing.assert_allclose(reference(valve.q0, times + 10.0), refs, atol=1e-12)  # periodic
    # Middle, ring and thumb lead the index by a quarter, half, three quarters of a period.
    index = valve.model.idx_qs[valve.model.getJointId("joint_1.0")] - valve.hand_q[0]
    lags = {"joint_5.0": 25, "joint_9.0": 50, "joint_13.0": 75}  # middle, ring, thumb
    for joint, lag in lags.items():
        k = valve.model.idx_qs[valve.model.getJointId(joint)] - valve.hand_q[0]
        np.testing.assert_allclose(blend[:100 - lag, k], blend[lag:, index], atol=1e-9)


def test_constant_posture(rotz_sphere: cq.System) -> None:
    refs = ConstantPosture(rotz_sphere.hand_reset_posture)(rotz_sphere.q0, np.zeros(4))
    np.testing.assert_array_equal(refs, np.tile(rotz_sphere.hand_reset_posture, (4, 1)))


def test_object_following_posture_moves_each_fingertip_with_the_object(
        free_sphere: cq.System, rotz_sphere: cq.System) -> None:
    """With the sphere 2 cm off its start the reset reference's fingertips are 2 cm off the
    reset posture's, along the offset, within the joint limits; at the start, and on a hinge,
    it is the reset posture; the MPC takes it with ``reset_follows_object``."""
    system = free_sphere
    base = ConstantPosture(system.hand_reset_posture)
    follow = ObjectFollowingPosture(system, base)
    times = np.arange(3) * 0.1
    assert np.array_equal(follow(system.q0, times), base(system.q0, times))
    q = system.q0.copy()
    offset = np.array([0.0, -0.02, 0.01])
    q[system.object_q[:3]] += offset
    rows = follow(q, times)
    assert rows.shape == (3, system.nu) and np.array_equal(rows[0], rows[2])
    data = system.model.createData()

    def tips(hand: np.ndarray) -> np.ndarray:
        full = system.q0.copy()
        full[system.hand_idx_q] = hand
        pin.framesForwardKinematics(system.model, data, full)
        return np.array([data.oMf[system.model.getFrameId(f)].translation
                         for f in ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")])

    moved = tips(rows[0]) - tips(system.hand_reset_posture)
    assert np.abs(moved - offset).max() < 1e-3  # within a millimetre of the offset
    lower = system.model.lowerPositionLimit[system.hand_idx_q]
    upper = system.model.upperPositionLimit[system.hand_idx_q]
    assert np.all(rows >= lower - 1e-12) and np.all(rows <= upper + 1e-12)
    hinge = ObjectFollowingPosture(rotz_sphere, ConstantPosture(rotz_sphere.hand_reset_posture))
    turned = rotz_sphere.q0.copy()
    turned[rotz_sphere.object_q[0]] += 0.5
    assert np.array_equal(hinge(turned, times), rotz_sphere.hand_reset_posture[None].repeat(3, 0))
    config = replace(default_config(system), reset_follows_object=True)
    mpc = ContactImplicitMPC(system, YawRate(system, RATE), config=config)
    assert isinstance(mpc.hand_reference, ObjectFollowingPosture)
    with pytest.raises(ValueError, match="reset_follows_object"):
        replace(config, reset_follows_object=1).validate(system)


def test_reset_weight_schedule() -> None:
    assert reset_weight_schedule(10) == (1e-2,) * 8 + (1.0,) * 2


# --- interpolation -----------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["linear", "cubic"])
def test_interpolator_reproduces_the_knots(free_sphere: cq.System, method: Method) -> None:
    rng = np.random.default_rng(3)
    n, h, t0 = 10, 0.1, 4.2
    times = t0 + h * np.arange(n + 1)
    xs = np.array([pin.randomConfiguration(free_sphere.model, -np.ones(free_sphere.nq), np.ones(free_sphere.nq))
                   for _ in range(n + 1)])
    forces = rng.normal(size=(n, 5, 3))
    interp = ReferenceInterpolator(free_sphere.model, free_sphere.hand_q, times, xs, forces, method)
    for i, t in enumerate(times):
        np.testing.assert_allclose(interp.q(t), xs[i], atol=1e-12)
        np.testing.assert_allclose(interp.joint_positions(t), xs[i, free_sphere.hand_q], atol=1e-12)
        np.testing.assert_allclose(interp.forces(t), forces[max(i - 1, 0)], atol=1e-12)
    # Velocities are the derivative of positions; positions are clamped outside the plan.
    t, dt = t0 + 0.537, 1e-6
    np.testing.assert_allclose(interp.joint_velocities(t),
                               (interp.joint_positions(t + dt) - interp.joint_positions(t - dt)) / (2 * dt),
                               atol=1e-5)
    np.testing.assert_allclose(interp.q(t0 - 1.0), xs[0])
    np.testing.assert_allclose(interp.q(times[-1] + 1.0), xs[-1])
    assert abs(np.linalg.norm(interp.q(t)[free_sphere.object_q[3:]]) - 1.0) < 1e-12
    sample = interp.sample(times[:3])
    assert sample.q.shape == (3, 16) and sample.forces.shape == (3, 5, 3)


def test_cubic_interpolator_has_continuous_velocities(rotz_sphere: cq.System) -> None:
    rng = np.random.default_rng(4)
    times = 0.1 * np.arange(6)
    xs = rng.normal(size=(6, rotz_sphere.nq))
    interp = ReferenceInterpolator(rotz_sphere.model, rotz_sphere.hand_q, times, xs, np.zeros((5, 4, 3)))
    for t in times[1:-1]:
        np.testing.assert_allclose(interp.joint_velocities(t - 1e-9), interp.joint_velocities(t + 1e-9), atol=1e-4)
    linear = ReferenceInterpolator(rotz_sphere.model, rotz_sphere.hand_q, times, xs, np.zeros((5, 4, 3)),
                                   "linear")
    np.testing.assert_allclose(linear.joint_velocities(0.15), (xs[2, rotz_sphere.hand_q] - xs[1, rotz_sphere.hand_q]) / 0.1)
    with pytest.raises(ValueError):
        ReferenceInterpolator(rotz_sphere.model, rotz_sphere.hand_q, times, xs, np.zeros((5, 4, 3)),
                              "spline")  # type: ignore[arg-type]


@pytest.mark.parametrize("method", ["linear", "cubic"])
@pytest.mark.parametrize("name", ["free_sphere", "rotz_sphere"])
def test_vectorized_interpolation_is_the_scalar_one_bit_for_bit(
        name: str, method: Method, request: pytest.FixtureRequest) -> None:
    system: cq.System = request.getfixturevalue(name)
    rng = np.random.default_rng(5)
    n, h, t0 = 10, 0.1, 1.3
    times = t0 + h * np.arange(n + 1)
    xs = np.array([pin.randomConfiguration(system.model, -np.ones(system.nq), np.ones(system.nq))
                   for _ in range(n + 1)])
    interp = ReferenceInterpolator(system.model, system.hand_q, times, xs,
                                   rng.normal(size=(n, len(system.pair_names), 3)), method)
    # Knots, the next step's knots (as the MPC's warm start asks), between knots, outside.
    queries = np.concatenate([times, (t0 + h) + h * np.arange(n + 1), t0 + 0.05 + h * np.arange(n),
                              [t0 - 1.0, times[-1] + 1.0], rng.uniform(t0, times[-1], 7)])
    configurations, sample = interp.configurations(queries), interp.sample(queries)
    for k, t in enumerate(queries):
        np.testing.assert_array_equal(configurations[k], interp.q(t))
        reference = interp(t)
        for stacked, one in zip(sample, reference, strict=True):
            np.testing.assert_array_equal(stacked[k], one)
        np.testing.assert_array_equal(reference.q, interp.joint_positions(t))
        np.testing.assert_array_equal(reference.v, interp.joint_velocities(t))
        np.testing.assert_array_equal(reference.forces, interp.forces(t))


def test_plan_interpolator_checks_its_plan_and_keeps_its_model(rotz_sphere: cq.System) -> None:
    times = 0.1 * np.arange(4)
    xs = np.tile(rotz_sphere.q0, (4, 1))
    forces = np.zeros((3, 12))
    hand = np.asarray(rotz_sphere.hand_q, dtype=np.int64)
    model = pin.Model(rotz_sphere.model)  # a model only the interpolator will hold
    interp = PlanInterpolator(model, hand, times, xs, forces, "cubic")
    del model
    gc.collect()
    np.testing.assert_array_equal(interp.q(0.15), rotz_sphere.q0)
    replanned = interp.replan(times + 1.0, xs + 0.1, forces + 1.0)
    np.testing.assert_array_equal(replanned.q(1.15), rotz_sphere.q0 + 0.1)
    np.testing.assert_array_equal(replanned.flat_forces(1.15), np.ones(12))
    assert replanned.method == "cubic"
    bad = {"times": (times[::-1], xs, forces, hand, "increase"),
           "nan": (times, np.where(np.eye(4, rotz_sphere.nq) > 0, np.nan, xs), forces, hand, "NaN"),
           "columns": (times, xs[:, :-1], forces, hand, "columns"),
           "forces": (times, xs, forces[:2], hand, "N steps"),
           "index": (times, xs, forces, hand + 100, "hand index")}
    for name, (t, x, f, index, message) in bad.items():
        with pytest.raises(ValueError, match=message):
            PlanInterpolator(rotz_sphere.model, index, t, x, f, "cubic")
    # A NaN time went through the clamp to the plan and came out as NaN.
    for query in (interp.q, interp.joint_positions, interp.joint_velocities, interp.flat_forces,
                  lambda t: interp.flat_sample(np.array([0.0, t])), lambda t: interp.configurations(np.array([t]))):
        with pytest.raises(ValueError, match="the time nan is not finite"):
            query(np.nan)


def test_plan_pickles_and_copies(free_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE))
    result = mpc.step(free_sphere.q0, 0.0)
    for clone in (copy.deepcopy(result), pickle.loads(pickle.dumps(result))):
        np.testing.assert_array_equal(clone.xs, result.xs)
        for t in result.times[:-1] + 0.043:
            np.testing.assert_array_equal(clone.interpolator.q(t), result.interpolator.q(t))
            np.testing.assert_array_equal(clone.interpolator.forces(t), result.interpolator.forces(t))
            np.testing.assert_array_equal(clone.interpolator.joint_velocities(t),
                                          result.interpolator.joint_velocities(t))


def test_shift_rows_reads_between_rows_and_zero_past_the_end() -> None:
    rows = np.arange(12.0).reshape(4, 3)
    np.testing.assert_array_equal(shift_rows(rows, 0.0), rows)
    np.testing.assert_array_equal(shift_rows(rows, 1.0), np.vstack([rows[1:], np.zeros(3)]))
    np.testing.assert_array_equal(shift_rows(rows, 2.5)[0], 0.5 * (rows[2] + rows[3]))
    np.testing.assert_array_equal(shift_rows(rows, 2.5)[1], 0.5 * rows[3])
    np.testing.assert_array_equal(shift_rows(rows, 9.0), 0.0)
    # One row (eigenpy maps a (1, n) C-order array as an Eigen::Ref with the
    # wrong stride: the binding takes its own copy).
    np.testing.assert_array_equal(np.ravel(shift_rows(np.arange(16.0).reshape(1, 16), 0.0)), np.arange(16.0))
    with pytest.raises(ValueError, match="shift"):
        shift_rows(rows, -1.0)


def test_solve_step_is_the_step_written_with_crocoddyls_api(rotz_sphere: cq.System,
                                                            free_sphere: cq.System) -> None:
    """The C++ step (references, x0, warm start, solve, plan) gives, bit for bit,
    what the same calls through Crocoddyl's Python API give."""
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE), config=MPCConfig(nthreads=1))
    twin = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE), config=MPCConfig(nthreads=1))
    plant = CQDCPlant(rotz_sphere)
    q, previous = rotz_sphere.q0.copy(), None
    for k in range(4):
        t = 0.1 * k
        result = mpc.step(q, t)
        times = t + 0.1 * np.arange(11)
        for residual, reference in zip(twin._residuals, mpc.references, strict=True):
            residual.reference = reference
        twin.problem.x0 = q
        for node, twin_node in zip(mpc.problem.runningModels, twin.problem.runningModels):
            twin_node.u_lb, twin_node.u_ub = node.u_lb, node.u_ub  # the joint limits' bounds
        us = list(shift_rows(previous.us, 1.0)) if previous is not None else [np.zeros(16)] * 10
        xs = ([q, *previous.interpolator.configurations(times[1:])] if previous is not None
              else twin.problem.rollout(us))
        twin.solver.solve(xs, us, 1, previous is None, 1.0)
        np.testing.assert_array_equal(result.xs, np.array(twin.solver.xs))
        np.testing.assert_array_equal(result.us, np.array(twin.solver.us))
        assert result.cost == twin.solver.cost
        interp = ReferenceInterpolator(rotz_sphere.model, rotz_sphere.hand_q, times, result.xs,
                                       result.forces)
        for s in times[:-1] + 0.037:
            np.testing.assert_array_equal(result.interpolator.q(s), interp.q(s))
            np.testing.assert_array_equal(result.interpolator.forces(s), interp.forces(s))
        q, previous = plant.transition(q, result.u0), result
    refs = mpc.references
    plan = previous.interpolator.core

    def call(references=refs, previous_us=np.zeros((10, 16)), shift=0.0, previous_plan=None,
             iterations=1, step_times=times):
        return solve_step(mpc.solver, mpc._residuals, references, q, previous_us, shift,
                          previous_plan, iterations, 1.0, step_times, mpc._interpolation)

    with pytest.raises(ValueError, match="us is 9 x 16"):
        call(previous_us=np.zeros((9, 16)))
    with pytest.raises(ValueError, match="shift must be finite and non-negative"):
        call(shift=-1.0)
    other = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE))._interpolation
    with pytest.raises(ValueError, match="guess is 10 x 23"):
        call(previous_plan=other)
    with pytest.raises(TypeError):
        call(previous_plan=np.zeros((10, 17)))
    with pytest.raises(ValueError, match="10 times for 11 knots"):
        call(previous_plan=plan, step_times=times[:10])
    with pytest.raises(ValueError, match="iterations"):
        call(iterations=0)
    with pytest.raises(ValueError, match="rows of references"):
        call(references=refs[:3])


# --- the MPC -----------------------------------------------------------------------------------


def test_problem_structure_and_defaults(rotz_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE))
    cfg = mpc.config
    assert (cfg.horizon, cfg.h, cfg.kappa, cfg.iterations) == (10, 0.1, 100.0, 1)
    assert (cfg.solver, cfg.line_search) == ("BoxDDP", None)
    # BoxDDP whose later iterations start their line search where recent steps accepted.
    assert type(mpc.solver) is cq.SolverBoxDDPRecentStep
    assert isinstance(mpc.solver, crocoddyl.SolverBoxDDP)
    assert mpc.problem.T == 10
    models = mpc.problem.runningModels
    assert len({id(m) for m in models}) == 10  # one model per node
    for i, model in enumerate(models):
        costs = model.costs.costs
        assert set(costs.todict()) == {"object", "reset", "control"}
        np.testing.assert_array_equal(costs["object"].cost.activation.weights[rotz_sphere.object_v], 10.0)
        np.testing.assert_array_equal(costs["reset"].cost.activation.weights[rotz_sphere.hand_v],
                                      1e-2 if i < 8 else 1.0)
        assert costs["control"].weight == 0.04
        np.testing.assert_array_equal(model.u_ub, rotz_sphere.u_bound)
        assert model.kappa == 100.0 and model.h == 0.1
    terminal = mpc.problem.terminalModel.costs.costs
    assert set(terminal.todict()) == {"object", "reset"}
    np.testing.assert_array_equal(terminal["object"].cost.activation.weights[rotz_sphere.object_v], 100.0)
    np.testing.assert_array_equal(terminal["reset"].cost.activation.weights[rotz_sphere.hand_v], 1e3)
    fddp = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE), config=MPCConfig(solver="BoxFDDP"))
    assert isinstance(fddp.solver, crocoddyl.SolverBoxFDDP)
    assert default_config(free_system := cq.load_system("free_sphere")).iterations == 2
    assert default_config(free_system, iterations=3).iterations == 3


def test_steps_update_in_place_and_warm_start_by_shifting(rotz_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE))
    problem, solver = mpc.problem, mpc.solver
    models = [*problem.runningModels, problem.terminalModel]
    data = problem.runningDatas[0]
    plant = CQDCPlant(rotz_sphere)
    q, h = rotz_sphere.q0.copy(), mpc.config.h
    np.testing.assert_array_equal(mpc.shifted_inputs(0.0), 0.0)  # cold start
    previous: MPCResult | None = None
    for k in range(4):
        t = k * h
        if previous is not None:
            shifted = mpc.shifted_inputs(t)
            np.testing.assert_array_equal(shifted[:-1], previous.us[1:])
            np.testing.assert_array_equal(shifted[-1], 0.0)
            np.testing.assert_allclose(mpc.shifted_inputs(t - 0.5 * h)[:-1],
                                       0.5 * (previous.us[:-1] + previous.us[1:]), atol=1e-12)
        result = previous = mpc.step(q, t)
        # Same problem, solver, models and data; references and x0 written into them.
        assert mpc.problem is problem and mpc.solver is solver
        now = [*problem.runningModels, problem.terminalModel]
        assert all(a is b for a, b in zip(models, now, strict=True))
        np.testing.assert_array_equal(problem.x0, q)
        np.testing.assert_allclose(data.xnext, result.xs[1])  # the data the solver used
        for i, model in enumerate(models):
            reference = model.costs.costs["object"].cost.residual.reference
            np.testing.assert_allclose(reference[rotz_sphere.object_q],
                                       q[rotz_sphere.object_q] + RATE * h * (i + 1))
            np.testing.assert_allclose(reference[rotz_sphere.hand_q], rotz_sphere.hand_reset_posture)
        np.testing.assert_array_equal(result.xs[0], q)
        np.testing.assert_allclose(mpc.references[:, rotz_sphere.object_q],
                                      q[rotz_sphere.object_q] + RATE * h * np.arange(1, 12)[:, None])
        q = plant.transition(q, result.u0)
    # Between knots (a 20 Hz caller with h = 0.1 s) and after a reset.
    assert mpc.step(q, 4.5 * h).times[0] == 4.5 * h
    mpc.reset()
    np.testing.assert_array_equal(mpc.shifted_inputs(5 * h), 0.0)


def test_step_reports_where_its_time_goes(rotz_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE), config=MPCConfig(nthreads=1))
    for k in range(2):
        start = time.perf_counter()
        result = mpc.step(rotz_sphere.q0, 0.1 * k)
        elapsed = time.perf_counter() - start
        parts = mpc.timings
        assert set(parts) == {"references", "warm_start", "solver", "result"}
        assert all(v >= 0.0 for v in parts.values()) and sum(parts.values()) <= elapsed
        assert result.solve_time == pytest.approx(parts["warm_start"] + parts["solver"], abs=1e-5)


def test_result_is_plain_arrays_consistent_with_the_model(rotz_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE))
    result = mpc.step(rotz_sphere.q0, 1.0)
    n, pairs = 10, len(rotz_sphere.pair_names)
    assert result.xs.shape == (n + 1, rotz_sphere.nq) and result.us.shape == (n, rotz_sphere.nu)
    assert result.forces.shape == result.lambdas.shape == (n, pairs, 3)
    assert result.phi.shape == (n, pairs)
    np.testing.assert_allclose(result.times, 1.0 + 0.1 * np.arange(n + 1))
    assert np.all(np.abs(result.us) <= rotz_sphere.u_bound + 1e-12)
    # The plan is a rollout of the model from the measured q.
    model = mpc.problem.runningModels[0]
    data = model.createData()
    for i in range(n):
        model.calc(data, result.xs[i], result.us[i])
        np.testing.assert_allclose(data.xnext, result.xs[i + 1], atol=1e-9)
    model.calc(data, result.xs[0], result.us[0])
    np.testing.assert_allclose(result.forces[0], [c.force for c in data.contacts], atol=1e-9)
    np.testing.assert_allclose(result.interpolator.q(result.times[3]), result.xs[3])
    saved = result.to_dict()
    assert isinstance(saved["xs"], np.ndarray) and saved["pair_names"] == list(rotz_sphere.pair_names)
    with pytest.raises(ValueError):
        mpc.step(rotz_sphere.q0[:-1], 0.0)


@pytest.mark.parametrize("horizon", [1, 10])
def test_bulk_reads_equal_the_nodes_one_by_one(free_sphere: cq.System, horizon: int) -> None:
    """`solver_trajectory` and `problem_contacts` (one binding call each; the
    MPC's `solve_step` reads the nodes the same way) return what reading each
    node and contact from Python gives."""
    mpc = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE),
                             config=default_config(free_sphere, horizon=horizon))
    result = mpc.step(free_sphere.q0, 0.0)
    xs, us, cost, iterations = solver_trajectory(mpc.solver)
    np.testing.assert_array_equal(np.reshape(xs, (horizon + 1, -1)), np.array(list(mpc.solver.xs)))
    np.testing.assert_array_equal(np.reshape(us, (horizon, -1)), np.array(list(mpc.solver.us)))
    assert cost == mpc.solver.cost and iterations == mpc.solver.iter
    xs = np.reshape(xs, (horizon + 1, -1))
    consistent, errors, terminal_error, forces, lambdas, phi = problem_contacts(mpc.problem, xs)
    datas = list(mpc.problem.runningDatas)
    assert consistent == all(np.array_equal(d.xnext, x) for d, x in zip(datas, xs[1:]))
    shifted = xs.copy()
    shifted[-1, 0] += 1e-9  # one entry off: not the trajectory the nodes were evaluated along
    assert not problem_contacts(mpc.problem, shifted)[0]
    with pytest.raises(ValueError, match="xs is"):
        problem_contacts(mpc.problem, xs[1:])
    assert errors == [] and terminal_error == ""
    np.testing.assert_array_equal(forces, [c.force for d in datas for c in d.contacts])
    np.testing.assert_array_equal(lambdas, [c.lambda_ for d in datas for c in d.contacts])
    np.testing.assert_array_equal(np.reshape(phi, (horizon, -1)), [[c.phi for c in d.contacts] for d in datas])
    np.testing.assert_array_equal(result.forces.reshape(-1, 3), forces)


def test_plant_is_the_stiff_model(rotz_sphere: cq.System) -> None:
    plant = CQDCPlant(rotz_sphere)
    assert plant.kappa == 1e4 and plant.h == 0.1
    u = np.full(rotz_sphere.nu, -0.01)  # open the fingers: away from the sphere
    q = plant.transition(rotz_sphere.q0, u)
    np.testing.assert_allclose(q[rotz_sphere.hand_q], rotz_sphere.q0[rotz_sphere.hand_q] + u, atol=1e-4)
    # Less force at a distance than in the planner's model.
    smooth = CQDCPlant(rotz_sphere, kappa=100.0).transition(rotz_sphere.q0, u)
    deviation = [np.abs(x[rotz_sphere.hand_q] - rotz_sphere.q0[rotz_sphere.hand_q] - u).max() for x in (q, smooth)]
    assert deviation[0] < 0.1 * deviation[1]
    assert plant.phi.shape == (4,) and plant.forces.shape == (4, 3)
    assert plant.barrier_status == "converged"
    fine = CQDCPlant(rotz_sphere, substeps=10)
    assert fine.h == 0.1 and fine.model.h == pytest.approx(0.01)
    np.testing.assert_allclose(fine.transition(rotz_sphere.q0, u)[rotz_sphere.hand_q], q[rotz_sphere.hand_q], atol=1e-4)
    np.testing.assert_array_equal(fine.phi, plant.phi)  # at the start of the step
    with pytest.raises(ValueError):
        CQDCPlant(rotz_sphere, substeps=0)


def test_contact_events_count_makes_and_breaks() -> None:
    phi = np.array([[0.01, 0.0], [0.001, 0.0], [0.01, 0.0], [0.002, 0.01], [0.002, 0.0]])
    makes, breaks = contact_events(phi < CONTACT_THRESHOLD)
    np.testing.assert_array_equal(makes, [2, 1])
    np.testing.assert_array_equal(breaks, [1, 1])


def test_pair_labels_name_the_fingers(free_sphere: cq.System) -> None:
    assert pair_labels(free_sphere.pair_names) == ["index", "middle", "ring", "thumb", "table_0"]


def test_object_yaw_of_the_free_object_accumulates(free_sphere: cq.System) -> None:
    qs = np.tile(free_sphere.q0, (9, 1))
    for k in range(9):  # a full turn and a quarter, in steps of 0.25 pi
        qs[k, 3:7] = turned(free_sphere, free_sphere.q0, 0.25 * np.pi * k)
    np.testing.assert_allclose(object_yaw(free_sphere, qs), 0.25 * np.pi * np.arange(9), atol=1e-12)


@pytest.mark.parametrize("rate", [RATE, -RATE])
def test_short_rotation_in_the_cqdc_plant_goes_the_commanded_way(
        rotz_sphere: cq.System, rate: float) -> None:
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, rate))
    log = run_closed_loop(mpc, CQDCPlant(rotz_sphere), 30)
    yaw = object_yaw(rotz_sphere, log.q)
    assert np.sign(rate) * (yaw[-1] - yaw[0]) > 0.3  # 0.1 rad/s over 3 s
    assert np.all(np.isfinite(log.cost)) and log.q.shape == (31, rotz_sphere.nq)
    assert set(log.to_dict()) >= {"q", "u", "phi", "forces", "cost", "solve_time"}


# --- the closed-loop floors on the CQDC plant (200 MPC steps, 20 s of simulated time) -----------------------------------


def long_run(name: str, rate: float, steps: int = 200,
             **config: object) -> tuple[cq.System, ClosedLoopLog]:
    system = cq.load_system(name)
    mpc = ContactImplicitMPC(system, YawRate(system, rate), config=default_config(system, **config))
    log = run_closed_loop(mpc, CQDCPlant(system), steps)
    return system, log


@pytest.mark.slow
def test_rotz_sphere_rotates_with_finger_gaiting() -> None:
    system, log = long_run("rotz_sphere", RATE)
    yaw = object_yaw(system, log.q)
    assert (yaw[-1] - yaw[0]) / 20.0 >= 0.25
    makes, breaks = contact_events(log.phi < CONTACT_THRESHOLD)
    assert np.sum((makes >= 2) & (breaks >= 2)) >= 3


@pytest.mark.slow
def test_rotz_cuboid_rotates() -> None:
    system, log = long_run("rotz_cuboid", RATE)
    yaw = object_yaw(system, log.q)
    assert (yaw[-1] - yaw[0]) / 20.0 >= 0.3


@pytest.mark.slow
def test_rotz_valve_makes_a_full_turn() -> None:
    system, log = long_run("rotz_valve", RATE)
    yaw = object_yaw(system, log.q)
    assert yaw[-1] - yaw[0] >= 2 * np.pi


@pytest.mark.slow
def test_free_sphere_reaches_and_holds_a_goal_orientation() -> None:
    """A quarter turn on the model as the plant: reached within 0.1 rad in the first 2 s,
    then held within 0.2 rad, and within 0.02 rad over the last 5 s (what this run
    measures: docs/plan-plant.md, the saturated springs' section)."""
    system = cq.load_system("free_sphere")
    goal = GoalPose(system, system.q0[:3], turned(system, system.q0, np.pi / 2))
    log = run_closed_loop(ContactImplicitMPC(system, goal), CQDCPlant(system), 200)
    errors = np.array([goal.angle_to_goal(q) for q in log.q])
    reached = int(np.argmax(errors < 0.1))
    assert errors[reached] < 0.1 and reached <= 20
    assert errors[reached:].max() < 0.2
    assert errors[150:].mean() < 0.02


@pytest.mark.slow
def test_free_sphere_turns_under_the_hand() -> None:
    """The planner's reach on a hand without joint limits (the model's own): 270 degrees
    in 20 s with the sphere kept within 3 cm."""
    system, log = long_run("free_sphere", RATE, joint_limits=False)
    assert object_yaw(system, log.q)[-1] > 1.5 * np.pi
    horizontal = log.q[:, 1:3] - system.q0[1:3]  # up is -x: y and z are horizontal
    assert np.max(np.linalg.norm(horizontal, axis=1)) < 0.03


@pytest.mark.slow
def test_free_sphere_turns_under_a_hand_with_joint_limits() -> None:
    """The default keeps every command within the joint limits: the sphere still turns
    270 degrees in 20 s, but drifts beyond 3 cm (docs/plan-plant.md)."""
    system, log = long_run("free_sphere", RATE)
    assert object_yaw(system, log.q)[-1] > 1.5 * np.pi


def test_closed_loop_refuses_a_plant_with_another_step(rotz_sphere: cq.System) -> None:
    mpc = ContactImplicitMPC(rotz_sphere, YawRate(rotz_sphere, RATE))
    with pytest.raises(ValueError, match="h=mpc.config.h"):
        run_closed_loop(mpc, CQDCPlant(rotz_sphere, h=0.05), 1)


def test_mpc_nodes_follow_the_system_parameters() -> None:
    """system.friction set after the MPC is built reaches every node: the
    next step is the one of an MPC built at that friction."""
    system = cq.load_system("rotz_sphere")
    mpc = ContactImplicitMPC(system, YawRate(system, RATE))
    at_one = mpc.step(system.q0, 0.0)
    mpc.reset()
    system.friction = 0.3
    models = [*mpc.problem.runningModels, mpc.problem.terminalModel]
    assert all(model.friction == 0.3 for model in models)
    changed = mpc.step(system.q0, 0.0)
    other = cq.load_system("rotz_sphere")
    other.friction = 0.3
    expected = ContactImplicitMPC(other, YawRate(other, RATE)).step(other.q0, 0.0)
    np.testing.assert_allclose(changed.xs, expected.xs, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(changed.us, expected.us, rtol=1e-9, atol=1e-12)
    assert np.abs(changed.xs - at_one.xs).max() > 1e-6


def test_model_parameters_of_the_config_are_the_mpcs_not_the_plants() -> None:
    """MPCConfig.stiffness and friction set the model's (calibrated values); a plant
    built on the same system keeps the scene's friction."""
    from crocoddyl_cqdc.sim.bullet import PyBulletEnv
    from crocoddyl_cqdc.sim.settings import PyBulletSettings

    system = cq.load_system("rotz_sphere")
    mpc = ContactImplicitMPC(system, YawRate(system, RATE),
                             config=default_config(system, stiffness=50.0, friction=0.3))
    assert all(model.friction == 0.3 for model in mpc.problem.runningModels)
    np.testing.assert_array_equal(system.stiffness, np.full(system.nu, 50.0))
    with PyBulletEnv(system, PyBulletSettings()) as env:
        assert env.friction == system.spec.friction == 1.0


def test_touching_knots_close_the_relaxations_gap_and_leave_the_plan(free_sphere: cq.System) -> None:
    """With ``touch_references`` the plans (xs, us, the warm start) are those without it, bit
    for bit; the controllers' knots move each fingertip carrying 0.5 N or more onto the object:
    at the plan's knots those fingertips are millimetres off it (the relaxation's mu h |v_t|
    layer), at the moved knots a fifth of that or less."""
    touching = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE),
                                  config=default_config(free_sphere, touch_references=True))
    plain = ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE))
    plant, q = CQDCPlant(free_sphere), free_sphere.q0.copy()
    model = plant.model
    data = model.createData()
    raw, moved = [], []
    for k in range(6):
        plan, twin = touching.step(q, 0.1 * k), plain.step(q, 0.1 * k)
        np.testing.assert_array_equal(plan.xs, twin.xs)
        np.testing.assert_array_equal(plan.us, twin.us)
        knots = plan.interpolator.configurations(plan.times)
        for j in range(plan.us.shape[0]):
            carrying = [i for i in free_sphere.fingertip_pairs
                        if np.linalg.norm(plan.forces[j, i]) >= 0.5]
            for x, out in ((plan.xs[j + 1], raw), (knots[j + 1], moved)):
                model.calc(data, x, np.zeros(free_sphere.nu))
                out += [data.contacts[i].phi for i in carrying]
        q = plant.transition(q, plan.u0)
    raw, moved = np.abs(raw), np.abs(moved)
    assert raw.size > 20 and np.median(raw) > 2e-3
    assert np.median(moved) < 0.2 * np.median(raw)


def test_joint_limits_keep_every_command_within_the_hand(free_sphere: cq.System) -> None:
    """Without ``joint_limits`` the free sphere's plans command the index's and middle
    finger's abduction and the thumb's base beyond their limits (docs/plan-plant.md);
    with it (the default) the step taken never does. (Later nodes are bounded at the warm
    start's states, which the solver then moves: they may leave the limits.)"""
    hand = free_sphere.hand_q
    lower = free_sphere.model.lowerPositionLimit[hand]
    upper = free_sphere.model.upperPositionLimit[hand]

    def worst(config: MPCConfig) -> float:
        goal = GoalPose(free_sphere, free_sphere.q0[free_sphere.object_q[:3]],
                        turned(free_sphere, free_sphere.q0, np.pi / 2))
        mpc = ContactImplicitMPC(free_sphere, goal, config=config)
        plant = CQDCPlant(free_sphere)
        q, first = free_sphere.q0.copy(), 0.0
        for k in range(8):
            plan = mpc.step(q, 0.1 * k)
            command = q[hand] + plan.u0
            first = max(first, np.max(command - upper), np.max(lower - command))
            q = plant.transition(q, plan.u0)
        return first

    assert worst(default_config(free_sphere, joint_limits=False)) > 0.01
    assert worst(default_config(free_sphere)) <= 1e-12  # the default


def test_cqdc_plant_meets_the_plant_interface(rotz_sphere: cq.System) -> None:
    from crocoddyl_cqdc.sim import Observation, PlantInput

    plant = CQDCPlant(rotz_sphere)
    assert plant.input is PlantInput.DISPLACEMENT and plant.dt == pytest.approx(0.1)
    start = plant.reset(rotz_sphere.q0)
    assert isinstance(start, Observation) and start.t == 0.0 and not start.v.any()
    u = np.full(rotz_sphere.nu, 0.02)
    obs = plant.step(u)
    expected = CQDCPlant(rotz_sphere).transition(rotz_sphere.q0, u)
    np.testing.assert_array_equal(obs.q, expected)
    assert obs.t == pytest.approx(0.1)
    np.testing.assert_allclose(obs.v * 0.1, pin.difference(rotz_sphere.model, rotz_sphere.q0, expected))
    np.testing.assert_array_equal(obs.tactile, plant.forces[:4])
    assert plant.divergence() is None


def test_bad_mpc_config_names_the_field(free_sphere: cq.System) -> None:
    """A horizon of 0 crashed the process; negative or NaN weights and bounds ran."""
    for overrides, message in (({"horizon": 0}, "horizon must be an integer >= 1"),
                               ({"iterations": 0}, "iterations must be an integer >= 1"),
                               ({"h": float("nan")}, "h must be positive and finite"),
                               ({"kappa": -1.0}, "kappa must be positive and finite"),
                               ({"u_bound": float("nan")}, "u_bound must be None or positive"),
                               ({"object_weight": -1.0}, "object_weight must be >= 0"),
                               ({"object_weight": (1.0, 2.0)}, "object_weight must be a scalar or 6 weights"),
                               ({"object_terminal_weight": (np.nan,) * 6}, "object_terminal_weight"),
                               ({"control_weight": -0.1}, "control_weight must be >= 0"),
                               ({"reset_weight_late": -1.0}, "reset_weight_late must be >= 0"),
                               ({"iterations": "abc"}, "iterations must be an integer >= 1"),
                               ({"kappa": "abc"}, "kappa must be a number"),
                               ({"nthreads": 0}, "nthreads must be None or an integer >= 1"),
                               ({"solver": "FDDP"}, "solver must be one of BoxDDP, BoxFDDP"),
                               ({"joint_limits": "yes"}, "joint_limits must be True or False"),
                               ({"touch_references": 1}, "touch_references must be True or False"),
                               ({"environment_friction": "off"},
                                "environment_friction must be True or False"),
                               ({"stiffness": -1.0}, "stiffness must be None or positive"),
                               ({"friction": float("nan")}, "friction must be None or >= 0")):
        with pytest.raises(ValueError, match="MPCConfig." + message):
            ContactImplicitMPC(free_sphere, YawRate(free_sphere, RATE),
                               config=default_config(free_sphere, **overrides))

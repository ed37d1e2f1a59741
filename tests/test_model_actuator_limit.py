"""Torque-limited joint springs (`QuasiDynamicSystem.actuator_limit`): the step's joint
torques stay below the limit and balance the contact forces, its derivatives match finite
differences, no limit is the quadratic step bit for bit, and a real plan stays within it."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from conftest import make_model
from test_model_derivatives import check_random_points, random_point

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.planning.mpc import ContactImplicitMPC, MPCConfig, default_config
from crocoddyl_cqdc.planning.references import YawRate
from crocoddyl_cqdc.systems.allegro import TORQUE_LIMIT


def limited(name: str, limit: float = TORQUE_LIMIT) -> cq.System:
    """A system of its own (the session's fixtures stay unlimited)."""
    system = cq.load_system(name)
    system.actuator_limit = np.full(system.nu, limit)
    return system


@pytest.mark.parametrize("name", cq.SYSTEM_NAMES)
def test_joint_torques_stay_within_the_limit_and_balance_the_contacts(
        name: str, rng: np.random.Generator) -> None:
    """|tau_j| < limit where the unlimited springs exceed it many times over, and the contact
    forces' generalized force on the hand is -tau (on the object Q v + b, as unlimited)."""
    free, capped = cq.load_system(name), limited(name)
    models = make_model(free), make_model(capped)
    datas = [m.createData() for m in models]
    hand, obj = np.asarray(capped.hand_v), np.asarray(capped.object_v)
    largest_unlimited = 0.0
    for _ in range(30):
        q, u = random_point(capped, rng)
        u *= 4.0  # beyond the MPC's bound: pressing harder into the contacts
        for model, data in zip(models, datas):
            model.calc(data, q, u)
        unlimited, data = datas
        largest_unlimited = max(largest_unlimited, np.abs(unlimited.joint_torque).max())
        tau = data.joint_torque
        assert np.all(np.abs(tau) < TORQUE_LIMIT)
        # the spring's torque at the step's stretch r = u - dq: K r / sqrt(1 + (K r / tau)^2)
        z = capped.stiffness * (u - data.dq[hand]) / TORQUE_LIMIT
        np.testing.assert_allclose(tau, TORQUE_LIMIT * z / np.sqrt(1 + z * z), rtol=1e-12, atol=1e-15)
        generalized = sum(c.jacobian.T @ c.force for c in data.contacts if c.active)
        scale = 1e-7 * (1 + np.abs(generalized).max())
        np.testing.assert_allclose(generalized[hand], -tau, atol=scale)
        lhs = models[1].Q @ data.v + data.b
        np.testing.assert_allclose(lhs[obj], generalized[obj], atol=scale)
    assert largest_unlimited > 1.5 * TORQUE_LIMIT  # the limit was doing something


@pytest.mark.parametrize("name", cq.SYSTEM_NAMES)
def test_derivatives_of_the_saturated_step(name: str, rng: np.random.Generator) -> None:
    """Fx, Fu against central differences at points near contact where some spring is
    saturated (controls four times the MPC's bound: pressing into the contacts)."""
    system = limited(name)

    def saturated(data: cq.ActionDataCQDC) -> bool:
        return (min(c.phi for c in data.contacts) < 0.01
                and np.abs(data.joint_torque).max() > 0.5 * TORQUE_LIMIT)

    error_x, error_u = check_random_points(system, make_model(system), rng, 5, wanted=saturated,
                                           u_scale=4.0, tolerance_u=1e-6, tolerance_x=1e-4)
    print(f"\n{name} saturated: max relative error Fx {error_x:.2e}, Fu {error_u:.2e}")


def test_no_limit_is_the_quadratic_step(rng: np.random.Generator) -> None:
    """inf (the default, or set back) gives the unlimited step bit for bit; finite limits
    approach it as they grow."""
    plain, system = cq.load_system("free_sphere"), cq.load_system("free_sphere")
    assert not np.isfinite(system.actuator_limit).any()
    m0, m1 = make_model(plain), make_model(system)
    d0, d1 = m0.createData(), m1.createData()
    for _ in range(4):
        q, u = random_point(system, rng)
        m0.calc(d0, q, u)
        m0.calcDiff(d0, q, u)
        system.actuator_limit = np.full(system.nu, 0.7)
        m1.calc(d1, q, u)
        system.actuator_limit = np.full(system.nu, np.inf)
        m1.calc(d1, q, u)
        m1.calcDiff(d1, q, u)
        np.testing.assert_array_equal(d1.xnext, d0.xnext)
        np.testing.assert_array_equal(d1.Fu, d0.Fu)
        # the spring's torque differs from K r by a relative (K r / tau)^2 / 2: the steps
        # approach the unlimited one as tau^-2
        errors = []
        for limit in (1e2, 1e3, 1e4):
            system.actuator_limit = np.full(system.nu, limit)
            m1.calc(d1, q, u)
            errors.append(np.abs(d1.v - d0.v).max() / np.abs(d0.v).max())
        system.actuator_limit = np.full(system.nu, np.inf)
        assert errors[2] < 1e-4 and errors[1] < 1e-2 * errors[0] * 3 and errors[2] < 1e-2 * errors[1] * 3, errors


def test_a_pressing_finger_approaches_the_limit_from_below() -> None:
    """Pushing one fingertip further into a blocked object raises its joint torque
    monotonically towards the limit, never past it (the unlimited spring's grows as K u)."""
    system = limited("rotz_sphere")
    model = make_model(system)
    data = model.createData()
    q = system.q0.copy()
    torques = []
    for push in np.linspace(0.0, 0.2, 21):
        u = np.zeros(system.nu)
        u[9] = push  # presses the ring fingertip into the sphere at q0 (34 N m unlimited at 0.2)
        model.calc(data, q, u)
        torques.append(abs(data.joint_torque[9]))
    torques = np.array(torques)
    assert np.all(np.diff(torques) >= -1e-12) and torques.max() < TORQUE_LIMIT
    assert torques[-1] > 0.9 * TORQUE_LIMIT


def test_actuator_limit_is_checked() -> None:
    system = cq.load_system("rotz_sphere")
    for bad in (np.full(system.nu - 1, 0.7), np.full(system.nu, 0.0), np.full(system.nu, -1.0),
                np.full(system.nu, np.nan)):
        with pytest.raises(ValueError, match="actuator_limit"):
            system.actuator_limit = bad
    for bad in (0.0, -0.7, float("nan")):
        with pytest.raises(ValueError, match="actuator_limit"):
            MPCConfig(actuator_limit=bad).validate(system)


@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere"])
def test_a_real_plan_stays_within_the_limit(name: str) -> None:
    """Ten MPC steps of the closed loop on the model: every planned joint torque of every
    running node is within the hand's limit (without the limit the same plans ask several
    times as much)."""
    peaks = {}
    for limit in (float("inf"), TORQUE_LIMIT):
        system = cq.load_system(name)
        mpc = ContactImplicitMPC(system, YawRate(system, 0.5),
                                 config=replace(default_config(system), actuator_limit=limit))
        model = make_model(system)
        data = model.createData()
        q, peak = system.q0.copy(), 0.0
        for k in range(10):
            result = mpc.step(q, 0.1 * k)
            for node in mpc.solver.problem.runningDatas:
                peak = max(peak, np.abs(node.joint_torque).max())
            model.calc(data, q, result.us[0])  # the plant: the model, on the MPC's system
            q = data.xnext.copy()
        peaks[limit] = peak
    assert peaks[TORQUE_LIMIT] < TORQUE_LIMIT
    assert peaks[float("inf")] > 2 * TORQUE_LIMIT, peaks


def test_the_mpc_saturates_its_model_at_the_hands_limit_by_default() -> None:
    system = cq.load_system("rotz_sphere")
    ContactImplicitMPC(system, YawRate(system, 0.5))
    np.testing.assert_array_equal(system.actuator_limit, np.full(system.nu, TORQUE_LIMIT))
    ContactImplicitMPC(system, YawRate(system, 0.5), config=MPCConfig(actuator_limit=float("inf")))
    assert not np.isfinite(system.actuator_limit).any()


def test_secant_spring_curvature_keeps_the_solution_in_fewer_iterations(
        rng: np.random.Generator) -> None:
    """The early path stages' secant curvature (the default) ends at Newton's solution, with
    the same Hessian there (so the same derivatives), in fewer Newton iterations overall."""
    system = limited("free_sphere")
    model = make_model(system)
    data = model.createData()
    iterations = {True: 0, False: 0}
    for _ in range(20):
        q, u = random_point(system, rng)
        u *= 4.0
        results = {}
        for secant in (False, True):
            model.barrier_secant_springs = secant
            model.calc(data, q, u)
            model.calcDiff(data, q, u)
            iterations[secant] += data.iterations
            results[secant] = data.v.copy(), data.Fu.copy()
        np.testing.assert_allclose(results[True][0], results[False][0], rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(results[True][1], results[False][1], rtol=1e-6, atol=1e-9)
    assert model.barrier_secant_springs and iterations[True] < 0.85 * iterations[False], iterations

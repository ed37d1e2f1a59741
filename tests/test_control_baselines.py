"""Baselines produce the documented targets on a synthetic plan."""

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import (CONTROLLERS, ContactController, ContactFrameComputer, LowLevelController,
                                    make_controller)
from crocoddyl_cqdc.planning import synthetic_plan
from crocoddyl_cqdc.sim.plant import Observation

N = 4


@pytest.fixture(scope="module")
def setup():
    system = cq.load_system("rotz_sphere")
    rng = np.random.default_rng(0)
    xs = np.tile(system.q0, (N + 1, 1))
    xs[:, system.hand_q] += np.cumsum(0.01 * rng.standard_normal((N + 1, 16)), axis=0)
    xs[:, 0] = 0.08 * np.arange(N + 1)
    us = 0.03 * rng.standard_normal((N, 16))
    forces = rng.standard_normal((N, 4, 3))
    plan = synthetic_plan(system, xs, us, forces, t=0.0, h=0.1)
    obs = Observation(0.15, xs[1] + 0.001, np.zeros(system.nv), np.zeros((4, 3)))
    return system, plan, obs, xs, us, forces


def test_registry_and_protocol(setup):
    system = setup[0]
    for name in CONTROLLERS:
        ctrl = make_controller(name, system)
        assert isinstance(ctrl, LowLevelController)
        assert ctrl.dt == pytest.approx(0.01)
    assert isinstance(make_controller("contact", system), ContactController)
    with pytest.raises(ValueError, match="valid names: contact, open-loop"):
        make_controller("pid", system)


def test_open_loop_knots_tracks_the_interpolated_plan(setup):
    system, plan, obs, xs, us, _ = setup
    ctrl = make_controller("open-loop", system)
    ctrl.reset(obs)
    target = ctrl.update(obs, plan)
    ref = plan.interpolator(0.15)
    np.testing.assert_allclose(target.q_d, ref[0])
    np.testing.assert_allclose(target.qdot_d, ref[1])
    np.testing.assert_array_equal(target.tau_ff, 0.0)
    assert target.forces is None  # it asks for no force
    # at a knot, exactly the knot
    at_knot = ctrl.update(Observation(0.2, obs.q, obs.v, obs.tactile), plan)
    np.testing.assert_allclose(at_knot.q_d, xs[2, system.hand_q], atol=1e-12)


def test_open_loop_setpoint_holds_q_plus_u(setup):
    system, plan, obs, xs, us, _ = setup
    target = make_controller("open-loop-setpoint", system).update(obs, plan)
    np.testing.assert_allclose(target.q_d, xs[1, system.hand_q] + us[1])
    np.testing.assert_array_equal(target.qdot_d, 0.0)
    np.testing.assert_array_equal(target.tau_ff, 0.0)


def test_feedforward_baselines(setup):
    system, plan, obs, _, _, _ = setup
    frames = ContactFrameComputer(system).compute(obs.q)
    Fbar = plan.interpolator(0.15)[2][:4]
    tau_ff = sum(frames.J[i].T @ Fbar[i] for i in range(4))
    ref = plan.interpolator(0.15)
    t_torque = make_controller("ff-torque", system).update(obs, plan)
    np.testing.assert_allclose(t_torque.tau_ff, tau_ff, atol=1e-12)
    np.testing.assert_allclose(t_torque.q_d, ref[0])
    t_pos = make_controller("ff-pos", system).update(obs, plan)
    np.testing.assert_allclose(t_pos.q_d, ref[0] + tau_ff / 200.0, atol=1e-12)
    np.testing.assert_array_equal(t_pos.tau_ff, 0.0)
    np.testing.assert_allclose(t_pos.qdot_d, ref[1])
    for target in (t_torque, t_pos):  # both ask for the planned forces
        np.testing.assert_allclose(target.forces, Fbar, atol=1e-12)

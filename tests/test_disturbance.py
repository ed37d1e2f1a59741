"""The offset-free MPC: `ObjectWrenchObserver` and `MPCConfig.disturbance_gain`."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.planning import MPCConfig, ObjectWrenchObserver, default_config, held_plan
from crocoddyl_cqdc.recording import read_series
from crocoddyl_cqdc.sim import CQDCPlant


def test_the_estimate_is_the_force_a_free_object_needed(free_sphere: cq.System) -> None:
    """A sphere planned to stay, measured 2 mm along y and turned 0.01 rad about z after
    0.05 s: with gain 1 the force is m / h times the velocity error, the moment I / h times
    the angular one (world axes), and the bounds cap each part."""
    system = free_sphere
    plan = held_plan(system, system.q0)
    q = system.q0.copy()
    q[1] += 0.002
    rotation = pin.Quaternion(q[3:7]).toRotationMatrix()
    q[3:7] = pin.Quaternion(pin.exp3(np.array([0.0, 0.0, 0.01])) @ rotation).coeffs()
    observer = ObjectWrenchObserver(system, 0.1, 1.0, True, (10.0, 1.0))
    wrench = observer.update(plan, q, 0.05)
    mass, inertia = system.object_mass[0, 0], system.object_mass[3, 3]
    np.testing.assert_allclose(wrench[:3], [0.0, mass * 0.002 / (0.1 * 0.05), 0.0], atol=1e-12)
    np.testing.assert_allclose(wrench[3:], [0.0, 0.0, inertia * 0.01 / (0.1 * 0.05)], atol=1e-12)
    capped = ObjectWrenchObserver(system, 0.1, 1.0, False, (0.1, 1.0))
    wrench = capped.update(plan, q, 0.05)
    np.testing.assert_allclose(wrench, [0.0, 0.1, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert capped.update(None, q, 0.1) is capped.wrench  # no plan: unchanged
    capped.reset()
    np.testing.assert_array_equal(capped.wrench, np.zeros(6))


def test_the_estimate_converges_to_a_plants_hinge_torque() -> None:
    """The CQDC model as the plant, at the MPC's own kappa, with a resisting torque about the
    hinge that the MPC's model lacks: the estimate stays zero without it and reaches it
    with it, and the plans then predict where the plant turns the sphere, which the plans
    of an MPC that ignores it do not."""
    system = cq.load_system("rotz_sphere")  # its own: the MPC sets its model parameters
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, system.q0)
    axis = data.oMi[system.model.getJointId(system.spec.object_joint)].rotation[:, 2]
    torque = -0.006
    hinge = system.object_q[0]

    def run(disturbance: float, gain: float) -> tuple[float, np.ndarray]:
        """The mean |measured - planned| hinge angle a step after each of the last 50
        plans, and the final estimate."""
        plant = CQDCPlant(system, kappa=100.0)
        plant.model.object_wrench = np.concatenate([np.zeros(3), disturbance * axis])
        config = default_config(system, disturbance_gain=gain, disturbance_rotation=True)
        mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79), config=config)
        planned: list[float] = []
        log = cq.run_closed_loop(mpc, plant, 100,
                                 callback=lambda k, plan: planned.append(plan.xs[1, hinge]))
        error = np.abs(log.q[51:, hinge] - np.array(planned[50:]))
        wrench = mpc.disturbance.wrench if mpc.disturbance is not None else np.zeros(6)
        return float(error.mean()), wrench

    _, wrench = run(0.0, 2.0)
    np.testing.assert_allclose(wrench, np.zeros(6), atol=1e-9)
    error, wrench = run(torque, 2.0)
    assert wrench[3:] @ axis == pytest.approx(torque, rel=0.05)
    assert np.linalg.norm(wrench[:3]) == 0.0  # a hinge: the moment alone
    ignored, _ = run(torque, 0.0)
    assert error < 0.2 * ignored, (error, ignored)


def test_the_mpc_sets_the_estimate_on_its_models_and_reset_clears_it() -> None:
    rotz_sphere = cq.load_system("rotz_sphere")  # its own: the MPC sets its model parameters
    config = default_config(rotz_sphere, disturbance_gain=1.0, disturbance_rotation=True)
    mpc = cq.ContactImplicitMPC(rotz_sphere, cq.YawRate(rotz_sphere, 0.79), config=config)
    q = rotz_sphere.q0.copy()
    mpc.step(q, 0.0)
    q[rotz_sphere.object_q[0]] -= 0.05  # the plan turned it, the plant did not
    mpc.step(q, 0.05)
    wrench = mpc.disturbance.wrench
    assert np.linalg.norm(wrench) > 0.0
    for model in mpc.problem.runningModels:
        np.testing.assert_array_equal(model.object_wrench, wrench)
    mpc.reset()
    for model in mpc.problem.runningModels:
        np.testing.assert_array_equal(model.object_wrench, np.zeros(6))
    assert cq.ContactImplicitMPC(rotz_sphere, cq.YawRate(rotz_sphere, 0.79)).disturbance is None


@pytest.mark.parametrize(("field", "value"), [("disturbance_gain", -1.0),
                                              ("disturbance_gain", float("nan")),
                                              ("disturbance_rotation", 1),
                                              ("disturbance_limit", (1.0,)),
                                              ("disturbance_limit", (1.0, 0.0)),
                                              ("disturbance_limit", "big")])
def test_bad_disturbance_settings_name_the_field(rotz_sphere: cq.System, field: str,
                                                 value: object) -> None:
    with pytest.raises(ValueError, match=f"MPCConfig.{field}"):
        MPCConfig(**{field: value}).validate(rotz_sphere)


def test_each_plan_records_the_wrench_it_was_made_with(tmp_path) -> None:
    """plans.npy holds every plan's `MPCResult.object_wrench`: zero at the first replan
    (nothing to compare with yet), the observer's estimate after."""
    system = cq.load_system("rotz_cuboid")
    config = default_config(system, disturbance_gain=0.3, disturbance_rotation=True)
    execute(RunConfig(system="rotz_cuboid", duration=0.5, mpc=config), tmp_path)
    wrenches = read_series(tmp_path / "plans.npy")["object_wrench"]
    assert wrenches.shape == (10, 6)
    np.testing.assert_array_equal(wrenches[0], np.zeros(6))
    assert np.abs(wrenches[1:]).max() > 0.0

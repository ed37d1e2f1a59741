"""Integration: contact controller + stable PD keep a grasped sphere still in PyBullet on held references."""

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import ContactFrameComputer, JointPD, make_controller
from crocoddyl_cqdc.planning import held_plan

bullet = pytest.importorskip("crocoddyl_cqdc.sim.bullet")  # the module, not pybullet (a core dependency)


def run_held(name: str, squeeze: float, duration: float = 2.0):
    system = cq.load_system("rotz_sphere")
    env = bullet.PyBulletEnv(system)
    try:
        obs = env.reset(system.q0)
        normals = ContactFrameComputer(system).compute(system.q0).normal
        plan = held_plan(system, system.q0, forces=-squeeze * normals)
        ctrl = make_controller(name, system)
        pd = JointPD()
        ctrl.reset(obs)
        yaw0, yaws = obs.q[0], []
        steps = int(round(ctrl.dt / env.dt))
        for _ in range(int(round(duration / ctrl.dt))):
            target = ctrl.update(obs, plan)
            mass, gravity = env.hand_mass_matrix(), env.hand_gravity()
            for _ in range(steps):
                obs = env.step(pd.torque(obs.q[system.hand_q], obs.v[system.hand_v], target, obs.t,
                                         mass, gravity))
            yaws.append(obs.q[0] - yaw0)
        assert env.divergence() is None
        return np.array(yaws)
    finally:
        env.close()


@pytest.mark.parametrize("name", ["contact", "open-loop-knots"])
def test_held_references_keep_the_sphere_still(name):
    yaws = run_held(name, squeeze=0.0)
    assert np.abs(yaws).max() < 0.01

"""Integration: contact controller + stable PD keep a grasped sphere still in PyBullet on held references."""

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import ContactFrameComputer, JointPD, JointTarget, make_controller
from crocoddyl_cqdc.control.pd import PinocchioHandDynamics, TactileBlocking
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


def blocked_force_ratio(prediction: str, finger_index: int = 1, requested: float = 2.0,
                        duration: float = 0.5) -> float:
    """A fingertip pushed into the hinged sphere (which a radial push cannot turn):
    its measured normal force over the normal force of eq. 24's spring torque K (q_d - q)."""
    system = cq.load_system("rotz_sphere")
    frames = ContactFrameComputer(system)
    finger = frames.compute(system.q0)
    i = finger_index
    g = finger.J[i].T @ -finger.normal[i]  # joint direction that moves the tip into the sphere
    pd = JointPD(prediction=prediction)
    # the target: through the gap phi, then deep enough that its spring gives `requested`
    q_d = system.q0[system.hand_q] + (finger.phi[i] / (g @ g) + requested / pd.params.kp) * g
    target = JointTarget(0.0, q_d, np.zeros(16), np.zeros(16))
    dynamics = PinocchioHandDynamics(system)
    blocking = TactileBlocking(system, pd.params.contact_force, pd.params.contact_gap)
    with bullet.PyBulletEnv(system) as env:
        obs = env.reset(system.q0)
        for _ in range(int(round(duration / env.dt))):
            mass, gravity = dynamics(obs.q)
            blocking.update(obs.q)
            obs = env.step(pd.torque(obs.q[system.hand_q], obs.v[system.hand_v], target, obs.t,
                                     mass, gravity, blocking.rows(obs.tactile)))
        assert env.divergence() is None
        now = frames.compute(obs.q)
        g = now.J[i].T @ -now.normal[i]
        wanted = g @ (pd.params.kp * (q_d - obs.q[system.hand_q])) / (g @ g)
        measured = -now.normal[i] @ obs.tactile[i]
    return measured / wanted


def test_a_blocked_finger_receives_the_requested_torque():
    """With the tactile prediction (tactile forces and the hand's own model, what a robot has)
    a fingertip pressed on the object gets at least 90% of eq. 24's spring torque as contact
    force; the free prediction gives it a small fraction (the defect the option removes).
    The middle fingertip: pushed along their normals, the index's and the ring's distal links
    and the thumb's reach the sphere before their tips do at this posture."""
    assert 0.9 <= blocked_force_ratio("tactile") <= 1.2
    assert blocked_force_ratio("free") < 0.2

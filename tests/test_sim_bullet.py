"""The PyBullet plant: scene, ordering, tactile signs, force balance, determinism."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.sim.bullet import FINGERTIP_LINKS, PyBulletEnv, PyBulletSettings
from crocoddyl_cqdc.sim.plant import Observation, PlantInput
from crocoddyl_cqdc.systems.allegro import BODIES

SYSTEMS = ("rotz_sphere", "rotz_cuboid", "rotz_valve", "free_sphere")
OFF_AXIS = str(Path(__file__).resolve().parent / "data" / "off_axis_prism.toml")
"""A scene file: the hexagonal prism on a hinge 13 mm off its axis, its shape turned."""


@pytest.fixture(scope="module", params=SYSTEMS)
def system(request):
    return cq.load_system(request.param)


@pytest.fixture(scope="module")
def systems():
    return {name: cq.load_system(name) for name in ("rotz_sphere", "free_sphere")}


def implicit_pd(env: PyBulletEnv, obs: Observation, q_target: np.ndarray, kp: float = 5.0,
                kd: float = 0.05) -> np.ndarray:
    """Stable PD with gravity compensation: the PD acts on the next step's velocity.

    ``M (v+ - v) / dt = kp (q_d - q - dt v+) - kd v+`` solved for ``v+``.
    """
    s, dt = env.system, env.dt
    M = env.hand_mass_matrix()
    q, v = obs.q[s.hand_q], obs.v[s.hand_v]
    v_next = np.linalg.solve(M / dt + (kd + kp * dt) * np.eye(16), M @ v / dt + kp * (q_target - q))
    return env.hand_gravity() + kp * (q_target - q - dt * v_next) - kd * v_next


def pressing_posture(env: PyBulletEnv) -> np.ndarray:
    """The start posture with the fingers closed a bit further, into the sphere."""
    s = env.system
    q = s.q0[s.hand_q].copy()
    for joint in ("joint_1.0", "joint_5.0", "joint_9.0", "joint_13.0"):
        q[env.hand_joint_names.index(joint)] += 0.15
    return q


def test_plant_protocol(systems):
    with PyBulletEnv(systems["rotz_sphere"]) as env:
        assert env.input is PlantInput.TORQUE
        assert env.dt == PyBulletSettings().time_step == 1e-3
        obs = env.step(np.zeros(16))
        assert obs.t == pytest.approx(1e-3)
        assert obs.q.shape == (17,) and obs.v.shape == (17,) and obs.tactile.shape == (4, 3)
        assert env.divergence() is None


def test_fingertips_match_pinocchio_fk(system):
    """PyBullet's fingertip frames = Pinocchio's FK of the model, at random postures."""
    frames = [system.model.getFrameId(name) for name in FINGERTIP_LINKS]
    data = system.model.createData()
    rng = np.random.default_rng(1)
    with PyBulletEnv(system) as env:
        worst = 0.0
        for _ in range(5):
            q = system.q0.copy()
            lower = system.model.lowerPositionLimit[system.hand_q]
            upper = system.model.upperPositionLimit[system.hand_q]
            q[system.hand_q] = rng.uniform(lower, upper)
            env.reset(q)
            pin.framesForwardKinematics(system.model, data, q)
            expected = np.array([data.oMf[f].translation for f in frames])
            worst = max(worst, np.abs(env.fingertip_positions() - expected).max())
    assert worst < 2e-8


@pytest.mark.parametrize("moved", (False, True))
def test_fingertip_distances_match_the_model(system, moved):
    """Signed distances of the fingertip-object pairs, PyBullet vs Pinocchio/coal, at q0
    and with the object turned on its hinge (0.7 rad) or moved (free object): the
    object's frame, shape placement and hinge axis agree with the model's."""
    q = system.q0.copy()
    if moved and system.object_nq == 1:
        q[system.object_q] += 0.7
    elif moved:
        q[system.object_q[:3]] += np.array([0.004, -0.003, 0.002])
    data = system.model.createData()
    geometry_data = pin.GeometryData(system.scene.collision_model)
    pin.computeDistances(system.model, data, system.scene.collision_model, geometry_data, q)
    expected = np.array([r.min_distance for r in geometry_data.distanceResults[:4]])
    with PyBulletEnv(system) as env:
        env.reset(q)
        phi = env.fingertip_contacts(threshold=0.05).phi
    near = expected < 0.01  # the box's corners are rounded by Bullet's margin further away
    assert np.allclose(phi[near], expected[near], atol=1e-6)
    assert np.allclose(phi, expected, atol=5e-4)


def test_reset_observe_round_trip(system):
    rng = np.random.default_rng(2)
    q = system.q0.copy()
    lower = system.model.lowerPositionLimit[system.hand_q]
    upper = system.model.upperPositionLimit[system.hand_q]
    q[system.hand_q] = rng.uniform(lower, upper)
    if system.object_nq == 1:
        q[system.object_q] = 0.7
    else:
        q[system.object_q] = pin.SE3ToXYZQUAT(
            pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.08, 0.01, -0.03])))
    with PyBulletEnv(system) as env:
        obs = env.reset(q)
        assert obs.t == 0.0
        np.testing.assert_allclose(obs.q, q, atol=1e-12)
        np.testing.assert_array_equal(obs.v, 0.0)
        # The ordering is by name: the PyBullet joint of each system coordinate.
        for k, iq in enumerate(system.hand_q):
            joint = env._hand_joints[k]
            name = pb.getJointInfo(env.hand, joint, physicsClientId=env._client)[1].decode()
            assert system.model.idx_qs[system.model.getJointId(name)] == iq
            assert pb.getJointState(env.hand, joint, physicsClientId=env._client)[0] == q[iq]


def test_free_object_velocity_is_local():
    """v of a free object = Pinocchio's free-flyer twist in the body frame."""
    system = cq.load_system("free_sphere")
    with PyBulletEnv(system) as env:
        q = system.q0.copy()
        q[system.object_q] = pin.SE3ToXYZQUAT(
            pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.0, 0.0, -0.2])))
        env.reset(q)
        linear, angular = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -0.5])
        pb.resetBaseVelocity(env.object, linear.tolist(), angular.tolist(),
                             physicsClientId=env._client)
        v = env.observe().v[system.object_v]
        R = pin.XYZQUATToSE3(q[system.object_q]).rotation
        np.testing.assert_allclose(v, np.concatenate([R.T @ linear, R.T @ angular]), atol=1e-12)


def test_hinge_damping_is_the_models_quasi_dynamic_resistance():
    system = cq.load_system("rotz_cuboid")  # no contact at q0
    with PyBulletEnv(system) as env:
        assert env.hinge_damping == pytest.approx(0.01)
        pb.resetJointState(env.object, 0, 0.0, 1.0, physicsClientId=env._client)
        for _ in range(100):
            obs = env.step(env.hand_gravity())
        # Explicit damper, rate (1 - D dt / I)^n = exp(-D t / I) to 1e-3.
        assert obs.v[system.object_v][0] == pytest.approx(np.exp(-1.0), rel=1e-2)


def test_hand_holds_its_posture_and_torques_are_clamped(systems):
    system = systems["rotz_sphere"]
    cuboid = cq.load_system("rotz_cuboid")  # no contact: only the PD and gravity
    with PyBulletEnv(cuboid) as env:
        obs = env.reset(cuboid.q0)
        q_target = cuboid.q0[cuboid.hand_q]
        for _ in range(1000):
            obs = env.step(implicit_pd(env, obs, q_target, kp=50.0, kd=0.02))
        assert np.abs(obs.q[cuboid.hand_q] - q_target).max() < 1e-6
        assert np.abs(obs.v[cuboid.hand_v]).max() < 1e-5
    with PyBulletEnv(system) as env:
        env.reset(system.q0)
        env.step(np.full(16, 100.0))
        np.testing.assert_array_equal(env.last_torque, PyBulletSettings().torque_limit)
        # A clamped joint accelerates as under the limit torque, not under 100 N m.
        env.reset(system.q0)
        a = env.step(np.full(16, 100.0)).v
        env.reset(system.q0)
        b = env.step(np.full(16, PyBulletSettings().torque_limit)).v
        np.testing.assert_array_equal(a, b)


def test_gravity_compensation_is_exact():
    system = cq.load_system("rotz_cuboid")
    with PyBulletEnv(system) as env:
        for _ in range(200):
            obs = env.step(env.hand_gravity())
        assert np.abs(obs.q[system.hand_q] - system.q0[system.hand_q]).max() < 1e-9
        M = env.hand_mass_matrix()
        assert np.allclose(M, M.T) and np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize("name", ("rotz_sphere", "rotz_cuboid", "rotz_valve", OFF_AXIS),
                         ids=("rotz_sphere", "rotz_cuboid", "rotz_valve", "off_axis"))
def test_hinge_moment_of_the_contact_forces_balances_the_motion(name):
    """The signs of the reported forces, on each hinge object: pressed by the fingers
    and driven by a torque about its hinge, the object's angular momentum about the
    hinge changes by the impulse of the applied torque, of the hinge damping and of the
    moment of the contact forces (normal and friction) that `contacts` reports, step by
    step. The friction's part is checked to matter, so its sign is tested; the valve's
    shape is rotated in its frame (the case where PyBullet reported friction with the
    other sign when the rotation was the shape's collision frame), and the off-axis
    prism's centre of mass is 13 mm off its hinge (its collision frame off the link's
    origin: the other sign again unless the inertial frame is there too)."""
    system = cq.load_system(name)
    jid = system.object_joint_id
    axis = system.model.jointPlacements[jid].rotation[:, 2]
    centre = system.model.jointPlacements[jid].translation  # on the hinge
    inertia = float(system.object_mass[0, 0])  # about the hinge
    torque = 0.03
    with PyBulletEnv(system) as env:
        q_target = pressing_posture(env)
        obs = start = env.reset(system.q0)
        contact_impulse = friction_impulse = 0.0
        for _ in range(1000):
            env.apply_force("object", np.zeros(3), torque * axis)
            obs = env.step(implicit_pd(env, obs, q_target))
            contacts = env.contacts()
            contact_impulse += env.dt * sum(
                np.cross(c.position_on_object - centre, c.force) @ axis for c in contacts)
            friction_impulse += env.dt * sum(
                np.cross(c.position_on_object - centre, c.friction) @ axis for c in contacts)
            # Each body's moment in `body_contacts` is that of its own contacts.
            by_body = np.zeros(len(BODIES))
            slot = {link: k for k, link in enumerate(BODIES.values())}
            for c in contacts:
                if c.other == "hand":
                    arm = c.position_on_object - centre
                    by_body[slot[c.link]] += np.cross(arm, c.force) @ axis
            np.testing.assert_allclose(env.body_contacts().moment, by_body, atol=1e-12)
            _check_tactile_is_the_contact_report(env, contacts, obs.tactile, touching=False)
        angle = obs.q[system.object_q][0] - start.q[system.object_q][0]
        rate = obs.v[system.object_v][0]
        momentum_change = inertia * rate + env.hinge_damping * angle
        impulse = 1000 * env.dt * torque + contact_impulse
        # Friction takes 3-100% of the torque's impulse; a flipped sign is off by twice that.
        assert abs(friction_impulse) > 0.02 * 1000 * env.dt * torque
        assert impulse == pytest.approx(momentum_change, abs=0.05 * abs(friction_impulse))


def test_friction_on_an_off_axis_hinge_opposes_the_sliding():
    """The friction's direction on an object whose centre of mass is off its hinge: the
    prism, pressed by the fingers and driven by 0.1 N m about its hinge, slides under
    them; at every fingertip that slides (1 mm/s or more, its friction at the cone's
    limit) the friction on the object points along the fingertip's velocity relative to
    the object's surface (it opposes the object's slide under the finger). A flipped sign
    (a compound shape) gives the opposite direction."""
    system = cq.load_system(OFF_AXIS)
    axis = system.model.jointPlacements[system.object_joint_id].rotation[:, 2]
    alignments = []
    with PyBulletEnv(system) as env:
        q_target = pressing_posture(env)
        obs = env.reset(system.q0)
        for _ in range(1000):
            env.apply_force("object", np.zeros(3), 0.1 * axis)
            obs = env.step(implicit_pd(env, obs, q_target))
            friction = {link: np.zeros(3) for link in FINGERTIP_LINKS}
            normal = dict.fromkeys(FINGERTIP_LINKS, 0.0)
            for c in env.contacts():
                if c.link in friction:
                    friction[c.link] += c.friction
                    normal[c.link] += c.normal_force
            slip = env.fingertip_contacts().tangential_velocity  # finger minus object
            for link, velocity in zip(FINGERTIP_LINKS, slip, strict=True):
                force = friction[link]
                if (np.linalg.norm(velocity) > 1e-3 and np.linalg.norm(force) > 1e-3
                        and np.linalg.norm(force) > 0.95 * env.friction * normal[link]):
                    alignments.append(force @ velocity
                                      / (np.linalg.norm(force) * np.linalg.norm(velocity)))
    assert len(alignments) > 50
    assert min(alignments) > 0.8


def _check_tactile_is_the_contact_report(env, contacts, tactile, touching=True):
    per_link = {name: np.zeros(3) for name in FINGERTIP_LINKS}
    for c in contacts:
        if c.link in per_link:
            per_link[c.link] += c.force
    np.testing.assert_allclose(tactile, np.array([per_link[n] for n in FINGERTIP_LINKS]),
                               atol=1e-12)
    if touching:
        assert np.abs(tactile).sum() > 0.5  # at least one fingertip pushes


def test_free_sphere_contact_forces_balance_weight_and_push(systems):
    """A free sphere on the table, pressed by the fingers and pushed sideways by 1 N:
    at rest, all its contact forces (fingers, links, table; normal and friction)
    balance its weight and the push."""
    system = systems["free_sphere"]
    push = np.array([0.0, 1.0, 0.0])
    mass = system.model.inertias[system.object_joint_id].mass
    weight = mass * np.asarray(system.model.gravity.linear)
    with PyBulletEnv(system) as env:
        q_target = pressing_posture(env)
        obs = env.reset(system.q0)
        for _ in range(1500):
            env.apply_force("object", push)
            obs = env.step(implicit_pd(env, obs, q_target))
        assert np.abs(obs.v[system.object_v]).max() < 1e-3
        contacts = env.contacts()
        total = sum(c.force for c in contacts)
        np.testing.assert_allclose(total, -(weight + push), atol=0.02 * np.linalg.norm(weight))
        table = [c for c in contacts if c.other == "table"]
        assert table and sum(np.linalg.norm(c.friction) for c in table) > 0.5
        assert sum(np.linalg.norm(c.friction) for c in contacts if c.other == "hand") > 0.5
        _check_tactile_is_the_contact_report(env, contacts, obs.tactile)
        for c in contacts:  # inside the friction cone (mu = 1), normal pushes
            assert c.normal_force >= 0
            assert np.linalg.norm(c.friction) <= env.friction * c.normal_force + 1e-6


def test_fingertip_contact_velocity(systems):
    system = systems["rotz_sphere"]
    with PyBulletEnv(system) as env:
        env.reset(system.q0)
        pb.resetJointState(env.object, 0, 0.0, 2.0, physicsClientId=env._client)
        contacts = env.fingertip_contacts()
        assert np.all(np.isfinite(contacts.phi))
        # The hand at rest, the sphere turning: the relative velocity at each
        # fingertip is -(w x r) on the sphere, tangential for a sphere.
        axis = system.model.jointPlacements[system.object_joint_id].rotation[:, 2]
        centre = system.model.jointPlacements[system.object_joint_id].translation
        expected = -np.cross(2.0 * axis, contacts.point_on_object - centre)
        np.testing.assert_allclose(contacts.velocity, expected, atol=1e-9)
        np.testing.assert_allclose(contacts.tangential_velocity, expected, atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(contacts.normal, axis=1), 1.0, atol=1e-9)


def _run(env, system, steps):
    obs = env.reset(system.q0)
    q_target = pressing_posture(env)
    out = []
    for k in range(steps):
        if k == 100:
            env.apply_force("ring", np.array([0.0, -0.5, 0.0]))
        obs = env.step(implicit_pd(env, obs, q_target))
        out.append(np.concatenate([obs.q, obs.v, obs.tactile.ravel()]))
    return np.array(out)


def test_same_seed_same_run(systems):
    system = systems["rotz_sphere"]
    settings = PyBulletSettings(tactile_noise=0.05)
    with PyBulletEnv(system, settings, seed=3) as a, PyBulletEnv(system, settings, seed=3) as b:
        first = _run(a, system, 500)
        np.testing.assert_array_equal(first, _run(b, system, 500))
        np.testing.assert_array_equal(first, _run(a, system, 500))  # after a reset
    with PyBulletEnv(system, settings, seed=4) as c:
        assert not np.array_equal(first, _run(c, system, 500))


def test_divergence_reports(systems):
    system = systems["free_sphere"]
    with PyBulletEnv(system) as env:
        assert env.divergence() is None
        for _ in range(200):  # flung along the table, past the wrist
            env.apply_force("object", np.array([0.0, 0.0, -100.0]))
            env.step(np.zeros(16))
        assert "object" in env.divergence()
        q = system.q0.copy()
        q[system.hand_q[0]] = np.nan
        env.reset(q)
        assert "non-finite" in env.divergence()
        q = system.q0.copy()
        q[system.hand_q[3]] = 3.0
        env.reset(q)
        assert "joint_3.0" in env.divergence()


def test_apply_force_on_a_finger():
    system = cq.load_system("rotz_cuboid")  # no contact at q0
    with PyBulletEnv(system) as env:
        env.reset(system.q0)
        env.apply_force("ring", np.array([0.0, 0.0, 1.0]))
        moved = env.step(env.hand_gravity()).v[system.hand_v]
        names = env.hand_joint_names
        ring = [names.index(f"joint_{j}.0") for j in (8, 9, 10, 11)]
        others = [k for k in range(16) if k not in ring]
        assert np.abs(moved[ring]).max() > 1e-3
        np.testing.assert_allclose(moved[others], 0.0, atol=1e-9)
        with pytest.raises(ValueError):
            env.apply_force("pinky", np.zeros(3))


@pytest.mark.slow
def test_ten_seconds_faster_than_real_time(systems):
    system = systems["rotz_sphere"]
    with PyBulletEnv(system) as env:
        obs = env.reset(system.q0)
        q_target = pressing_posture(env)
        start = time.perf_counter()
        for _ in range(10_000):
            obs = env.step(implicit_pd(env, obs, q_target))
        elapsed = time.perf_counter() - start
        assert env.divergence() is None
    assert elapsed < 10.0


def test_blocked_directions_are_the_fingertips_separating_directions(systems):
    """A fingertip pressed on the held sphere gives one row g with g' qdot the rate at which it
    leaves the surface: equal to the model's J' n there, and the contact-aware PD presses
    that fingertip several times harder than the free-motion prediction."""
    from crocoddyl_cqdc.control import ContactFrameComputer, JointPD, JointTarget

    system = systems["rotz_sphere"]
    frames = ContactFrameComputer(system)
    forces = {}
    for prediction in ("free", "contact"):
        with PyBulletEnv(system, PyBulletSettings(hinge_damping=1e3)) as env:
            obs = env.reset(system.q0)
            frame = frames.compute(obs.q)
            g = frame.J[1].T @ frame.normal[1]  # the middle fingertip, 0-2 mm off the sphere
            target = JointTarget(0.0, obs.q[system.hand_q] - 0.02 * g / np.linalg.norm(g),
                                 np.zeros(16), np.zeros(16))
            pd = JointPD(prediction=prediction)
            rows = np.zeros((0, 16))
            for _ in range(300):
                rows = env.blocked_directions(obs.q)
                tau = pd.torque(obs.q[system.hand_q], obs.v[system.hand_v], target, obs.t,
                                env.hand_mass_matrix(), env.hand_gravity(), rows)
                obs = env.step(tau)
            forces[prediction] = np.linalg.norm(obs.tactile[1])
            if prediction == "contact":
                assert rows.shape[1] == 16 and len(rows) >= 1
                frame = frames.compute(obs.q)
                model_row = frame.J[1].T @ frame.normal[1]
                match = max(rows, key=lambda row: abs(row @ model_row))
                np.testing.assert_allclose(match, model_row, atol=2e-3 * np.linalg.norm(model_row))
    assert forces["free"] > 0.5
    assert forces["contact"] > 4.0 * forces["free"]


def test_object_that_would_need_a_compound_shape_is_refused():
    """An object geometry away from the object's centre of mass would be a compound shape
    in PyBullet, whose friction is reported with the other sign: refused, not mis-sensed."""
    system = cq.load_system("rotz_sphere")
    collision = system.scene.collision_model
    geometry = collision.geometryObjects[collision.getGeometryId(system.scene.object_geometry)]
    geometry.placement = pin.SE3(np.eye(3), np.array([0.01, 0.0, 0.0]))
    with pytest.raises(NotImplementedError, match="compound shape"):
        PyBulletEnv(system)


@pytest.mark.parametrize("compound_box", (False, True))
def test_pybullet_reports_friction_on_the_first_body_of_the_manifold(compound_box):
    """The PyBullet fact behind `_friction_sign`: a ball rolls on a fixed box, pushed
    sideways, so the friction on the ball opposes the push. The reported friction acts on
    the body created first (the ball here), unless the other has a compound shape (a
    collision frame), which then comes first."""
    c = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -9.81, physicsClientId=c)
        pb.setTimeStep(1e-3, physicsClientId=c)
        ball_shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.05, physicsClientId=c)
        ball = pb.createMultiBody(0.1, ball_shape, -1, [0, 0, 0.0999], physicsClientId=c)
        frame = {"collisionFrameOrientation": pb.getQuaternionFromEuler([1e-3, 0, 0])}
        box_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.2, 0.2, 0.05],
                                            physicsClientId=c, **(frame if compound_box else {}))
        box = pb.createMultiBody(0.0, box_shape, -1, [0, 0, 0], physicsClientId=c)
        for _ in range(200):
            position = pb.getBasePositionAndOrientation(ball, physicsClientId=c)[0]
            pb.applyExternalForce(ball, -1, [0.05, 0, 0], position, pb.WORLD_FRAME,
                                  physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        for first, second in ((box, ball), (ball, box)):  # the query order does not matter
            (point,) = pb.getContactPoints(first, second, physicsClientId=c)
            friction = point[10] * np.asarray(point[11]) + point[12] * np.asarray(point[13])
            on_ball = -friction if compound_box else friction
            assert on_ball[0] < -1e-3  # opposes the push
    finally:
        pb.disconnect(c)

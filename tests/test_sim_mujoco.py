"""The MuJoCo plant: scene, ordering, tactile signs, force balance, the closed loop, seeds."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")  # an optional extra: absent, these tests skip

import crocoddyl_cqdc as cq  # noqa: E402
from crocoddyl_cqdc.cli.command import main  # noqa: E402
from crocoddyl_cqdc.control import ContactFrameComputer, JointPD, make_controller  # noqa: E402
from crocoddyl_cqdc.experiments import RunConfig, execute  # noqa: E402
from crocoddyl_cqdc.experiments.run import RUN_MUJOCO, config_from_dict  # noqa: E402
from crocoddyl_cqdc.planning import held_plan  # noqa: E402
from crocoddyl_cqdc.sim import engines  # noqa: E402
from crocoddyl_cqdc.sim.mujoco_env import MuJoCoEnv  # noqa: E402
from crocoddyl_cqdc.sim.plant import Observation, PlantInput, TorquePlant  # noqa: E402
from crocoddyl_cqdc.sim.settings import MuJoCoSettings  # noqa: E402
from crocoddyl_cqdc.systems.allegro import FINGERTIP_FRAMES  # noqa: E402

SYSTEMS = ("rotz_sphere", "rotz_cuboid", "rotz_valve", "free_sphere")
OFF_AXIS = Path(__file__).resolve().parent / "data" / "off_axis_prism.toml"
WALL_CLOCK_KEYS = {"wall_s", "realtime_factor", "timing", "mpc_solve_ms"}


@pytest.fixture(scope="module", params=SYSTEMS)
def system(request):
    return cq.load_system(request.param)


@pytest.fixture(scope="module")
def systems():
    return {name: cq.load_system(name) for name in ("rotz_sphere", "rotz_cuboid", "free_sphere")}


def implicit_pd(env: MuJoCoEnv, obs: Observation, q_target: np.ndarray, kp: float = 5.0,
                kd: float = 0.05) -> np.ndarray:
    """Stable PD with gravity compensation (as in test_sim_bullet)."""
    s, dt = env.system, env.dt
    M = env.hand_mass_matrix()
    q, v = obs.q[s.hand_q], obs.v[s.hand_v]
    v_next = np.linalg.solve(M / dt + (kd + kp * dt) * np.eye(16), M @ v / dt + kp * (q_target - q))
    return env.hand_gravity() + kp * (q_target - q - dt * v_next) - kd * v_next


def pressing_posture(env: MuJoCoEnv) -> np.ndarray:
    """The start posture with the fingers closed a bit further, into the sphere."""
    s = env.system
    q = s.q0[s.hand_q].copy()
    for joint in ("joint_1.0", "joint_5.0", "joint_9.0", "joint_13.0"):
        q[env.hand_joint_names.index(joint)] += 0.15
    return q


def random_posture(system, rng: np.random.Generator) -> np.ndarray:
    q = system.q0.copy()
    q[system.hand_q] = rng.uniform(system.model.lowerPositionLimit[system.hand_q],
                                   system.model.upperPositionLimit[system.hand_q])
    return q


def test_plant_protocol(systems):
    with MuJoCoEnv(systems["rotz_sphere"]) as env:
        assert isinstance(env, TorquePlant) and env.input is PlantInput.TORQUE
        assert env.dt == MuJoCoSettings().time_step == env.model.opt.timestep == 1e-3
        obs = env.step(np.zeros(16))
        assert obs.t == pytest.approx(1e-3)
        assert obs.q.shape == (17,) and obs.v.shape == (17,) and obs.tactile.shape == (4, 3)
        assert env.divergence() is None


def test_fingertips_match_pinocchio_fk(system):
    """MuJoCo's fingertip bodies = Pinocchio's FK of the model, at random postures, also
    after a step (the kinematics are those of the new state)."""
    frames = [system.model.getFrameId(name) for name in FINGERTIP_FRAMES]
    data = system.model.createData()
    rng = np.random.default_rng(1)
    worst = 0.0

    def error(q: np.ndarray) -> float:
        pin.framesForwardKinematics(system.model, data, q)
        expected = np.array([data.oMf[f].translation for f in frames])
        return float(np.abs(env.fingertip_positions() - expected).max())

    with MuJoCoEnv(system) as env:
        for _ in range(5):
            worst = max(worst, error(env.reset(random_posture(system, rng)).q))
            worst = max(worst, error(env.step(np.zeros(16)).q))
    assert worst < 1e-6


@pytest.mark.parametrize("moved", (False, True))
def test_fingertip_distances_match_the_model(system, moved):
    """Signed distances of the fingertip-object pairs, MuJoCo vs Pinocchio/coal, at q0 and
    with the object turned on its hinge or moved: the object's frame, shape placement and
    hinge axis agree with the model's."""
    q = system.q0.copy()
    if moved and system.object_nq == 1:
        q[system.object_q] += 0.7
    elif moved:
        q[system.object_q[:3]] += np.array([0.004, -0.003, 0.002])
    data = system.model.createData()
    geometry_data = pin.GeometryData(system.scene.collision_model)
    pin.computeDistances(system.model, data, system.scene.collision_model, geometry_data, q)
    expected = np.array([r.min_distance for r in geometry_data.distanceResults[:4]])
    with MuJoCoEnv(system) as env:
        env.reset(q)
        contacts = env.fingertip_contacts(threshold=0.05)
    np.testing.assert_allclose(contacts.phi, expected, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(contacts.normal, axis=1), 1.0, atol=1e-12)


def test_reset_observe_round_trip(system):
    """The joints are mapped by name, the free object's quaternion from xyzw to wxyz."""
    q = random_posture(system, np.random.default_rng(2))
    if system.object_nq == 1:
        q[system.object_q] = 0.7
    else:
        q[system.object_q] = pin.SE3ToXYZQUAT(
            pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.08, 0.01, -0.03])))
    with MuJoCoEnv(system) as env:
        obs = env.reset(q)
        assert obs.t == 0.0
        np.testing.assert_allclose(obs.q, q, atol=1e-12)
        np.testing.assert_array_equal(obs.v, 0.0)
        for k, iq in enumerate(system.hand_q):
            name = env.hand_joint_names[k]
            assert system.model.idx_qs[system.model.getJointId(name)] == iq
            assert env.data.qpos[env.model.joint(name).qposadr[0]] == q[iq]
        if system.free_object:
            adr = env.model.joint(system.scene.object_joint).qposadr[0]
            x, y, z, w = q[system.object_q[3:]]
            np.testing.assert_allclose(env.data.qpos[adr + 3:adr + 7], [w, x, y, z], atol=1e-12)


def test_free_object_velocity_is_local(systems):
    """v of a free object = Pinocchio's free-flyer twist in the body frame, from MuJoCo's
    qvel (world-frame linear velocity, local angular velocity)."""
    system = systems["free_sphere"]
    with MuJoCoEnv(system) as env:
        q = system.q0.copy()
        q[system.object_q] = pin.SE3ToXYZQUAT(
            pin.SE3(pin.rpy.rpyToMatrix(0.3, -0.2, 0.5), np.array([0.0, 0.0, -0.2])))
        env.reset(q)
        linear, angular_local = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -0.5])
        dof = env.model.joint(system.scene.object_joint).dofadr[0]
        env.data.qvel[dof:dof + 6] = np.concatenate([linear, angular_local])
        v = env.observe().v[system.object_v]
        R = pin.XYZQUATToSE3(q[system.object_q]).rotation
        np.testing.assert_allclose(v, np.concatenate([R.T @ linear, angular_local]), atol=1e-12)
        # The same twist as Pinocchio's: the body frame's world velocity from v.
        data = system.model.createData()
        velocity = np.zeros(system.nv)
        velocity[system.object_v] = v
        pin.forwardKinematics(system.model, data, q, velocity)
        frame = pin.getVelocity(system.model, data, system.object_joint_id,
                                pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(frame.linear, linear, atol=1e-12)
        np.testing.assert_allclose(frame.angular, R @ angular_local, atol=1e-12)


def test_hinge_damping_is_the_models_quasi_dynamic_resistance(systems):
    system = systems["rotz_cuboid"]  # no contact at q0
    with MuJoCoEnv(system) as env:
        dof = env.model.joint(system.scene.object_joint).dofadr[0]
        assert env.model.dof_damping[dof] == pytest.approx(0.01)
        env.data.qvel[dof] = 1.0
        for _ in range(100):
            obs = env.step(env.hand_gravity())
        # A damper D on inertia I: the rate decays as exp(-D t / I).
        assert obs.v[system.object_v][0] == pytest.approx(np.exp(-1.0), rel=1e-2)


def test_no_contact_is_left_unregularized(systems):
    """Every body's translational inverse weight is positive: MuJoCo's softening of a contact
    between the hinged sphere and a proximal link (both with 0 at their centres) was none,
    and its force jumped to 2e4 N (`mujoco_scene.compile_scene`)."""
    with MuJoCoEnv(systems["rotz_sphere"]) as env:
        moving = env.model.body_weldid != 0  # the world and the palm, welded to it, never move
        assert moving.sum() == 21
        assert np.all(env.model.body_invweight0[moving, 0] > 0.1)


def test_free_object_damping_is_pybullets_linear_term(systems):
    system = systems["free_sphere"]
    with MuJoCoEnv(system) as env:
        dof = env.model.joint(system.scene.object_joint).dofadr[0]
        mass = system.model.inertias[system.object_joint_id].mass
        np.testing.assert_allclose(env.model.dof_damping[dof:dof + 3], 10.0 * mass)
        np.testing.assert_allclose(env.model.dof_damping[dof + 3:dof + 6], 10.0 * 1e-3)


def test_gravity_compensation_is_exact_and_torques_are_clamped(systems):
    system = systems["rotz_cuboid"]
    with MuJoCoEnv(system) as env:
        for _ in range(200):
            obs = env.step(env.hand_gravity())
        assert np.abs(obs.q[system.hand_q] - system.q0[system.hand_q]).max() < 1e-9
        M = env.hand_mass_matrix()
        assert np.allclose(M, M.T) and np.linalg.eigvalsh(M).min() > 0
        # The hand's inertia at the hand's dofs is MuJoCo's own: a torque tau on the hand at
        # rest, gravity held, accelerates it by M^-1 tau in one step.
        env.reset(system.q0)
        tau = np.full(16, 0.01)
        v = env.step(env.hand_gravity() + tau).v[system.hand_v]
        np.testing.assert_allclose(v, env.dt * np.linalg.solve(M, tau), rtol=1e-3, atol=1e-9)
        env.reset(system.q0)
        env.step(np.full(16, 100.0))
        np.testing.assert_array_equal(env.last_torque, MuJoCoSettings().torque_limit)
        np.testing.assert_array_equal(env.data.actuator_force[env._motors], env.last_torque)


def _mujoco_contact_wrenches(env: MuJoCoEnv) -> np.ndarray:
    """MuJoCo's own per-body contact forces (``cfrc_ext``, world frame, force part)."""
    mujoco.mj_rnePostConstraint(env.model, env.data)
    return env.data.cfrc_ext[:, 3:].copy()


def test_static_grasp_balances_the_free_spheres_weight(systems):
    """A free sphere on the table, pressed by the fingers and pushed sideways by 1 N: at
    rest, its contact forces (fingers, links, table; normal and friction) balance its weight
    and the push; the tactile forces are MuJoCo's own per-body contact report."""
    system = systems["free_sphere"]
    push = np.array([0.0, 1.0, 0.0])
    mass = system.model.inertias[system.object_joint_id].mass
    weight = mass * np.asarray(system.model.gravity.linear)
    with MuJoCoEnv(system) as env:
        q_target = pressing_posture(env)
        obs = env.reset(system.q0)
        for _ in range(1500):
            env.apply_force("object", push)
            obs = env.step(implicit_pd(env, obs, q_target))
        assert np.abs(obs.v[system.object_v]).max() < 1e-2
        contacts = env.contact_forces()
        total = sum(force for _, _, force in contacts)
        np.testing.assert_allclose(total, -(weight + push), atol=0.02 * np.linalg.norm(weight))
        table = [force for name, _, force in contacts if name == "table_0"]
        assert table and sum(f @ system.up for f in table) > 0.5 * mass * 9.81
        hand = [force for name, _, force in contacts if name != "table_0"]
        assert len(hand) >= 2
        # MuJoCo's per-body report: the fingertips' forces on the sphere are minus the
        # contact forces on the fingertip bodies, the sphere's the sum of all.
        wrenches = _mujoco_contact_wrenches(env)
        tips = [env.model.body(name).id for name in FINGERTIP_FRAMES]
        np.testing.assert_allclose(env.tactile(), -wrenches[tips], atol=1e-9)
        np.testing.assert_allclose(wrenches[env._object_body], total, atol=1e-9)
        near = env.body_contacts()
        assert near.near.sum() >= len({name for name, _, _ in contacts if name != "table_0"})


def test_tactile_signs_on_a_hinge(systems):
    """Pressed by the fingers and driven by a torque about its hinge, the sphere's angular
    momentum changes by the impulse of the applied torque, of the hinge damping and of
    the moment of the contact forces the plant reports, step by step."""
    system = systems["rotz_sphere"]
    jid = system.object_joint_id
    axis = system.model.jointPlacements[jid].rotation[:, 2]
    centre = system.model.jointPlacements[jid].translation
    inertia = float(system.model.inertias[jid].inertia[2, 2])
    torque = 0.03
    with MuJoCoEnv(system) as env:
        q_target = pressing_posture(env)
        obs = start = env.reset(system.q0)
        impulse, touching = 0.0, 0
        for _ in range(1000):
            env.apply_force("object", np.zeros(3), torque * axis)
            obs = env.step(implicit_pd(env, obs, q_target))
            contacts = env.contact_forces()
            impulse += env.dt * sum(np.cross(p - centre, f) @ axis for _, p, f in contacts)
            # Each body's moment in `body_contacts` is its share of the hand's (no table here).
            assert env.body_contacts().moment.sum() == pytest.approx(
                sum(np.cross(p - centre, f) @ axis for _, p, f in contacts), abs=1e-12)
            touching += np.abs(obs.tactile).sum() > 0.5
            tips = [env.model.body(name).id for name in FINGERTIP_FRAMES]
            np.testing.assert_allclose(obs.tactile, -_mujoco_contact_wrenches(env)[tips],
                                       atol=1e-9)
        angle = obs.q[system.object_q][0] - start.q[system.object_q][0]
        rate = obs.v[system.object_v][0]
        damping = env.model.dof_damping[env.model.joint(system.scene.object_joint).dofadr[0]]
        momentum_change = inertia * rate + damping * angle
        assert touching > 500
        assert abs(impulse) > 0.1 * 1000 * env.dt * torque  # the contacts resist, and count
        assert 1000 * env.dt * torque + impulse == pytest.approx(momentum_change, abs=2e-3)


def run_held(system, name: str, duration: float = 2.0) -> np.ndarray:
    """The yaw of the grasped sphere under held references, per controller tick."""
    with MuJoCoEnv(system) as env:
        obs = env.reset(system.q0)
        normals = ContactFrameComputer(system).compute(system.q0).normal
        plan = held_plan(system, system.q0, forces=0.0 * normals)
        ctrl = make_controller(name, system)
        pd = JointPD()
        ctrl.reset(obs)
        yaw0, yaws = obs.q[0], []
        steps = int(round(ctrl.dt / env.dt))
        for _ in range(int(round(duration / ctrl.dt))):
            target = ctrl.update(obs, plan)
            mass, gravity = env.hand_mass_matrix(), env.hand_gravity()
            for _ in range(steps):
                obs = env.step(pd.torque(obs.q[system.hand_q], obs.v[system.hand_v], target,
                                         obs.t, mass, gravity))
            yaws.append(obs.q[0] - yaw0)
        assert env.divergence() is None
    return np.array(yaws)


@pytest.mark.parametrize("name", ["contact", "open-loop-knots"])
def test_held_references_keep_the_sphere_still(systems, name):
    yaws = run_held(systems["rotz_sphere"], name)
    assert np.abs(yaws).max() < 0.01


def test_two_seconds_turn_the_sphere_in_the_commanded_direction(tmp_path):
    """The closed loop (MPC, contact controller, PD) on MuJoCo; the same seed twice gives the
    same metrics.json, another seed another. The force agreement's threshold is 3 sigma of
    the MuJoCo plant's tactile noise (not PyBullet's)."""
    noise = 0.08
    config = RunConfig(plant="mujoco", duration=2.0, seed=3, controller="contact",
                       mujoco=replace(RUN_MUJOCO, tactile_noise=noise))
    first = execute(config, tmp_path / "a")
    assert first["status"] == "ok", first["reason"]
    assert first["rotation_rad"] > 0.1  # the commanded rate is positive
    second = execute(config, tmp_path / "b")
    strip = lambda m: {k: v for k, v in m.items() if k not in WALL_CLOCK_KEYS}  # noqa: E731
    on_disk = [json.loads((tmp_path / run / "metrics.json").read_text()) for run in "ab"]
    assert json.dumps(strip(on_disk[0]), sort_keys=True) == json.dumps(strip(on_disk[1]),
                                                                       sort_keys=True)
    assert strip(first) == strip(second)
    assert config_from_dict(on_disk[0]["config"]) == config  # solref and solimp as tuples
    assert first["agreement"]["force"]["contact_threshold_n"] == pytest.approx(3 * noise)
    other = execute(replace(config, seed=4, duration=0.5))
    assert strip(other) != strip(execute(replace(config, duration=0.5)))


def test_a_torque_limit_reaches_every_torque_plant():
    limited = RunConfig(plant="mujoco").with_torque_limit(0.5)
    assert limited.mujoco.torque_limit == limited.bullet.torque_limit == 0.5
    assert limited.plant_settings() is limited.mujoco
    assert limited.contact_params().torque_limit == 0.5


def test_same_seed_same_steps(systems):
    system = systems["rotz_sphere"]
    settings = MuJoCoSettings(tactile_noise=0.05)

    def run(env: MuJoCoEnv) -> np.ndarray:
        obs = env.reset(system.q0)
        q_target, rows = pressing_posture(env), []
        for k in range(300):
            if k == 100:
                env.apply_force("ring", np.array([0.0, -0.5, 0.0]))
            obs = env.step(implicit_pd(env, obs, q_target))
            rows.append(np.concatenate([obs.q, obs.v, obs.tactile.ravel()]))
        return np.array(rows)

    with MuJoCoEnv(system, settings, seed=3) as a, MuJoCoEnv(system, settings, seed=3) as b:
        first = run(a)
        np.testing.assert_array_equal(first, run(b))
        np.testing.assert_array_equal(first, run(a))  # after a reset
    with MuJoCoEnv(system, settings, seed=4) as c:
        assert not np.array_equal(first, run(c))


def test_divergence_reports(systems):
    system = systems["free_sphere"]
    with MuJoCoEnv(system) as env:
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


def test_apply_force_on_a_finger(systems):
    system = systems["rotz_cuboid"]  # no contact at q0
    with MuJoCoEnv(system) as env:
        env.apply_force("ring", np.array([0.0, 0.0, 1.0]))
        moved = env.step(env.hand_gravity()).v[system.hand_v]
        names = env.hand_joint_names
        ring = [names.index(f"joint_{j}.0") for j in (8, 9, 10, 11)]
        others = [k for k in range(16) if k not in ring]
        assert np.abs(moved[ring]).max() > 1e-3
        np.testing.assert_allclose(moved[others], 0.0, atol=1e-9)
        # One step only, as on PyBullet.
        env.reset(system.q0)
        env.apply_force("ring", np.array([0.0, 0.0, 1.0]))
        env.step(env.hand_gravity())
        np.testing.assert_array_equal(env.data.xfrc_applied, 0.0)
        with pytest.raises(ValueError, match="pinky"):
            env.apply_force("pinky", np.zeros(3))


def test_fingertip_contact_velocity(systems):
    system = systems["rotz_sphere"]
    with MuJoCoEnv(system) as env:
        env.reset(system.q0)
        env.data.qvel[env.model.joint(system.scene.object_joint).dofadr[0]] = 2.0
        contacts = env.fingertip_contacts()
        assert np.all(np.isfinite(contacts.phi))
        axis = system.model.jointPlacements[system.object_joint_id].rotation[:, 2]
        centre = system.model.jointPlacements[system.object_joint_id].translation
        expected = -np.cross(2.0 * axis, contacts.point_on_object - centre)
        np.testing.assert_allclose(contacts.velocity, expected, atol=1e-9)
        np.testing.assert_allclose(contacts.tangential_velocity, expected, atol=1e-6)


def test_blocked_directions_are_the_fingertips_separating_directions(systems):
    """A fingertip pressed on the held sphere gives one row g = J' n: the model's there, and
    the contact-aware PD presses that fingertip harder than the free-motion prediction."""
    from crocoddyl_cqdc.control import JointTarget

    system = systems["rotz_sphere"]
    frames = ContactFrameComputer(system)
    forces = {}
    for prediction in ("free", "contact"):
        with MuJoCoEnv(system, MuJoCoSettings(hinge_damping=1e3)) as env:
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
    assert forces["contact"] > 4.0 * forces["free"]  # 5.2 times here, as on PyBullet


@pytest.mark.parametrize("values, says", [
    ({"solref": (1e-3, 1.0)}, "solref"), ({"solimp": (0.9, 0.95)}, "solimp"),
    ({"cone": "round"}, "cone"), ({"solver_iterations": 0}, "solver_iterations"),
    ({"torque_limit": -1.0}, "torque_limit"), ({"friction": 0.0}, "friction"),
    ({"hinge_damping": float("nan")}, "hinge_damping"), ({"tactile_noise": "a"}, "tactile_noise"),
])
def test_settings_name_what_is_wrong(values, says):
    with pytest.raises(ValueError, match=f"MuJoCoSettings.{says}"):
        MuJoCoSettings(**values)


def test_an_absent_engine_is_one_line_before_anything_is_written(monkeypatch, tmp_path,
                                                                   capsys):
    real = engines.importlib.util.find_spec
    monkeypatch.setattr(engines.importlib.util, "find_spec",
                        lambda name, *a: None if name == "mujoco" else real(name, *a))
    with pytest.raises(ImportError, match=r'pip install "\.\[mujoco\]"'):
        engines.plant_class("mujoco")
    out = tmp_path / "run"
    assert main(["run", "rotz_sphere", "--plant", "mujoco", "--out", str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ['cqdc: error: the mujoco plant needs MuJoCo, an optional extra: '
                     'pip install ".[mujoco]"']
    assert not out.exists()


def test_cqdc_run_on_mujoco_writes_the_run_and_its_replay(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "rotz_sphere", "--plant", "mujoco", "--duration", "0.3",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "rotation speed" in printed and "replay.html" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["config"]["plant"] == "mujoco"
    assert (out / "replay.html").is_file()


def test_only_pybullet_has_a_gui(tmp_path, capsys):
    assert main(["run", "rotz_sphere", "--plant", "mujoco", "--gui", "--out",
                 str(tmp_path / "run")]) == 2
    assert "PyBullet's GUI only" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("name", ["egg", "hex_prism"])
def test_a_convex_mesh_object_is_the_models(name: str) -> None:
    """A scene file's convex-mesh object (the egg free on the table, the hexagonal prism on
    its hinge): the fingertips' distances to it are the model's (coal's), and it rests."""
    system = cq.load_system(name)
    model = ContactFrameComputer(system).compute(system.q0)
    with MuJoCoEnv(system, MuJoCoSettings()) as env:
        env.reset(system.q0)
        np.testing.assert_allclose(env.fingertip_contacts().phi, model.phi, atol=1e-6)
        for _ in range(100):
            env.step(env.hand_gravity())
        assert env.divergence() is None


def test_an_off_axis_hinge_is_the_models():
    """The prism on a hinge 13 mm off its axis (tests/data/off_axis_prism.toml), turned
    0.9 rad: MuJoCo's body frame is the model's hinge frame, its centre of mass and
    geometry are where the model's are, its hinge inertia is the model's (the parallel
    axis's), and the fingertips' distances are the model's."""
    system = cq.load_system(OFF_AXIS)
    jid = system.object_joint_id
    q = system.q0.copy()
    q[system.object_q] = 0.9
    data = system.model.createData()
    collision = system.scene.collision_model
    geometry_data = collision.createData()
    pin.updateGeometryPlacements(system.model, data, collision, geometry_data, q)
    geometry = geometry_data.oMg[collision.getGeometryId(system.scene.object_geometry)]
    model = ContactFrameComputer(system).compute(q)
    with MuJoCoEnv(system) as env:
        env.reset(q)
        body = env.data.body(env._object_body)
        np.testing.assert_allclose(body.xpos, data.oMi[jid].translation, atol=1e-12)
        np.testing.assert_allclose(body.xmat.reshape(3, 3), data.oMi[jid].rotation, atol=1e-12)
        np.testing.assert_allclose(body.xipos, data.oMi[jid].act(system.model.inertias[jid].lever),
                                   atol=1e-12)
        np.testing.assert_allclose(env.data.geom_xpos[env._object_geom], geometry.translation,
                                   atol=1e-12)
        mass = np.zeros((env.model.nv, env.model.nv))
        mujoco.mj_fullM(env.model, env.data, mass)  # MuJoCo 4; mj_forward filled it
        assert mass[env._object_dof, env._object_dof] == pytest.approx(system.object_mass[0, 0],
                                                                       rel=1e-9)
        np.testing.assert_allclose(env.fingertip_contacts().phi, model.phi, atol=1e-6)

"""The Drake plant: the tests PyBullet's environment passes, on Drake with hydroelastic contact.

Scene and ordering (fingertips, mass matrix, distances against Pinocchio and
coal), tactile forces against Drake's own contact results and the hinge's
momentum balance, a static grasp balancing the free sphere's weight, held
references keeping a grasped sphere still, the closed loop turning
``rotz_sphere`` in the commanded direction, and one seed giving one run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("pydrake")

import crocoddyl_cqdc as cq  # noqa: E402
from crocoddyl_cqdc.control import ContactFrameComputer, JointPD, make_controller  # noqa: E402
from crocoddyl_cqdc.experiments.run import (RunConfig, make_task, run_metrics,  # noqa: E402
                                            start_configuration)
from crocoddyl_cqdc.loop import run_loop  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC, held_plan  # noqa: E402
from crocoddyl_cqdc.recording import SeriesWriter  # noqa: E402
from crocoddyl_cqdc.sim.drake_env import DrakeEnv  # noqa: E402
from crocoddyl_cqdc.sim.plant import Observation, PlantInput, TorquePlant  # noqa: E402
from crocoddyl_cqdc.sim.settings import DrakeSettings  # noqa: E402
from crocoddyl_cqdc.systems.allegro import FINGERTIP_FRAMES  # noqa: E402

SYSTEMS = ("rotz_sphere", "rotz_cuboid", "rotz_valve", "free_sphere")
OFF_AXIS = Path(__file__).resolve().parent / "data" / "off_axis_prism.toml"


@pytest.fixture(scope="module")
def systems() -> dict[str, cq.System]:
    return {name: cq.load_system(name) for name in SYSTEMS}


def implicit_pd(env: DrakeEnv, obs: Observation, q_target: np.ndarray, kp: float = 5.0,
                kd: float = 0.05) -> np.ndarray:
    """Stable PD with gravity compensation (as in test_sim_bullet)."""
    s, dt = env.system, env.dt
    M = env.hand_mass_matrix()
    q, v = obs.q[s.hand_q], obs.v[s.hand_v]
    v_next = np.linalg.solve(M / dt + (kd + kp * dt) * np.eye(16), M @ v / dt + kp * (q_target - q))
    return env.hand_gravity() + kp * (q_target - q - dt * v_next) - kd * v_next


def pressing_posture(env: DrakeEnv) -> np.ndarray:
    """The start posture with the fingers closed a bit further, into the sphere."""
    s = env.system
    q = s.q0[s.hand_q].copy()
    for joint in ("joint_1.0", "joint_5.0", "joint_9.0", "joint_13.0"):
        q[env.hand_joint_names.index(joint)] += 0.15
    return q


def test_plant_protocol_and_settings(systems):
    env = DrakeEnv(systems["rotz_sphere"])
    assert isinstance(env, TorquePlant) and env.input is PlantInput.TORQUE
    assert env.dt == DrakeSettings().time_step == 1e-3
    obs = env.step(np.zeros(16))
    assert obs.t == pytest.approx(1e-3)
    assert obs.q.shape == (17,) and obs.v.shape == (17,) and obs.tactile.shape == (4, 3)
    assert env.divergence() is None
    for bad, match in (({"hydroelastic_modulus": 0.0}, "hydroelastic_modulus"),
                       ({"contact_model": "soft"}, "contact_model"),
                       ({"tactile_noise": float("nan")}, "tactile_noise"),
                       ({"friction": True}, "friction")):
        with pytest.raises(ValueError, match=match):
            DrakeSettings(**bad)
    with pytest.raises(ValueError, match="DrakeSettings"):
        DrakeEnv(systems["rotz_sphere"], settings=object())


def test_missing_drake_names_the_extra():
    code = ("import sys; sys.modules['pydrake'] = None\n"
            "import crocoddyl_cqdc.sim.drake_env")
    run = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True)
    assert run.returncode != 0
    assert 'the drake plant needs Drake, an optional extra: pip install ".[drake]"' in run.stderr


@pytest.mark.parametrize("name", SYSTEMS)
def test_scene_matches_pinocchio(systems, name):
    """Fingertip frames, hand mass matrix and gravity torques = Pinocchio's at random
    postures (joint order by name; the URDF's inertias that Drake replaces are restored);
    q and the free object's local twist survive a reset and a read-back."""
    system = systems[name]
    model, data = system.model, system.model.createData()
    frames = [model.getFrameId(frame) for frame in FINGERTIP_FRAMES]
    rng = np.random.default_rng(1)
    env = DrakeEnv(system)
    for _ in range(3):
        q = system.q0.copy()
        q[system.hand_q] = rng.uniform(model.lowerPositionLimit[system.hand_q],
                                       model.upperPositionLimit[system.hand_q])
        if system.free_object:
            q[system.object_q] = pin.SE3ToXYZQUAT(pin.SE3(
                pin.rpy.rpyToMatrix(*rng.uniform(-1, 1, 3)), np.array([0.08, 0.01, -0.03])))
        else:
            q[system.object_q] = rng.uniform(-3, 3)
        obs = env.reset(q)
        np.testing.assert_allclose(obs.q, q, atol=1e-12)
        np.testing.assert_array_equal(obs.v, 0.0)
        pin.framesForwardKinematics(model, data, q)
        expected = np.array([data.oMf[f].translation for f in frames])
        np.testing.assert_allclose(env.fingertip_positions(), expected, atol=1e-9)
        mass = pin.crba(model, data, q)[np.ix_(system.hand_v, system.hand_v)]
        np.testing.assert_allclose(env.hand_mass_matrix(), mass, atol=1e-12)
        gravity = pin.computeGeneralizedGravity(model, data, q)[system.hand_v]
        np.testing.assert_allclose(env.hand_gravity(), gravity, atol=1e-12)
    if system.free_object:
        from pydrake.multibody.math import SpatialVelocity

        linear, angular = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -0.5])
        env.plant.SetFreeBodySpatialVelocity(env._context, env._object,
                                             SpatialVelocity(angular, linear))
        R = pin.XYZQUATToSE3(q[system.object_q]).rotation
        np.testing.assert_allclose(env.state()[1][system.object_v],
                                   np.concatenate([R.T @ linear, R.T @ angular]), atol=1e-12)


@pytest.mark.parametrize("name", SYSTEMS)
def test_fingertip_distances_match_the_model(systems, name):
    """Signed distances of the fingertip-object pairs, Drake vs Pinocchio/coal, at q0 and
    with the object turned on its hinge (0.7 rad) or moved: the object's frame, shape
    placement and hinge axis agree with the model's."""
    system = systems[name]
    env = DrakeEnv(system)
    data = system.model.createData()
    geometry_data = pin.GeometryData(system.scene.collision_model)
    for moved in (False, True):
        q = system.q0.copy()
        if moved and not system.free_object:
            q[system.object_q] += 0.7
        elif moved:
            q[system.object_q[:3]] += np.array([0.004, -0.003, 0.002])
        pin.computeDistances(system.model, data, system.scene.collision_model, geometry_data, q)
        expected = np.array([r.min_distance for r in geometry_data.distanceResults[:4]])
        env.reset(q)
        contacts = env.fingertip_contacts(threshold=0.05)
        np.testing.assert_allclose(contacts.phi, expected, atol=1e-6)
        np.testing.assert_allclose(np.linalg.norm(contacts.normal, axis=1), 1.0, atol=1e-9)
        gap = contacts.point_on_finger - contacts.point_on_object
        np.testing.assert_allclose(np.einsum("ij,ij->i", gap, contacts.normal), contacts.phi,
                                   atol=1e-9)


def _contact_results_on_object(env: DrakeEnv) -> dict[str, np.ndarray]:
    """Per fingertip link, the force on the object read straight from Drake's contact
    results, bodies found through the scene graph's inspector (not `env`'s maps)."""
    plant = env.plant
    inspector = env._query().inspector()
    results = plant.get_contact_results_output_port().Eval(env._context)

    def body(geometry):
        return plant.GetBodyFromFrameId(inspector.GetFrameId(geometry)).name()

    forces = {name: np.zeros(3) for name in FINGERTIP_FRAMES}
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        m, n = body(info.contact_surface().id_M()), body(info.contact_surface().id_N())
        on_m = np.asarray(info.F_Ac_W().translational())
        if m == "object" and n in forces:
            forces[n] += on_m
        elif n == "object" and m in forces:
            forces[m] -= on_m
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = plant.get_body(info.bodyA_index()).name(), plant.get_body(info.bodyB_index()).name()
        if b == "object" and a in forces:
            forces[a] += info.contact_force()
        elif a == "object" and b in forces:
            forces[b] -= info.contact_force()
    return forces


@pytest.mark.parametrize("name", ("rotz_sphere", "rotz_valve"))
def test_tactile_is_drakes_contact_report_and_balances_the_hinge(systems, name):
    """Pressed by the fingers and driven by a torque about its hinge, the object's angular
    momentum changes by the impulse of the applied torque, of the hinge damping and of
    the moment of the contact forces and torques that `contacts` reports (so their signs
    are right), step by step; the tactile forces are Drake's contact results per
    fingertip."""
    system = systems[name]
    jid = system.object_joint_id
    axis = system.model.jointPlacements[jid].rotation[:, 2]
    centre = system.model.jointPlacements[jid].translation
    inertia = float(system.model.inertias[jid].inertia[2, 2])
    torque = 0.03
    env = DrakeEnv(system)
    q_target = pressing_posture(env)
    obs = start = env.reset(system.q0)
    contact_impulse, touching = 0.0, 0
    for _ in range(600):
        env.apply_force("object", np.zeros(3), torque * axis)
        obs = env.step(implicit_pd(env, obs, q_target))
        contacts = env.contacts()
        contact_impulse += env.dt * sum(
            (np.cross(c.point - centre, c.force) + c.torque) @ axis for c in contacts)
        # Each body's moment in `body_contacts` is its share of that moment.
        hand = sum((np.cross(c.point - centre, c.force) + c.torque) @ axis
                   for c in contacts if c.other == "hand")
        assert env.body_contacts().moment.sum() == pytest.approx(hand, abs=1e-12)
        report = _contact_results_on_object(env)
        np.testing.assert_allclose(obs.tactile, [report[n] for n in FINGERTIP_FRAMES],
                                   atol=1e-12)
        touching += np.abs(obs.tactile).sum() > 0.5
    assert touching > 300  # the fingers do press
    angle = obs.q[system.object_q][0] - start.q[system.object_q][0]
    rate = obs.v[system.object_v][0]
    momentum_change = inertia * rate + env.hinge_damping * angle
    impulse = 600 * env.dt * torque + contact_impulse
    assert abs(contact_impulse) > 0.2 * 600 * env.dt * torque  # the contacts matter
    assert impulse == pytest.approx(momentum_change, abs=0.05 * abs(contact_impulse))


def test_free_sphere_contact_forces_balance_weight_and_push(systems):
    """A free sphere on the table, pressed by the fingers and pushed sideways by 1 N: at
    rest, all its contact forces (fingers, links, table) balance its weight and the push,
    and the fingertips carry part of them."""
    system = systems["free_sphere"]
    push = np.array([0.0, 1.0, 0.0])
    mass = system.model.inertias[system.object_joint_id].mass
    weight = mass * np.asarray(system.model.gravity.linear)
    env = DrakeEnv(system)
    q_target = pressing_posture(env)
    obs = env.reset(system.q0)
    for _ in range(1200):
        env.apply_force("object", push)
        obs = env.step(implicit_pd(env, obs, q_target))
    assert np.abs(obs.v[system.object_v][:3]).max() < 1e-3  # at rest: a slow creep only
    assert np.abs(obs.v[system.object_v][3:]).max() < 1e-2
    contacts = env.contacts()
    total = sum(c.force for c in contacts)
    np.testing.assert_allclose(total, -(weight + push), atol=0.02 * np.linalg.norm(weight))
    assert any(c.other == "table" for c in contacts)
    assert np.linalg.norm(obs.tactile, axis=1).max() > 0.5
    # Drake's quaternion drifts off unit norm; the plant's q is a valid Pinocchio q.
    raw = env.plant.GetPositions(env._context)[env._object_qi:env._object_qi + 4]
    assert abs(np.linalg.norm(raw) - 1.0) > 1e-12
    assert pin.isNormalized(system.model, obs.q, 1e-14)


def test_hinge_damping_torque_clamp_and_finger_force(systems):
    """The hinge's damping is the model's M_o / h; torques are clamped at the limit; a force
    on a finger moves only that finger."""
    cuboid = systems["rotz_cuboid"]  # no contact at q0
    env = DrakeEnv(cuboid)
    assert env.hinge_damping == pytest.approx(0.01)
    env.plant.SetVelocities(env._context, np.where(
        np.arange(env.plant.num_velocities()) == env._object_vi, 1.0, 0.0))
    for _ in range(100):
        obs = env.step(env.hand_gravity())
    assert obs.v[cuboid.object_v][0] == pytest.approx(np.exp(-1.0), rel=1e-2)
    env.reset(cuboid.q0)
    a = env.step(np.full(16, 100.0)).v
    np.testing.assert_array_equal(env.last_torque, DrakeSettings().torque_limit)
    env.reset(cuboid.q0)
    np.testing.assert_array_equal(a, env.step(np.full(16, DrakeSettings().torque_limit)).v)
    env.reset(cuboid.q0)
    env.apply_force("ring", np.array([0.0, 0.0, 1.0]))
    moved = env.step(env.hand_gravity()).v[cuboid.hand_v]
    ring = [env.hand_joint_names.index(f"joint_{j}.0") for j in (8, 9, 10, 11)]
    others = [k for k in range(16) if k not in ring]
    assert np.abs(moved[ring]).max() > 1e-3
    np.testing.assert_allclose(moved[others], 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="pinky"):
        env.apply_force("pinky", np.zeros(3))


def test_divergence_reports(systems):
    system = systems["free_sphere"]
    env = DrakeEnv(system)
    for _ in range(150):  # flung along the table, past the wrist
        env.apply_force("object", np.array([0.0, 0.0, -100.0]))
        env.step(np.zeros(16))
    assert "object" in env.divergence()
    q = system.q0.copy()
    q[system.hand_q[3]] = 3.0
    env.reset(q)
    assert "joint_3.0" in env.divergence()
    q[system.hand_q[3]] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.reset(q)


@pytest.mark.parametrize("name", ["contact", "open-loop-knots"])
def test_held_references_keep_the_sphere_still(systems, name):
    system = systems["rotz_sphere"]
    env = DrakeEnv(system)
    obs = env.reset(system.q0)
    plan = held_plan(system, system.q0)
    controller, pd = make_controller(name, system), JointPD()
    controller.reset(obs)
    yaws = []
    for _ in range(200):  # 2 s
        target = controller.update(obs, plan)
        mass, gravity = env.hand_mass_matrix(), env.hand_gravity()
        for _ in range(10):
            obs = env.step(pd.torque(obs.q[system.hand_q], obs.v[system.hand_v], target, obs.t,
                                     mass, gravity))
        yaws.append(obs.q[0] - system.q0[0])
    assert env.divergence() is None
    assert np.abs(yaws).max() < 0.01


def closed_loop(config: RunConfig, settings: DrakeSettings) -> tuple[dict, SeriesWriter]:
    """`experiments.run.execute`'s run with the Drake plant: the same seeded start posture,
    task, MPC, controller and metrics."""
    rng = np.random.default_rng(config.seed)
    system = cq.load_system(config.system)
    task = make_task(system, config)
    mpc = ContactImplicitMPC(system, task.reference, config=config.mpc_config())
    q0 = start_configuration(system, config, rng)
    controller = make_controller(config.controller, system, config.contact)
    recorder = SeriesWriter(None)
    env = DrakeEnv(system, settings, seed=config.seed)
    outcome = run_loop(mpc, env, config.duration, controller=controller, pd=JointPD(config.pd),
                       q0=q0, recorder=recorder)
    return run_metrics(system, config, task, recorder, outcome, 1.0), recorder


def test_closed_loop_turns_the_sphere_in_the_commanded_direction():
    config = RunConfig(system="rotz_sphere", controller="contact", duration=2.0, seed=0)
    result, _ = closed_loop(config, DrakeSettings(tactile_noise=0.05))
    assert result["status"] == "ok", result["reason"]
    assert result["simulated_s"] == pytest.approx(2.0)
    assert result["rotation_rad"] > 0.3  # measured 1.06 rad; the command is +0.79 rad/s
    reversed_config = RunConfig(system="rotz_sphere", controller="contact", duration=1.0,
                                seed=0, rate=-config.rate)
    assert closed_loop(reversed_config, DrakeSettings())[0]["rotation_rad"] < -0.1


def test_same_seed_same_metrics():
    settings = DrakeSettings(tactile_noise=0.05)
    config = RunConfig(system="rotz_sphere", controller="contact", duration=0.5, seed=3)
    (first, a), (second, b) = closed_loop(config, settings), closed_loop(config, settings)
    rows = [np.concatenate(list(r.series.chunks(100))) for r in (a, b)]
    for field in ("q", "v", "tactile", "tau", "phi", "body_force"):
        np.testing.assert_array_equal(rows[0][field], rows[1][field])
    timing = ("wall_s", "realtime_factor", "timing", "mpc_solve_ms")  # wall clock
    same = [json.dumps({k: v for k, v in run.items() if k not in timing}, sort_keys=True)
            for run in (first, second)]
    assert same[0] == same[1]
    other, c = closed_loop(RunConfig(system="rotz_sphere", controller="contact", duration=0.5,
                                     seed=4), settings)
    assert not np.array_equal(rows[0]["tactile"],
                              np.concatenate(list(c.series.chunks(100)))["tactile"])


def test_fingertip_contact_velocity(systems):
    """The hand at rest, the sphere turning at 2 rad/s: the relative velocity at each
    fingertip is -(w x r) on the sphere, tangential."""
    system = systems["rotz_sphere"]
    env = DrakeEnv(system)
    env.reset(system.q0)
    env.plant.SetVelocities(env._context, np.where(
        np.arange(env.plant.num_velocities()) == env._object_vi, 2.0, 0.0))
    contacts = env.fingertip_contacts()
    assert np.all(np.isfinite(contacts.phi))
    axis = system.model.jointPlacements[system.object_joint_id].rotation[:, 2]
    centre = system.model.jointPlacements[system.object_joint_id].translation
    expected = -np.cross(2.0 * axis, contacts.point_on_object - centre)
    np.testing.assert_allclose(contacts.velocity, expected, atol=1e-9)
    np.testing.assert_allclose(contacts.tangential_velocity, expected, atol=1e-6)


def test_blocked_directions_are_the_fingertips_separating_directions(systems):
    """A fingertip pressed on the held sphere gives one row g = J(p)' n, the model's J' n at
    that fingertip (to the few percent the hydroelastic penetration moves p); a fingertip
    off the sphere gives none."""
    system = systems["rotz_sphere"]
    env = DrakeEnv(system, DrakeSettings(hinge_damping=1e3))
    q_target = pressing_posture(env)
    obs = env.reset(system.q0)
    assert env.blocked_directions(obs.q).shape == (0, 16)  # no contact at q0
    for _ in range(300):
        obs = env.step(implicit_pd(env, obs, q_target))
    rows = env.blocked_directions(obs.q)
    touching = np.linalg.norm(obs.tactile, axis=1) > 0.5
    assert len(rows) == touching.sum() >= 2
    frame = ContactFrameComputer(system).compute(obs.q)
    for i in np.flatnonzero(touching):
        model_row = frame.J[i].T @ frame.normal[i]
        match = max(rows, key=lambda row: abs(row @ model_row))
        np.testing.assert_allclose(match, model_row, atol=0.05 * np.linalg.norm(model_row))


@pytest.mark.parametrize("name", ["egg", "hex_prism"])
def test_a_convex_mesh_object_is_the_models(name: str) -> None:
    """A scene file's convex-mesh object (the egg free on the table, the hexagonal prism on
    its hinge): the fingertips' distances to it are the model's (coal's), and it rests."""
    system = cq.load_system(name)
    model = ContactFrameComputer(system).compute(system.q0)
    with DrakeEnv(system, DrakeSettings()) as env:
        env.reset(system.q0)
        np.testing.assert_allclose(env.fingertip_contacts().phi, model.phi, atol=1e-5)
        for _ in range(100):
            env.step(env.hand_gravity())
        assert env.divergence() is None


def test_an_off_axis_hinge_is_the_models():
    """The prism on a hinge 13 mm off its axis (tests/data/off_axis_prism.toml), turned
    0.9 rad: Drake's object body frame is the model's hinge frame, its centre of mass
    is where the model's is, its hinge inertia is the model's (the parallel axis's), and
    the fingertips' distances are the model's."""
    system = cq.load_system(OFF_AXIS)
    jid = system.object_joint_id
    q = system.q0.copy()
    q[system.object_q] = 0.9
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, q)
    model = ContactFrameComputer(system).compute(q)
    with DrakeEnv(system) as env:
        env.reset(q)
        plant, context = env.plant, env._context
        pose = plant.EvalBodyPoseInWorld(context, env._object)
        np.testing.assert_allclose(pose.GetAsMatrix4(), data.oMi[jid].homogeneous, atol=1e-12)
        com = plant.CalcCenterOfMassPositionInWorld(context, [env._object.model_instance()])
        np.testing.assert_allclose(com, data.oMi[jid].act(system.model.inertias[jid].lever),
                                   atol=1e-12)
        mass = plant.CalcMassMatrix(context)[env._object_vi, env._object_vi]
        assert mass == pytest.approx(system.object_mass[0, 0], rel=1e-9)
        np.testing.assert_allclose(env.fingertip_contacts().phi, model.phi, atol=1e-5)

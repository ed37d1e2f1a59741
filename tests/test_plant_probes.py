"""`scripts/plant_probes.py`: PyBullet made like the model does what it says."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest
from conftest import load_script

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.experiments.run import RunConfig
from crocoddyl_cqdc.sim import bullet
from crocoddyl_cqdc.sim._pybullet import pybullet as pb
from crocoddyl_cqdc.systems.allegro import BODIES, FINGERS

@pytest.fixture(scope="module")
def probes():
    return load_script("plant_probes")


def settle(system: cq.System, q: np.ndarray, seconds: float = 0.3) -> list[bullet.Contact]:
    """The contacts on the object after ``seconds`` with the hand's torques at zero."""
    with bullet.PyBulletEnv(system) as env:
        env.reset(q)
        for _ in range(int(seconds / env.dt)):
            env.step(np.zeros(system.nu))
        return env.contacts()


def test_only_the_fingertips_collide(probes) -> None:
    """The sphere pushed 4 mm into the palm touches it on today's plant and not on the
    probe's, where only the fingertip links collide; leaving the probe restores the plant."""
    system = cq.load_system("free_sphere")
    q = system.q0.copy()
    q[system.object_q[0]] -= 0.004  # towards the palm (gravity is +x in the hand's frame)
    links = {c.link for c in settle(system, q, 0.002) if c.other == "hand"}
    assert "palm_link" in links
    with probes.changed_pybullet("fingertips", 1.0):
        links = {c.link for c in settle(system, q, 0.002) if c.other == "hand"}
        assert links <= set(bullet.FINGERTIP_LINKS)
    links = {c.link for c in settle(system, q, 0.002) if c.other == "hand"}
    assert "palm_link" in links


def test_the_quasi_static_object_keeps_its_weight_and_resistance(probes) -> None:
    """Mass and inertia / 10, damping x 10, the lost weight as a force: the table carries
    the sphere's full weight, and a torque turns it at the rate of the full object (both
    with only the fingertips colliding, which are off the sphere here)."""
    system = cq.load_system("free_sphere")
    q = system.q0.copy()
    q[system.hand_q] = 0.0  # fingers straight, off the sphere
    mass = system.model.inertias[system.object_joint_id].mass
    weight = mass * np.linalg.norm(system.model.gravity.linear)

    def rate_and_table_force() -> tuple[float, float, float]:
        with bullet.PyBulletEnv(system) as env:
            env.reset(q)
            up = np.asarray(system.up)
            steps = int(0.5 / env.dt)
            table = 0.0
            for k in range(steps):
                env.apply_force("object", np.zeros(3), 0.01 * up)
                env.step(np.zeros(system.nu))
                if k >= steps // 2:
                    table += sum(c.normal_force for c in env.contacts() if c.other == "table")
            body_mass = pb.getDynamicsInfo(env.object, -1, physicsClientId=env._client)[0]
            angular = pb.getBaseVelocity(env.object, physicsClientId=env._client)[1]
            yaw_rate = float(np.asarray(angular) @ up)
            return yaw_rate, table / (steps - steps // 2), body_mass

    with probes.changed_pybullet("fingertips", 1.0):  # no link but the tips near the sphere
        rate, table, body = rate_and_table_force()
    with probes.changed_pybullet("fingertips", 10.0):
        rate_qs, table_qs, body_qs = rate_and_table_force()
    assert body_qs == pytest.approx(body / 10.0)
    assert table == pytest.approx(weight, rel=0.05)
    assert table_qs == pytest.approx(weight, rel=0.05)
    assert rate_qs == pytest.approx(rate, rel=0.1)
    assert rate > 0.3


def test_reach_counts_idle_plans_and_where_the_fingertips_were(probes, tmp_path: Path) -> None:
    """``reach`` reads a run's plans: a plan whose first step leaves the object's yaw as it
    is counts as idle, one turning it at 1 rad/s does not, and each kind's fingertip
    distances and object offset are their medians."""
    system = cq.load_system("free_sphere")
    config = RunConfig(system="free_sphere", task="yaw")
    h = config.mpc_config().h
    q0 = system.q0.copy()
    turned = q0.copy()
    half = 0.5 * h * 1.0  # 1 rad/s about the vertical over one step
    turned[system.object_q[3:]] = np.r_[np.sin(half) * np.asarray(system.up), np.cos(half)]
    moved = q0.copy()
    moved[system.object_q[0] + 1] += 0.03  # the object 3 cm off its start
    pairs = len(system.pair_names)
    dtype = np.dtype([("xs", "<f8", (2, system.nq)), ("phi0", "<f8", (pairs,))])
    plans = np.zeros(3, dtype)
    plans["xs"] = [[q0, turned], [moved, moved], [moved, moved]]
    plans["phi0"][0, system.fingertip_pairs] = 0.001
    plans["phi0"][1:, system.fingertip_pairs] = [[0.04, 0.05, 0.06, 0.07]] * 2
    run = tmp_path / "run"
    run.mkdir()
    np.save(run / "plans.npy", plans)
    (run / "metrics.json").write_text(json.dumps({"config": asdict(config),
                                                  "rotation_rad": 0.1}))
    args = type("Args", (), {"out": tmp_path / "reach.jsonl", "runs": [run]})()
    probes.reach(args)
    row = json.loads(args.out.read_text())
    assert row["plans"] == 3 and row["idle_share"] == pytest.approx(2 / 3)
    assert row["idle_nearest_fingertip_median_mm"] == pytest.approx(40.0)
    assert row["idle_object_offset_median_cm"] == pytest.approx(3.0)
    assert row["moving_nearest_fingertip_median_mm"] == pytest.approx(1.0)
    assert row["moving_object_offset_median_cm"] == pytest.approx(0.0)


def test_table_friction_balances_the_hands_net_horizontal_force(probes, tmp_path: Path) -> None:
    """``table-friction`` on synthetic plans: the thumb pushes 3 N across gravity and presses
    1 N along it, the table carries the weight with 2.5 N of friction against the thumb,
    so 0.5 N is left and the table's friction is 2.5 / (10 + 1) of its normal force; the
    measured fingertips' net is 4 N across gravity at one tick of two, and the largest
    measured force is the index's 6 N against the plan's 2 N."""
    system = cq.load_system("free_sphere")
    config = RunConfig(system="free_sphere", task="yaw")
    down = np.asarray(system.model.gravity.linear) / np.linalg.norm(system.model.gravity.linear)
    side = np.cross(down, [1.0, 0.0, 0.0] if abs(down[0]) < 0.9 else [0.0, 1.0, 0.0])
    side /= np.linalg.norm(side)
    table = [i for i, name in enumerate(system.pair_names) if "table" in name][0]
    thumb = system.fingertip_pairs[FINGERS.index("thumb")]
    pairs = len(system.pair_names)
    plans = np.zeros(2, np.dtype([("forces", "<f8", (2, pairs, 3))]))
    plans["forces"][:, 0, thumb] = 3.0 * side + 1.0 * down
    plans["forces"][:, 0, table] = -2.5 * side - 11.0 * down
    series = np.zeros(2, np.dtype([("t", "<f8"), ("tactile", "<f8", (4, 3)),
                                   ("planned_forces", "<f8", (4, 3))]))
    series["t"] = [0.0, 0.01]
    series["tactile"][1, 0] = 6.0 * side
    series["tactile"][1, 3] = -2.0 * side + 3.0 * down
    series["planned_forces"][1, 0] = 2.0 * side
    run = tmp_path / "run"
    run.mkdir()
    np.save(run / "plans.npy", plans)
    np.save(run / "timeseries.npy", series)
    (run / "metrics.json").write_text(json.dumps({"config": asdict(config)}))
    args = type("Args", (), {"out": tmp_path / "table.jsonl", "runs": [run]})()
    probes.table_friction(args)
    row = json.loads(args.out.read_text())
    assert row["hand_horizontal_median_n"] == pytest.approx(3.0)
    assert row["table_friction_median_n"] == pytest.approx(2.5)
    assert row["left_median_n"] == pytest.approx(0.5)
    assert row["table_friction_ratio_median"] == pytest.approx(2.5 / 11.0)
    assert row["measured_horizontal_median_n"] == pytest.approx(2.0)  # 0 and 4 N
    assert row["largest_measured"] == {"t": 0.01, "fingertip": "index", "measured_n": 6.0,
                                       "planned_n": 2.0}


def test_prediction_splits_the_velocity_error_into_bias_and_spread(probes,
                                                                   tmp_path: Path) -> None:
    """Plans every 0.05 s that each keep the sphere where it is, while it moves 1 mm a replan
    along one horizontal axis and 0 / 2 mm in turn along the other: the error's mean is
    20 mm/s on both (the bias), its spread 0 and 20 mm/s a replan, and over windows of an
    even number of replans the alternation averages out."""
    system = cq.load_system("free_sphere")
    config = RunConfig(system="free_sphere", task="yaw")
    up = int(np.argmax(np.abs(system.model.gravity.linear)))
    first, second = [i for i in range(3) if i != up]
    count = 121
    dtype = np.dtype([("t", "<f8"), ("xs", "<f8", (11, system.nq))])
    plans = np.zeros(count, dtype)
    q = system.q0.copy()
    for k in range(count):
        plans["t"][k] = 0.05 * k
        plans["xs"][k] = q
        q = q.copy()
        q[system.object_q[first]] += 0.001
        q[system.object_q[second]] += 0.002 * (k % 2)
    run = tmp_path / "run"
    run.mkdir()
    np.save(run / "plans.npy", plans)
    (run / "metrics.json").write_text(json.dumps({"config": asdict(config)}))
    args = type("Args", (), {"out": tmp_path / "prediction.jsonl", "runs": [run]})()
    probes.prediction(args)
    row = json.loads(args.out.read_text())
    assert row["replans"] == count - 1
    np.testing.assert_allclose(row["mean_mm_s"], [20.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(row["std_mm_s"], [0.0, 20.0], atol=1e-9)
    np.testing.assert_allclose(row["window20_std_mm_s"], [0.0, 0.0], atol=1e-9)


def test_stepped_averages_over_the_step_and_its_start(probes) -> None:
    """The sphere at rest on the table, the fingers off it: the table's mean force on it is
    its weight, over the whole step and over the step's first 20 ms alike, its torque about
    the vertical is nil, no other body touches it, and the position at 20 ms is the start's."""
    system = cq.load_system("free_sphere")
    q = system.q0.copy()
    q[system.hand_q] = 0.0  # fingers straight, off the sphere
    config = RunConfig(system="free_sphere", task="yaw")
    record = probes.stepped(config, q[None], np.zeros((1, 16)), 0.1)
    q_next, forces, early, position = (record.q_next, record.force, record.early_force,
                                       record.early_position)
    mass = system.model.inertias[system.object_joint_id].mass
    weight = mass * np.linalg.norm(system.model.gravity.linear)
    up = np.asarray(system.up)
    assert set(forces) == {"table"} and set(early) == {"table"}
    assert forces["table"][0] @ up == pytest.approx(weight, rel=0.02)
    assert early["table"][0] @ up == pytest.approx(weight, rel=0.05)
    assert abs(record.yaw_torque["table"][0]) < 1e-6
    np.testing.assert_allclose(position[0], q[system.object_q[:3]], atol=5e-4)
    np.testing.assert_allclose(q_next[0][system.object_q[:3]], q[system.object_q[:3]], atol=5e-4)


def test_moments_balance_the_hinge_and_name_the_bodies(probes, tmp_path: Path) -> None:
    """A second of the hinged sphere's yaw task in closed loop: the hand's moments about the
    hinge, its damping and its inertia times the mean acceleration balance (a moment missed
    or of the wrong sign would not), the hand turns it forwards, and both sides name the
    hand's bodies by their labels (the model's pairs: the fingertips and nothing else)."""
    args = type("Args", (), {"out": tmp_path / "moments.jsonl", "systems": ["rotz_sphere"],
                             "seeds": "0", "duration": 1.0, "design": "default",
                             "mpc": []})()
    probes.moments(args)
    row = json.loads(args.out.read_text())
    assert row["status"] == "ok"
    assert row["plant_net_nm"] > 0.0 and row["model_net_nm"] > 0.0
    scale = max(abs(row["plant_net_nm"]), abs(row["hinge_damping_moment_nm"]))
    assert abs(row["balance_residual_nm"]) < 0.01 * scale
    assert set(row["plant_moment_nm"]) <= set(BODIES)
    assert set(row["model_moment_nm"]) == {f"{finger} tip" for finger in FINGERS}


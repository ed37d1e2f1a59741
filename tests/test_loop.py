"""The closed loop on PyBullet: direction of rotation, determinism, failures that stop cleanly."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import ContactControllerParams, JointPD, JointPDParams, make_controller
from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.experiments.run import RUN_BULLET
from crocoddyl_cqdc.loop import Disturbance, run_loop
from crocoddyl_cqdc.recording import SeriesWriter, iter_series, read_series
from crocoddyl_cqdc.sim import CQDCPlant
from crocoddyl_cqdc.sim.bullet import PyBulletEnv
from crocoddyl_cqdc.sim.plant import Plant, TorquePlant

WALL_CLOCK_KEYS = {"wall_s", "realtime_factor", "timing", "mpc_solve_ms"}


def test_two_seconds_rotate_the_sphere_in_the_commanded_direction(tmp_path) -> None:
    for rate in (0.79, -0.79):
        metrics = execute(RunConfig(duration=2.0, rate=rate, controller="contact"), tmp_path / str(rate))
        assert metrics["status"] == "ok", metrics["reason"]
        assert np.sign(metrics["rotation_rad"]) == np.sign(rate)
        assert abs(metrics["rotation_rad"]) > 0.1, metrics["rotation_rad"]


def test_same_seed_same_metrics(tmp_path) -> None:
    noisy = replace(RUN_BULLET, tactile_noise=0.1)
    config = RunConfig(duration=0.5, seed=3, bullet=noisy, posture_noise=0.02)
    first = execute(config, tmp_path / "a")
    second = execute(config, tmp_path / "b")
    strip = lambda m: {k: v for k, v in m.items() if k not in WALL_CLOCK_KEYS}  # noqa: E731
    assert json.dumps(strip(first), sort_keys=True) == json.dumps(strip(second), sort_keys=True)
    other = execute(RunConfig(duration=0.5, seed=4, bullet=noisy, posture_noise=0.02))
    assert strip(other) != strip(first)


def test_a_flung_object_stops_the_run_with_its_status(tmp_path) -> None:
    fling = Disturbance("object", 0.2, 0.4, (0.0, 2000.0, 0.0))  # sideways, out of the grasp
    metrics = execute(RunConfig(system="free_sphere", duration=2.0, disturbances=(fling,)),
                      tmp_path)
    assert metrics["status"] == "diverged"
    assert "object" in metrics["reason"] and "\n" not in metrics["reason"]
    assert 0.2 < metrics["simulated_s"] < 1.0
    on_disk = json.loads((tmp_path / "metrics.json").read_text())
    assert on_disk["status"] == "diverged"
    series = read_series(tmp_path / "timeseries.npy")
    assert series["t"][-1] == pytest.approx(metrics["simulated_s"])  # everything up to the stop


def test_an_mpc_error_stops_the_run_and_keeps_what_was_recorded() -> None:
    system = cq.load_system("rotz_sphere")
    base = cq.YawRate(system, 0.79)

    def breaks_at_half_a_second(q: np.ndarray, times: np.ndarray) -> np.ndarray:
        rows = base(q, times)
        return rows * np.nan if times[0] >= 0.5 else rows

    mpc = cq.ContactImplicitMPC(system, breaks_at_half_a_second)
    recorder = SeriesWriter(None)
    with PyBulletEnv(system) as env:
        outcome = run_loop(mpc, env, 2.0, controller=make_controller("open-loop-setpoint", system),
                           pd=JointPD(), recorder=recorder)
    assert outcome.status == "mpc_error"
    assert "t = 0.50 s" in outcome.reason
    assert len(recorder) == 50 and outcome.simulated == pytest.approx(0.5)


def test_both_plants_meet_the_protocol_the_loop_uses() -> None:
    system = cq.load_system("rotz_sphere")
    with PyBulletEnv(system) as env:
        assert isinstance(env, TorquePlant)
    plant = CQDCPlant(system)
    assert isinstance(plant, Plant) and not isinstance(plant, TorquePlant)
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79))
    with pytest.raises(ValueError, match="no controller"):
        run_loop(mpc, plant, 0.2, controller=make_controller("contact", system), pd=JointPD())
    with PyBulletEnv(system) as env, pytest.raises(ValueError, match="needs a low-level"):
        run_loop(mpc, env, 0.2)


def test_series_hold_whole_rows_after_every_chunk(tmp_path) -> None:
    writer = SeriesWriter(tmp_path, chunk_rows=100)
    for k in range(250):
        writer.append(0.01 * k, q=np.full(3, k), f=np.eye(2) * k)
    # Without close(): the two full chunks are on disk, a valid file of whole rows.
    rows = read_series(tmp_path / "timeseries.npy")
    assert rows["t"].size == 200 and rows["q"].shape == (200, 3) and rows["f"].shape == (200, 2, 2)
    np.testing.assert_array_equal(rows["q"][:, 0], np.arange(200))
    writer.close()
    assert np.load(tmp_path / "timeseries.npy").shape == (250,)
    assert sum(chunk.size for chunk in iter_series(tmp_path / "timeseries.npy", rows=60)) == 250
    with pytest.raises(ValueError, match="shapes differ"):
        writer.append(3.0, q=np.zeros(2), f=np.zeros((2, 2)))


def test_the_cqdc_plant_run_writes_one_row_per_mpc_step(tmp_path) -> None:
    metrics = execute(RunConfig(plant="cqdc", duration=0.5), tmp_path)
    assert metrics["status"] == "ok" and metrics["simulated_s"] == pytest.approx(0.5)
    series = read_series(tmp_path / "timeseries.npy")
    np.testing.assert_allclose(series["t"], 0.1 * np.arange(1, 6))
    assert read_series(tmp_path / "plans.npy")["t"].size == 5
    assert metrics["rotation_rad"] > 0.0


def test_the_one_loop_on_the_cqdc_plant_is_run_closed_loop() -> None:
    """`run_closed_loop`'s states are those `execute` records on the CQDC plant, bit for bit."""
    system = cq.load_system("rotz_sphere")
    log = cq.run_closed_loop(cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79)),
                             CQDCPlant(system), 5)
    recorder = SeriesWriter(None)
    run_loop(cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79)), CQDCPlant(system), 0.5,
             recorder=recorder)
    np.testing.assert_array_equal(recorder.arrays()["q"], log.q[1:])


def test_interrupting_a_run_keeps_whole_rows_and_its_metrics(tmp_path) -> None:
    """Ctrl-C (a KeyboardInterrupt in the loop) ends the run as "interrupted"."""
    def interrupt(obs, plan, target) -> None:
        if obs.t >= 0.3 - 1e-9:
            raise KeyboardInterrupt

    metrics = execute(RunConfig(duration=2.0), tmp_path, on_tick=interrupt)
    assert metrics["status"] == "interrupted" and "t = 0.30 s" in metrics["reason"]
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "interrupted"
    series = read_series(tmp_path / "timeseries.npy")
    assert series["t"].size == 30 and series["t"][-1] == pytest.approx(0.3)
    assert "rotation_rad" in metrics


def test_typed_settings_reach_the_run() -> None:
    """`RunConfig.contact` and `pd` are passed on (the contact controller's feed-forward
    switched off), and settings for the wrong controller are refused."""
    for contact, on in ((None, True), (ContactControllerParams(feedforward=False), False)):
        feedforward = []
        execute(RunConfig(duration=0.2, contact=contact, pd=JointPDParams(prediction="contact")),
                on_tick=lambda obs, plan, target: feedforward.append(np.abs(target.tau_ff).max()))
        assert len(feedforward) == 20 and (max(feedforward) > 0.0) == on
    with pytest.raises(ValueError, match="takes none"):
        RunConfig(controller="ff-pos", contact=ContactControllerParams()).validate()
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        RunConfig(seed=-1).validate()


def test_bad_run_values_are_refused_before_the_run() -> None:
    """NaN durations failed deep in the loop ('cannot convert float NaN to integer'); a
    NaN rate or goal and a negative noise ran to the end."""
    for field, value, message in (("duration", float("nan"), "duration must be positive and finite"),
                                  ("duration", 0.0, "duration must be positive and finite"),
                                  ("rate", float("inf"), "rate must be finite"),
                                  ("goal_angle", float("nan"), "goal_angle must be finite"),
                                  ("posture_noise", float("nan"), "posture_noise must be >= 0")):
        with pytest.raises(ValueError, match=message):
            RunConfig(**{field: value}).validate()


def test_bad_plant_and_controller_settings_are_refused() -> None:
    """Negative or NaN PyBullet settings and controller parameters ran (a zero time step
    divided by zero, a NaN one failed converting to an integer); an unknown PyBullet
    setting was a TypeError without the valid names."""
    for bullet, message in (({"time_step": 0.0}, "PyBulletSettings.time_step must be positive"),
                            ({"torque_limit": -1.0}, "PyBulletSettings.torque_limit must be positive"),
                            ({"tactile_noise": float("nan")}, "PyBulletSettings.tactile_noise must be >= 0"),
                            ({"friction": "abc"}, "PyBulletSettings.friction must be a number")):
        with pytest.raises(ValueError, match=message):
            replace(RUN_BULLET, **bullet)
    for params, message in (({"w_F": float("nan")}, "w_F must be >= 0 and finite"),
                            ({"max_offset": -1.0}, "max_offset must be positive"),
                            ({"contact_distance": 0.0}, "contact_distance must be positive")):
        with pytest.raises(ValueError, match=message):
            make_controller("contact", cq.load_system("rotz_sphere"), **params)


def test_the_mpc_replans_at_the_run_s_period(tmp_path) -> None:
    execute(RunConfig(duration=0.2, mpc_period=0.02), tmp_path)
    times = read_series(tmp_path / "plans.npy")["t"]
    np.testing.assert_allclose(np.diff(times), 0.02, atol=1e-12)
    for period, plant in ((0.025, "pybullet"), (0.0, "pybullet"), (float("nan"), "pybullet"),
                          (0.1, "cqdc")):
        with pytest.raises(ValueError, match="mpc_period"):
            RunConfig(mpc_period=period, plant=plant).validate()

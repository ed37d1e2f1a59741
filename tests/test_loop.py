"""The closed loop on PyBullet: direction of rotation, determinism, failures that stop cleanly."""

from __future__ import annotations

import json

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.control import JointPD, make_controller
from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.loop import Disturbance, run_torque_loop
from crocoddyl_cqdc.recording import SeriesWriter, read_series_csv
from crocoddyl_cqdc.sim.bullet import PyBulletEnv

WALL_CLOCK_KEYS = {"wall_s", "realtime_factor", "timing", "mpc_solve_ms"}


def test_two_seconds_rotate_the_sphere_in_the_commanded_direction(tmp_path) -> None:
    for rate in (0.79, -0.79):
        metrics = execute(RunConfig(duration=2.0, rate=rate, controller="contact"), tmp_path / str(rate))
        assert metrics["status"] == "ok", metrics["reason"]
        assert np.sign(metrics["rotation_rad"]) == np.sign(rate)
        assert abs(metrics["rotation_rad"]) > 0.1, metrics["rotation_rad"]


def test_same_seed_same_metrics(tmp_path) -> None:
    config = RunConfig(duration=0.5, seed=3, tactile_noise=0.1, posture_noise=0.02)
    first = execute(config, tmp_path / "a")
    second = execute(config, tmp_path / "b")
    strip = lambda m: {k: v for k, v in m.items() if k not in WALL_CLOCK_KEYS}  # noqa: E731
    assert json.dumps(strip(first), sort_keys=True) == json.dumps(strip(second), sort_keys=True)
    other = execute(RunConfig(duration=0.5, seed=4, tactile_noise=0.1, posture_noise=0.02))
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
    series = read_series_csv(tmp_path / "timeseries.csv")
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
        outcome = run_torque_loop(mpc, make_controller("open-loop-setpoint", system), JointPD(),
                                  env, 2.0, recorder=recorder)
    assert outcome.status == "mpc_error"
    assert "t = 0.50 s" in outcome.reason
    assert len(recorder) == 50 and outcome.simulated == pytest.approx(0.5)


def test_series_are_flushed_every_simulated_second(tmp_path) -> None:
    writer = SeriesWriter(tmp_path / "series.csv", flush_period=1.0)
    for k in range(250):
        writer.append(0.01 * k, q=np.full(3, k), f=np.eye(2) * k)
    # Without close(): what was flushed at t = 2.0 s is on disk.
    rows = read_series_csv(tmp_path / "series.csv")
    assert rows["t"].size >= 200 and rows["q"].shape[1] == 3 and rows["f"].shape[1] == 4
    writer.close()
    assert read_series_csv(tmp_path / "series.csv")["t"].size == 250
    with pytest.raises(ValueError, match="shapes differ"):
        writer.append(3.0, q=np.zeros(2), f=np.zeros((2, 2)))


def test_the_cqdc_plant_run_writes_one_row_per_mpc_step(tmp_path) -> None:
    metrics = execute(RunConfig(plant="cqdc", duration=0.5), tmp_path)
    assert metrics["status"] == "ok" and metrics["simulated_s"] == pytest.approx(0.5)
    series = read_series_csv(tmp_path / "timeseries.csv")
    np.testing.assert_allclose(series["t"], 0.1 * np.arange(1, 6))
    assert metrics["rotation_rad"] > 0.0


def test_controller_and_pd_parameters_reach_the_run_and_unknown_ones_are_refused() -> None:
    """`RunConfig.controller_params` and `pd` are passed on (the contact controller's
    feed-forward switched off), and a misspelt name is a ValueError listing the valid ones."""
    for params, on in (({}, True), ({"feedforward": False}, False)):
        feedforward = []
        execute(RunConfig(duration=0.2, controller_params=params, pd={"prediction": "contact"}),
                on_tick=lambda obs, plan, target: feedforward.append(np.abs(target.tau_ff).max()))
        assert len(feedforward) == 20 and (max(feedforward) > 0.0) == on
    with pytest.raises(ValueError, match="unknown contact controller parameter.*w_qd"):
        RunConfig(controller_params={"wqd": 1.0}).validate()
    with pytest.raises(ValueError, match="unknown joint PD parameter.*prediction"):
        RunConfig(pd={"predict": "contact"}).validate()
    with pytest.raises(ValueError, match="unknown ff-pos controller parameter.*k_ctrl"):
        RunConfig(controller="ff-pos", controller_params={"w_qd": 1.0}).validate()


def test_bad_run_values_are_refused_before_the_run() -> None:
    """NaN durations failed deep in the loop ('cannot convert float NaN to integer'); a
    NaN rate or goal and a negative noise ran to the end."""
    for field, value, message in (("duration", float("nan"), "duration must be positive and finite"),
                                  ("duration", 0.0, "duration must be positive and finite"),
                                  ("rate", float("inf"), "rate must be finite"),
                                  ("goal_angle", float("nan"), "goal_angle must be finite"),
                                  ("tactile_noise", -0.1, "tactile_noise must be >= 0"),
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
                            ({"frition": 1.0}, "unknown PyBullet parameter.*friction")):
        with pytest.raises(ValueError, match=message):
            RunConfig(bullet=bullet).validate()
    for params, message in (({"w_F": float("nan")}, "w_F must be >= 0 and finite"),
                            ({"max_offset": -1.0}, "max_offset must be positive"),
                            ({"contact_distance": 0.0}, "contact_distance must be positive")):
        with pytest.raises(ValueError, match=message):
            make_controller("contact", cq.load_system("rotz_sphere"), **params)

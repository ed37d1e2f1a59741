"""The free sphere in PyBullet: the closed loop keeps it under the hand and turns it.

Seed 0, 3 s of simulated time, contact controller, default PyBullet settings:
the sphere's centre stays near its start and the SO(3) goal's error (a
quarter turn about the vertical) falls (what the run measures:
docs/plan-plant.md, the saturated springs' section). The bounds leave a
margin; a regression that drops the sphere (the robustness study's 3 cm) or
stops the rotation fails them.
"""

from __future__ import annotations

import numpy as np
import pytest

from crocoddyl_cqdc import metrics
from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.recording import read_series
from crocoddyl_cqdc.experiments.run import (NoisyStateMPC, configuration_noise, make_task,
                                            measurement)
from crocoddyl_cqdc.systems import load_system


@pytest.fixture(scope="module")
def goal_run(tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("free_sphere_goal")
    config = RunConfig(system="free_sphere", task="goal", controller="contact", duration=3.0)
    result = execute(config, out)
    log = read_series(out / "timeseries.npy")
    return {"config": config, "metrics": result, "t": log["t"], "q": log["q"]}


def test_free_sphere_stays_under_the_hand(goal_run: dict) -> None:
    result = goal_run["metrics"]
    assert result["status"] == "ok", result["reason"]
    assert result["simulated_s"] == pytest.approx(3.0)
    assert result["position_error_m"]["max"] < 0.025


def test_free_sphere_turns_towards_its_goal(goal_run: dict) -> None:
    system = load_system("free_sphere")
    task = make_task(system, goal_run["config"])
    times, qs = goal_run["t"], goal_run["q"]
    errors, _ = metrics.tracking_errors(system, qs, times, task.targets)
    assert errors[0] == pytest.approx(np.pi / 2, abs=0.05)
    last_second = errors[times > times[-1] - 1.0]
    assert last_second.mean() < errors[0] - 0.3  # at least 0.3 rad of the quarter turn done


def test_noise_target_mpc_perturbs_only_the_mpc_state() -> None:
    system = load_system("free_sphere")
    calls: list[np.ndarray] = []

    class Recorder:
        system = "recorded"

        def step(self, q: np.ndarray, t: float) -> str:
            calls.append(q)
            return "plan"

    noisy = NoisyStateMPC(Recorder(), configuration_noise(system, 1.0, np.random.default_rng(0)))
    assert noisy.system == "recorded"  # everything but step is the MPC's own
    q0 = system.q0.copy()
    assert noisy.step(q0, 0.0) == "plan"
    np.testing.assert_array_equal(q0, system.q0)  # the caller's q is not modified
    seen = calls[0]
    assert 0.0 < np.abs(seen[system.hand_q] - q0[system.hand_q]).max() < 0.2
    assert 0.0 < np.linalg.norm(seen[:3] - q0[:3]) < 0.01
    assert np.linalg.norm(seen[3:7]) == pytest.approx(1.0)
    assert measurement(system, 0.0, np.random.default_rng(0)) is None
    with pytest.raises(ValueError, match="noise_target"):
        RunConfig(system="free_sphere", noise_target="controller").validate()

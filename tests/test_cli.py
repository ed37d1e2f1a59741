"""The `cqdc` command as a user meets it: help, one-line errors, a short run."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

REQUIRED = ("rotation_speed_rad_s", "avg_slippage", "avg_joint_speed_rad_s", "contact_events",
            "mpc_solve_ms", "peak_torque_nm", "realtime_factor", "status")


def cqdc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    # -P: the source tree (the cwd of pytest) must not shadow the installed package.
    return subprocess.run([sys.executable, "-P", "-m", "crocoddyl_cqdc.cli", *args], capture_output=True,
                          text=True, timeout=600, cwd=cwd)


@pytest.mark.parametrize("command", [[], ["run"], ["demo"], ["view"], ["systems"], ["bench"],
                                     ["experiment"], ["experiment", "table1"],
                                     ["experiment", "kappa"], ["experiment", "gaiting"],
                                     ["experiment", "robustness"]])
def test_every_subcommand_has_help(command: list[str]) -> None:
    result = cqdc(*command, "--help")
    assert result.returncode == 0, result.stderr
    assert "usage: cqdc" in result.stdout


@pytest.mark.parametrize("args, valid", [
    (["run", "rotz_banana"], "rotz_sphere, rotz_cuboid, rotz_valve, free_sphere"),
    (["run", "rotz_sphere", "--controller", "pid"], "contact"),
    (["run", "rotz_sphere", "--plant", "mujoco"], "pybullet, cqdc"),
    (["demo", "cube"], "rotz_cuboid"),
    (["experiment", "fig9"], "table1, kappa, gaiting, complex, robustness"),
    (["experiment", "table1", "--controllers", "pid"], "ff-torque"),
    (["run", "rotz_sphere", "--set", "wqd=5"], "w_qd"),
    (["run", "rotz_sphere", "--set", "w_qd"], "NAME=VALUE"),
    (["run", "free_sphere", "--mpc", "th_stp=1"], "th_stop"),
    (["run", "free_sphere", "--mpc", "th_stop=-1"], "MPCConfig.th_stop"),
    (["run", "free_sphere", "--mpc", "iterations"], "NAME=VALUE"),
])
def test_unknown_names_are_one_line_errors(args: list[str], valid: str) -> None:
    result = cqdc(*args)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and valid in lines[0], result.stderr


def test_systems_lists_sizes_and_parameters() -> None:
    result = cqdc("systems")
    assert result.returncode == 0
    assert "free_sphere: Free, nq = 23, nv = 22, nu = 16" in result.stdout
    assert "friction 1" in result.stdout


def test_run_writes_metrics_and_series(tmp_path: Path) -> None:
    result = cqdc("run", "rotz_sphere", "--duration", "0.3", "--pd-prediction", "contact",
                  "--mpc", "iterations=2", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr[-2000:]
    assert "rotation speed" in result.stdout and "real-time factor" in result.stdout
    if metrics_kernel := json.loads((tmp_path / "run" / "metrics.json").read_text())["blas_kernel"]:
        assert re.search(rf"BLAS kernel\s+{metrics_kernel} ", result.stdout)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert all(key in metrics for key in REQUIRED)
    assert metrics["config"]["pd"]["prediction"] == "contact"
    assert metrics["config"]["mpc"]["iterations"] == 2 and metrics["mpc_config"]["iterations"] == 2
    assert metrics["mpc_config"]["horizon"] == 10 and metrics["mpc_config"]["th_stop"] is None
    # the controller's parameters as run: the plant's torque limit, the sphere's paper form
    assert metrics["controller_params"]["torque_limit"] == 0.7
    assert metrics["controller_params"]["qd_anchor"] is False
    assert "controller settings" not in result.stdout  # the sphere runs the defaults
    assert 1.0 <= metrics["mpc_iterations"]["mean"] <= metrics["mpc_iterations"]["max"] <= 2.0
    assert set(metrics["mpc_solve_ms"]) == {"p50", "p95"}
    assert "blas_kernel" in metrics  # what the run repeats bit for bit on
    assert (tmp_path / "run" / "timeseries.npy").stat().st_size > 0


def test_run_prints_the_valves_own_controller_settings(tmp_path: Path) -> None:
    result = cqdc("run", "rotz_valve", "--duration", "0.2", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr[-2000:]
    assert re.search(r"controller settings\s+qd_reference=setpoint, qd_anchor=True", result.stdout)


def test_view_without_a_replay_is_a_usage_error(tmp_path: Path) -> None:
    result = cqdc("view", str(tmp_path))
    assert result.returncode == 2 and "no replay.html" in result.stderr


@pytest.mark.parametrize("task, expected", [(["--task=yaw"], "yaw"), (["--task", "yaw"], "yaw"),
                                            ([], "goal")])
def test_demo_on_the_free_sphere_defaults_to_the_goal_task(tmp_path: Path, task: list[str],
                                                          expected: str) -> None:
    """An explicit task is kept in either spelling (``--task=yaw`` was turned into goal)."""
    result = cqdc("demo", "free_sphere", *task, "--plant", "cqdc", "--duration", "0.2",
                  "--out", str(tmp_path / "demo"))
    assert result.returncode == 0, result.stderr[-2000:]
    metrics = json.loads((tmp_path / "demo" / "metrics.json").read_text())
    assert metrics["config"]["task"] == expected

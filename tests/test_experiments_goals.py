"""The SO(3) goal benchmark (`cqdc experiment goals`): its goals, its files, its resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from crocoddyl_cqdc.cli.command import main
from crocoddyl_cqdc.experiments.goals import draw_goals


def test_the_goals_are_seeded_unit_axes_within_the_angle() -> None:
    goals = draw_goals(50, np.deg2rad(135.0))
    assert goals == draw_goals(50, np.deg2rad(135.0))  # the same draw every time
    axes = np.array([axis for axis, _ in goals])
    angles = np.array([angle for _, angle in goals])
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)
    assert angles.min() >= 0.0 and angles.max() <= np.deg2rad(135.0)
    assert angles.max() > np.deg2rad(100.0)  # spread over the range, not clustered


def test_a_short_benchmark_writes_as_it_goes_and_resumes(tmp_path: Path, capsys) -> None:
    out = tmp_path / "goals"
    args = ["experiment", "goals", "--goals", "2", "--duration", "0.3", "--out", str(out)]
    assert main(args) == 0
    lines = (out / "goals.jsonl").read_text().splitlines()
    assert len(lines) == 2 and [json.loads(line)["seed"] for line in lines] == [0, 1]
    summary = json.loads((out / "goals.json").read_text())
    assert summary["goals"] == 2 and 0.0 <= summary["success_rate"] <= 1.0
    assert "success (10 deg, 3 cm, held 1 s)" in (out / "goals.md").read_text()
    assert main(args) == 0  # resumed: nothing run again
    assert len((out / "goals.jsonl").read_text().splitlines()) == 2
    capsys.readouterr()
    assert main(args + ["--first-seed", "100"]) == 2  # other seeds into the same folder
    assert "another seed or angle" in capsys.readouterr().err


def test_mpc_changes_are_run_recorded_and_kept_apart(tmp_path: Path, capsys) -> None:
    """``--mpc NAME=VALUE`` sets the MPC's fields for every goal and is recorded in each line
    and in the command; a folder of other changes is not resumed into, and an unknown field
    is a one-line usage error before anything is written."""
    out = tmp_path / "goals"
    args = ["experiment", "goals", "--goals", "1", "--duration", "0.2", "--out", str(out),
            "--mpc", "iterations=1"]
    assert main(args) == 0
    entry = json.loads((out / "goals.jsonl").read_text())
    assert entry["mpc_changes"] == {"iterations": 1}
    assert "--mpc iterations=1" in (out / "goals.md").read_text()
    capsys.readouterr()
    assert main(args[:-1] + ["iterations=2"]) == 2
    assert "--mpc" in capsys.readouterr().err
    fresh = tmp_path / "unknown"
    assert main(["experiment", "goals", "--goals", "1", "--out", str(fresh),
                 "--mpc", "no_such_field=1"]) == 2
    assert "no_such_field" in capsys.readouterr().err and not fresh.exists()


def test_the_replanning_period_is_run_recorded_and_kept_apart(tmp_path: Path, capsys) -> None:
    """``--mpc-period`` replans every goal's run at that period, recorded in each line and
    in the command; a folder replanned at another period is not resumed into, and a period
    the controller's ticks do not divide is a usage error before anything is written."""
    out = tmp_path / "goals"
    args = ["experiment", "goals", "--goals", "1", "--duration", "0.2", "--out", str(out),
            "--mpc-period", "0.02"]
    assert main(args) == 0
    assert json.loads((out / "goals.jsonl").read_text())["mpc_period"] == 0.02
    assert "--mpc-period 0.02" in (out / "goals.md").read_text()
    capsys.readouterr()
    assert main(args[:-2]) == 2
    assert "--mpc-period 0.05" in capsys.readouterr().err
    fresh = tmp_path / "odd"
    assert main(["experiment", "goals", "--goals", "1", "--out", str(fresh),
                 "--mpc-period", "0.025"]) == 2
    assert "mpc_period" in capsys.readouterr().err and not fresh.exists()

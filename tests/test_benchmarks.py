"""The profiling replay saves the MPC's plans once and replays them through the model; the
version comparison's workers time this version and refuse what they cannot compare."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "benchmarks" / "profile_node.py"


def test_profile_node_saves_then_replays_the_plans(tmp_path: Path) -> None:
    plans = tmp_path / "plans.npz"
    made = subprocess.run([sys.executable, str(SCRIPT), "rotz_sphere", "--plans", str(plans)],
                          capture_output=True, text=True, timeout=300)
    assert made.returncode == 0, made.stderr[-2000:]
    saved = np.load(plans)
    assert saved["xs"].shape[1:] == (11, 17) and saved["us"].shape[1:] == (10, 16)
    replayed = subprocess.run([sys.executable, str(SCRIPT), "rotz_sphere", "--plans", str(plans),
                               "--nodes", "30"], capture_output=True, text=True, timeout=300)
    assert replayed.returncode == 0, replayed.stderr[-2000:]
    assert "replayed 3 plans (30 nodes) of rotz_sphere" in replayed.stdout


COMPARE = SCRIPT.parent / "compare_versions.py"


def _worker(*args: str) -> dict:
    done = subprocess.run([sys.executable, str(COMPARE), "--worker", *args, "--expect", ""],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_compare_versions_workers_time_this_version(tmp_path: Path) -> None:
    plans = tmp_path / "plans.npz"
    assert _worker("plans", "rotz_sphere", str(plans)) == {"plans": 200}
    node = _worker("node", "rotz_sphere", str(plans))
    assert node["node_us"] == pytest.approx(node["calc_us"] + node["calcDiff_us"])
    assert 0 < node["calc_us"] < 1e5 and 1 < node["newton_iterations_mean"] < 50
    step = _worker("step", "rotz_sphere", "3")
    assert step["iterations"] == 1 and step["step_median_hz"] == pytest.approx(1e3 / step["step_median_ms"])


def test_compare_versions_refuses_an_unbuilt_baseline_and_a_wrong_import(tmp_path: Path) -> None:
    (tmp_path / "crocoddyl_cqdc").mkdir()
    done = subprocess.run([sys.executable, str(COMPARE), "--baseline", str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and "has no built extension" in done.stderr
    # A worker told to expect another version's package refuses the one it imported.
    wrong = subprocess.run([sys.executable, str(COMPARE), "--worker", "step", "rotz_sphere", "1",
                            "--expect", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert wrong.returncode != 0 and "expected the package under" in wrong.stderr


def test_compare_versions_ratios_are_round_by_round() -> None:
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        from compare_versions import ratios
    finally:
        sys.path.remove(str(SCRIPT.parent))
    r = ratios([1.0, 2.0, 6.0], [2.0, 2.0, 3.0])
    assert r == {"current_median": 2.0, "baseline_median": 2.0, "ratio_median": 1.0,
                 "ratio_min": 0.5, "ratio_max": 2.0}

"""The profiling replay saves the MPC's plans once and replays them through the model."""

import subprocess
import sys
from pathlib import Path

import numpy as np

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

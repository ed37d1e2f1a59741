#!/usr/bin/env python3
"""Fingerprints of short closed-loop runs, to show that a change keeps results bit for bit.

Runs every system with every controller in PyBullet (and each system on the CQDC
plant) through `cqdc run`, and writes per run the sha256 of its state series and
its main metrics to ``OUT/fingerprints.json``, as it goes. Run it on two builds and
compare the files: equal hashes mean the same runs.

    python scripts/fingerprint_runs.py OUT [--duration 3] [--seeds 0 1]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

SYSTEMS = ("rotz_sphere", "rotz_cuboid", "rotz_valve", "free_sphere")
CONTROLLERS = ("contact", "open-loop", "open-loop-setpoint", "ff-torque", "ff-pos")
KEPT = ("status", "rotation_rad", "avg_slippage", "avg_joint_speed_rad_s", "contact_events",
        "fingertip_force_n", "orientation_error_rad", "position_error_m", "peak_torque_nm",
        "rms_torque_nm")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="folder of the runs and of fingerprints.json")
    parser.add_argument("--duration", default="3", help="simulated seconds of each run")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1], help="the seeds")
    args = parser.parse_args()
    runs = [(s, c, "pybullet", seed) for s in SYSTEMS for c in CONTROLLERS for seed in args.seeds]
    runs += [(s, "contact", "cqdc", args.seeds[0]) for s in SYSTEMS]
    result: dict[str, dict] = {}
    args.out.mkdir(parents=True, exist_ok=True)
    for system, controller, plant, seed in runs:
        folder = args.out / f"{system}-{controller}-{plant}-{seed}"
        command = [sys.executable, "-m", "crocoddyl_cqdc.cli", "run", system, "--controller",
                   controller, "--plant", plant, "--duration", args.duration, "--seed", str(seed),
                   "--out", str(folder)]
        if system == "free_sphere":
            command += ["--task", "goal"]
        subprocess.run(command, capture_output=True, text=True, check=True)
        metrics = json.loads((folder / "metrics.json").read_text())
        states = np.ascontiguousarray(np.load(folder / "timeseries.npy")["q"])
        result[f"{system}/{controller}/{plant}/{seed}"] = {
            "q_sha256": hashlib.sha256(states.tobytes()).hexdigest(),
            "metrics": {key: metrics.get(key) for key in KEPT}}
        (args.out / "fingerprints.json").write_text(json.dumps(result, indent=1, sort_keys=True))
        print(system, controller, plant, seed, result[f"{system}/{controller}/{plant}/{seed}"]["q_sha256"][:16],
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Valve on a hinge (rotz_valve): fingers that push the capsule and step over it.

The valve's finger reset reference is part of its system specification: each
finger oscillates between a posture below the capsule and one at its level
(`default_hand_reference`), which lets the MPC find side pushes and steps
over the valve within a 1 s horizon. Its contact controller starts each
plan's joint reference on the plan's set-point (`SceneSpec.contact`,
`ContactControllerParams.qd_anchor`). This demo prints that reference, runs
the closed loop in PyBullet and writes the replay and the gaiting plot.

    python demos/valve.py [--duration 20] [--out runs/demo-valve]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.experiments.run import write_views
from crocoddyl_cqdc.planning import default_hand_reference


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("runs/demo-valve"))
    args = parser.parse_args()

    system = cq.load_system("rotz_valve")
    reference = default_hand_reference(system, h=system.spec.mpc.h)
    times = np.arange(0.0, 10.0, 2.5)
    joint = system.fingers["index"][1]  # the index finger's second joint
    print("index joint 1 of the reset reference at t =", times, "s:",
          reference(system.q0, times)[:, joint].round(2))

    metrics = execute(RunConfig(system="rotz_valve", duration=args.duration), args.out)
    turns = metrics["rotation_rad"] / (2 * np.pi)
    print(f"valve: {turns:.2f} turns in {metrics['simulated_s']:.1f} s ({metrics['status']}); "
          "contact makes/breaks: " + ", ".join(
              f"{finger} {e['makes']}/{e['breaks']}" for finger, e in metrics["contact_events"].items()))
    for path in write_views(args.out):
        print(f"wrote {path}")


if __name__ == "__main__":
    main()

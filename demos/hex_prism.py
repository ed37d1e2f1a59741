"""A hexagonal prism on a hinge: an object nobody tuned for, from its scene file alone.

``crocoddyl_cqdc/scenes/hex_prism.toml`` gives a convex mesh (12 vertices), its mass (the
inertia is the solid's) and its pose; the start posture is chosen for it. Every seed is one
10 s run of the contact controller in PyBullet at the default yaw rate: the rotation speed,
the slippage and how much of the planned rotation and squeeze the plant delivered.

    python demos/hex_prism.py [--seeds 10] [--first-seed 0] [--duration 10] [--out runs/demo-hex_prism]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from crocoddyl_cqdc.experiments import RunConfig, execute

SCENE = "hex_prism"  # or the path of any scene file


def agreement(metrics: dict) -> tuple[float, float]:
    """The medians of plant/plan rotation and measured/planned force in contact."""
    motion, force = metrics["agreement"]["motion"], metrics["agreement"]["force"]
    return motion["rotation_ratio"]["median"], force["in_contact_ratio"]["median"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3, help="runs, seeds FIRST, FIRST + 1, ...")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the first seed (100: the seeds nothing was tuned on)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("runs/demo-hex_prism"))
    args = parser.parse_args()

    print("seed  status  rotation [rad/s]  slippage [m^2/s^2]  plant/plan rotation  "
          "measured/planned force")
    speeds = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        metrics = execute(RunConfig(system=SCENE, duration=args.duration, seed=seed),
                          args.out / f"seed{seed}")
        rotation, force = agreement(metrics)
        speeds.append(metrics["rotation_speed_rad_s"])
        print(f"{seed:4d}  {metrics['status']:>6}  {speeds[-1]:16.3f}  "
              f"{metrics['avg_slippage']:18.2e}  {rotation:19.2f}  {force:22.3f}")
    print(f"rotation speed {np.mean(speeds):.3f} +- {np.std(speeds):.3f} rad/s over "
          f"{args.seeds} seeds; {sum(s >= 0.2 for s in speeds)} at 0.2 rad/s or more")
    print(f"run folders under {args.out}/ (cqdc view {args.out / 'seed0'})")


if __name__ == "__main__":
    main()

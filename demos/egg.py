"""An egg free on the table, turned a quarter turn: an object nobody tuned for.

``crocoddyl_cqdc/scenes/egg.toml`` gives a convex mesh (194 vertices), its mass (the
inertia is the solid's) and its pose; its task, an SO(3) goal 90 degrees about the
vertical, is the default of a free object, and the start posture is chosen for it. Every
seed is one run of the contact controller in PyBullet: when (if) the orientation first
comes within 10 degrees of the goal, the error at the end, the slippage and how much of
the planned motion and squeeze the plant delivered.

    python demos/egg.py [--seeds 10] [--duration 30] [--out runs/demo-egg]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pinocchio as pin

from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.experiments.run import object_targets
from crocoddyl_cqdc.systems import load_system

SCENE = "egg"  # or the path of any scene file
TOLERANCE = np.radians(10.0)


def time_to_goal(out: Path, config: RunConfig) -> float | None:
    """The first time [s] the object's orientation is within `TOLERANCE` of its goal."""
    system = load_system(config.system)
    series = np.load(out / "timeseries.npy")
    targets = object_targets(system, config, series["t"])
    for t, q, target in zip(series["t"], series["q"], targets):
        now = pin.Quaternion(q[system.object_q[3:]]).normalized()
        goal = pin.Quaternion(target[3:]).normalized()
        if now.angularDistance(goal) <= TOLERANCE:
            return float(t)
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3, help="runs, seeds FIRST, FIRST + 1, ...")
    parser.add_argument("--first-seed", type=int, default=0,
                        help="the first seed (100: the seeds nothing was tuned on)")
    parser.add_argument("--duration", type=float, default=30.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("runs/demo-egg"))
    args = parser.parse_args()

    print("seed  status  within 10 deg at [s]  final error [deg]  slippage [m^2/s^2]  "
          "plant/plan rotation  measured/planned force")
    reached = 0
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        config = RunConfig(system=SCENE, task="goal", duration=args.duration, seed=seed)
        out = args.out / f"seed{seed}"
        metrics = execute(config, out)
        when = time_to_goal(out, config)
        reached += when is not None
        agreement = metrics["agreement"]
        print(f"{seed:4d}  {metrics['status']:>6}  {'-' if when is None else f'{when:.1f}':>20}  "
              f"{np.degrees(metrics['orientation_error_rad']['final']):17.1f}  "
              f"{metrics['avg_slippage']:18.2e}  "
              f"{agreement['motion']['rotation_ratio']['median']:19.2f}  "
              f"{agreement['force']['in_contact_ratio']['median']:22.3f}")
    print(f"within 10 degrees of the goal in {args.duration:g} s: {reached} of {args.seeds} seeds")
    print(f"run folders under {args.out}/ (cqdc view {args.out / 'seed0'})")


if __name__ == "__main__":
    main()

"""Free sphere on a table (free_sphere): an SO(3) goal held under disturbances.

The object has a free-flyer joint (its configuration carries a unit
quaternion; the model integrates on the Lie group). The MPC holds a goal
orientation 90 degrees about the vertical (`GoalPose`) while a push hits the
object and another the ring finger, with and without the contact controller.

    python demos/free_sphere.py [--duration 12] [--out runs/demo-free]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.experiments.complex import disturbances
from crocoddyl_cqdc.experiments.run import write_views


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=12.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("runs/demo-free"))
    args = parser.parse_args()

    # The Fig. 8 experiment's pushes (`cqdc experiment complex`): the object at
    # 2.0-2.5 s, the ring finger at 10.0-10.5 s (those that start within the run).
    pushes = disturbances(args.duration)
    for controller in ("contact", "open-loop-setpoint"):
        out = args.out / controller
        metrics = execute(RunConfig(system="free_sphere", controller=controller, task="goal",
                                    duration=args.duration, disturbances=pushes), out)
        error = metrics["orientation_error_rad"]
        print(f"{controller:>18}: orientation error mean {error['mean']:.3f}, final "
              f"{error['final']:.3f} rad; position error mean "
              f"{1e3 * metrics['position_error_m']['mean']:.1f} mm ({metrics['status']})")
        write_views(out)
    print(f"replays and tracking-error plots under {args.out}/")


if __name__ == "__main__":
    main()

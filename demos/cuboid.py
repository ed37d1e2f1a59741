"""Cuboid on a hinge (rotz_cuboid): the same plans executed by each low-level controller.

A run is one `RunConfig`; `execute` builds the MPC, the controller and the
PyBullet plant, writes the run folder (metrics, time series) and returns its
metrics. The seed draws the start-posture perturbation and the sensor noise.

    python demos/cuboid.py [--duration 5] [--out runs/demo-cuboid]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from crocoddyl_cqdc.experiments import RunConfig, execute

CONTROLLERS = ("contact", "open-loop-setpoint", "ff-torque")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=Path("runs/demo-cuboid"))
    args = parser.parse_args()

    print(f"{'controller':>20}  rotation [rad/s]  slippage [m^2/s^2]  peak torque [N m]")
    for controller in CONTROLLERS:
        metrics = execute(RunConfig(system="rotz_cuboid", controller=controller,
                                    duration=args.duration), args.out / controller)
        print(f"{controller:>20}  {metrics['rotation_speed_rad_s']:16.3f}  "
              f"{metrics['avg_slippage']:18.2e}  {metrics['peak_torque_nm']:17.2f}")
    print(f"run folders under {args.out}/ (open one with: cqdc view {args.out / CONTROLLERS[0]})")


if __name__ == "__main__":
    main()

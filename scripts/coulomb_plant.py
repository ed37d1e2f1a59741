"""Is the relaxation's boundary layer what PyBullet's contacts take from the plans?

Closed loops on the CQDC plant (yaw task, 20 s, the run's seeded start), with the MPC's
model and the plant's each either the convex step or the step under Coulomb's law
(`ActionModelCQDC.coulomb_iterations`, whose sliding pairs touch as a rigid plant's do).
A convex plan that still turns the object on the Coulomb plant loses little to the
boundary layer. Prints the object's rotation about the vertical (`metrics.object_yaw`).

    python scripts/coulomb_plant.py [--systems free_sphere rotz_sphere] [--seeds 0 100 101]
        [--iterations 3]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from crocoddyl_cqdc.experiments.run import RunConfig, make_task, start_configuration  # noqa: E402
from crocoddyl_cqdc.loop import run_loop  # noqa: E402
from crocoddyl_cqdc.metrics import object_yaw  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC, default_config  # noqa: E402
from crocoddyl_cqdc.recording import SeriesWriter  # noqa: E402
from crocoddyl_cqdc.sim import CQDCPlant  # noqa: E402
from crocoddyl_cqdc.systems import load_system  # noqa: E402

DURATION = 20.0


def loop(name: str, seed: int, planner: int, plant_iterations: int) -> tuple[float, float]:
    """(rotation [rad/s], the free object's final distance from its start [m])."""
    system = load_system(name)
    config = RunConfig(system=name, task="yaw", seed=seed, duration=DURATION)
    mpc = ContactImplicitMPC(system, make_task(system, config).reference,
                             config=default_config(system, coulomb_iterations=planner))
    plant = CQDCPlant(system, h=mpc.config.h)
    plant.model.coulomb_iterations = plant_iterations
    q0 = start_configuration(system, config, np.random.default_rng(seed))
    recorder = SeriesWriter(None)
    run_loop(mpc, plant, DURATION, q0=q0, recorder=recorder)
    qs = recorder.arrays()["q"]
    offset = (np.linalg.norm(qs[-1, system.object_q[:3]] - q0[system.object_q[:3]])
              if system.free_object else 0.0)
    yaw = object_yaw(system, qs)
    return float(yaw[-1] - yaw[0]) / DURATION, float(offset)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--systems", nargs="+", default=["free_sphere", "rotz_sphere"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 100, 101])
    parser.add_argument("--iterations", type=int, default=3)
    args = parser.parse_args()
    n = args.iterations
    for name in args.systems:
        for planner, plant in ((0, 0), (0, n), (n, n), (n, 0)):
            rows = [loop(name, seed, planner, plant) for seed in args.seeds]
            rates = " ".join(f"{rate:.3f}" for rate, _ in rows)
            offsets = " ".join(f"{100 * offset:.1f}" for _, offset in rows)
            print(f"{name}: MPC {'Coulomb' if planner else 'convex':7s} plant "
                  f"{'Coulomb' if plant else 'convex':7s} rad/s {rates}  (seeds "
                  f"{' '.join(map(str, args.seeds))}; object off its start [cm]: {offsets})",
                  flush=True)


if __name__ == "__main__":
    main()

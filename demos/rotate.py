"""Rotate an object in the Allegro hand: the main job of crocoddyl-cqdc.

The contact-implicit MPC (BoxDDP over the CQDC model, kappa = 100) runs in
closed loop with the CQDC model as the plant (kappa = 1e4) for 20 s, from the
system's start configuration, with a commanded object yaw rate. No contact
sequence is given: the finger gaiting comes out of the optimizer. It prints
the metrics of the run and writes, under ``--out``:

- ``metrics.json``: rotation speed, finger contact events, solve times;
- ``log.npz``: the run's arrays (configurations, inputs, distances, forces);
- ``replay.html``: a Meshcat replay that opens in a browser, offline.

    python demos/rotate.py [--system rotz_sphere] [--steps 200] [--rate 0.79] [--out results/rotate]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.metrics import drift, summary
from crocoddyl_cqdc.viz import write_replay


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--system", default="rotz_sphere", choices=cq.SYSTEM_NAMES)
    parser.add_argument("--steps", type=int, default=200, help="MPC steps of 0.1 s")
    parser.add_argument("--rate", type=float, default=0.79, help="commanded yaw rate [rad/s]")
    parser.add_argument("--out", type=Path, default=Path("results/rotate"))
    args = parser.parse_args()

    system = cq.load_system(args.system)
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, args.rate))
    plant = cq.CQDCPlant(system)
    with tqdm(total=args.steps, desc=f"{args.system} MPC", unit="step") as bar:
        log = cq.run_closed_loop(mpc, plant, args.steps, callback=lambda k, r: bar.update())

    metrics = {"system": args.system, "commanded_rate_rad_s": args.rate, "steps": args.steps,
               "plant_kappa": plant.kappa, **summary(system, log)}
    if system.kind == "Free":
        metrics["drift_m"] = drift(system, log)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    np.savez(args.out / "log.npz", **log.to_dict())
    replay = write_replay(system, log.q[:-1], log.times[:-1], args.out / "replay.html",
                          forces=log.forces, contact_points=log.points,
                          title=f"{args.system}: contact-implicit MPC, {args.rate} rad/s")

    print(f"\n{args.system}: {metrics['yaw_total_rad']:.2f} rad in {log.times[-1]:.1f} s, "
          f"mean rate {metrics['mean_rate_rad_s']:.3f} rad/s (commanded {args.rate})")
    print(f"fingers making and breaking contact at least twice: {metrics['fingers_gaiting']}")
    for pair, (makes, breaks) in metrics["contact_makes_breaks"].items():
        print(f"  {pair:>6}: {makes} makes, {breaks} breaks (phi < 3 mm)")
    solve = metrics["solve_time_ms"]
    print(f"MPC step: median {solve['median']:.2f} ms, p95 {solve['p95']:.2f} ms "
          f"({1e3 / solve['median']:.0f} Hz)")
    print(f"wrote {args.out / 'metrics.json'}, {args.out / 'log.npz'} and {replay} (open it in a browser)")


if __name__ == "__main__":
    main()

"""Real-time factor of the closed loop with the contact controller, and where the time goes.

A 10 s ``rotz_sphere`` run (MPC 20 Hz, contact controller 100 Hz, stable PD
and a torque plant at 1 kHz: ``--plant``, PyBullet by default, MuJoCo or Drake
with its extra) on ONE thread: ``OMP_NUM_THREADS=1`` (set here before
anything is imported) and the MPC's default ``MPCConfig.nthreads`` of 1. Reports the loop's
wall time split into its parts (metrics.json's ``timing``: plant, controller,
pd, mpc, python), the real-time factor (simulated / wall seconds, the setup
of the system excluded and included), per-tick costs, and the process's CPU
time: on a shared machine the wall time also counts other processes' use of
the core, while the CPU time does not, so ``realtime_factor_cpu`` (simulated
/ CPU seconds of the loop) is the load-independent figure.

    python benchmarks/bench_loop.py [--plant pybullet] [--duration 10] [--controller contact]
        [--set NAME=VALUE ...] [--pd-set NAME=VALUE ...] [--out results/bench_loop.json]

``--set`` changes a field of the contact controller's settings over the system's, as
``cqdc run --set`` does (e.g. ``--set force_reference=net_wrench`` for its cost a tick);
``--pd-set`` a field of the joint PD's, as ``cqdc run --pd-set`` does (e.g. ``--pd-set
prediction=tactile --pd-set stick=coulomb``).
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="rotz_sphere")
    parser.add_argument("--controller", default="contact")
    parser.add_argument("--plant", default="pybullet",
                        help="the torque plant: pybullet, mujoco or drake (the last two optional "
                             "extras: pip install \".[NAME]\")")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a field of the contact controller's settings (repeatable)")
    parser.add_argument("--pd-set", action="append", default=[], metavar="NAME=VALUE",
                        help="a field of the joint PD's settings (repeatable)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_loop.json"))
    args = parser.parse_args()

    from dataclasses import replace
    from typing import get_type_hints

    from crocoddyl_cqdc.cli.assignments import UsageError, assignments
    from crocoddyl_cqdc.control import CONTROL_DT, ContactControllerParams, JointPDParams
    from crocoddyl_cqdc.experiments import RunConfig, execute
    from crocoddyl_cqdc.experiments.run import with_fields
    from crocoddyl_cqdc.sim.engines import ENGINES, require

    if args.plant not in ENGINES:
        parser.error(f"--plant must be a torque plant, one of {', '.join(ENGINES)}")
    try:
        require(args.plant)
    except ImportError as error:
        parser.exit(2, f"bench_loop.py: {error}\n")
    config = RunConfig(system=args.system, controller=args.controller, plant=args.plant,
                       duration=args.duration, seed=args.seed)
    try:
        changes = assignments(args.set, "--set", get_type_hints(ContactControllerParams))
        if changes and args.controller != "contact":
            raise ValueError("--set changes the contact controller's settings: --controller contact")
        if changes:
            config = replace(config, contact=with_fields(config.contact_params(), changes))
        pd_changes = assignments(args.pd_set, "--pd-set", get_type_hints(JointPDParams))
        config = replace(config, pd=with_fields(config.pd, pd_changes))
    except (UsageError, ValueError) as error:
        parser.exit(2, f"bench_loop.py: {error}\n")
    cpu0, wall0 = time.process_time(), time.perf_counter()
    metrics = execute(config, None)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    timing = metrics["timing"]
    simulated = metrics["simulated_s"]
    loop = timing["total_s"]
    ticks = simulated / CONTROL_DT
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    result = {
        "system": args.system, "controller": args.controller, "plant": args.plant,
        "contact_changes": changes, "pd_changes": pd_changes,
        "duration_s": args.duration,
        "status": metrics["status"], "simulated_s": simulated,
        "threads": {"OMP_NUM_THREADS": os.environ["OMP_NUM_THREADS"], "mpc_nthreads": 1},
        "timing_s": timing,
        "share": {k.removesuffix("_s"): v / loop for k, v in timing.items() if k != "total_s"},
        "per_tick_ms": {"controller": 1e3 * timing["controller_s"] / ticks,
                        "plant_10_steps": 1e3 * timing["plant_s"] / ticks,
                        "pd_10_steps": 1e3 * timing["pd_s"] / ticks,
                        "python": 1e3 * timing["python_s"] / ticks},
        "mpc_step_ms": metrics.get("mpc_solve_ms"),
        "realtime_factor_loop": simulated / loop,
        "realtime_factor_with_setup": simulated / wall,
        "cpu_s_with_setup": cpu,
        "realtime_factor_cpu": simulated / cpu,
        "rotation_speed_rad_s": metrics.get("rotation_speed_rad_s"),
        "load_average": load, "machine": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(json.dumps({k: result[k] for k in ("timing_s", "realtime_factor_loop",
                                             "realtime_factor_with_setup", "realtime_factor_cpu",
                                             "load_average")}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

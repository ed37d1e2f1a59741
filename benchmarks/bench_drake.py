"""The Drake plant beside PyBullet: the plant's own speed, and the closed loop on each.

1. The plant alone: ``rotz_sphere`` grasped (the fingers pressed 0.15 rad
   into the sphere by a stable PD with gravity compensation), ``--steps``
   plant steps; steps per CPU second and the plant's real-time factor
   (simulated / CPU seconds of ``step``), Drake and PyBullet.
2. The closed loop: `experiments.run.execute`'s run (the same seeded start
   posture, task, MPC, controller, joint PD and metrics) on each engine, for
   ``--controllers`` and ``--seeds``, ``--duration`` s of ``--system``:
   rotation speed, slippage, joint speed, the agreement figures
   (`metrics.agreement_figures`) and the real-time factor (simulated / wall
   seconds, and / CPU seconds of the process, which other processes' load
   does not inflate). Both plants have tactile noise 0.05 N (`RUN_BULLET`,
   `RUN_DRAKE`).

Until the plant registry lands in `experiments.run`, the Drake run is built
here from the pieces `execute` uses.

    OMP_NUM_THREADS=1 python benchmarks/bench_drake.py [--duration 10] [--seeds 0 1 2]
        [--controllers contact open-loop] [--out results/bench_drake.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

try:
    from crocoddyl_cqdc.sim.drake_env import DrakeEnv
except ImportError as error:  # an optional extra
    print(error, file=sys.stderr)
    sys.exit(2)

import numpy as np  # noqa: E402

from crocoddyl_cqdc import metrics  # noqa: E402
from crocoddyl_cqdc.control import JointPD, make_controller  # noqa: E402
from crocoddyl_cqdc.experiments.run import (  # noqa: E402
    RUN_BULLET, RUN_DRAKE, RunConfig, make_task, run_metrics, start_configuration)
from crocoddyl_cqdc.loop import run_loop  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC  # noqa: E402
from crocoddyl_cqdc.recording import SeriesWriter  # noqa: E402
from crocoddyl_cqdc.sim.bullet import PyBulletEnv  # noqa: E402
from crocoddyl_cqdc.systems import load_system  # noqa: E402

ENGINES = ("pybullet", "drake")


def make_plant(engine: str, system: Any, seed: int) -> Any:
    if engine == "drake":
        return DrakeEnv(system, RUN_DRAKE, seed=seed)
    return PyBulletEnv(system, RUN_BULLET, seed=seed)


def plant_speed(engine: str, steps: int) -> dict[str, float]:
    """Steps per CPU second of the plant holding a grasp of ``rotz_sphere``."""
    system = load_system("rotz_sphere")
    with make_plant(engine, system, 0) as env:
        obs = env.reset(system.q0)
        target = system.q0[system.hand_q].copy()
        for joint in ("joint_1.0", "joint_5.0", "joint_9.0", "joint_13.0"):
            target[env.hand_joint_names.index(joint)] += 0.15
        kp, kd, dt, cpu = 5.0, 0.05, env.dt, 0.0
        for _ in range(steps):
            M = env.hand_mass_matrix()
            q, v = obs.q[system.hand_q], obs.v[system.hand_v]
            v_next = np.linalg.solve(M / dt + (kd + kp * dt) * np.eye(16),
                                     M @ v / dt + kp * (target - q))
            tau = env.hand_gravity() + kp * (target - q - dt * v_next) - kd * v_next
            start = time.process_time()
            obs = env.step(tau)
            cpu += time.process_time() - start
        touching = int((np.linalg.norm(obs.tactile, axis=1) > 0.5).sum())
    return {"steps": steps, "steps_per_cpu_s": steps / cpu, "realtime_factor_cpu": steps * dt / cpu,
            "fingertips_touching": touching}


def closed_loop(engine: str, config: RunConfig) -> dict[str, Any]:
    """`execute`'s run of ``config`` on ``engine``: its metrics, with its CPU time."""
    rng = np.random.default_rng(config.seed)
    system = load_system(config.system, contacts=config.contacts)
    task = make_task(system, config)
    mpc = ContactImplicitMPC(system, task.reference, config=config.mpc_config())
    q0 = start_configuration(system, config, rng)
    controller = make_controller(config.controller, system, config.contact)
    recorder = SeriesWriter(None)
    cpu, start = time.process_time(), time.perf_counter()
    with make_plant(engine, system, config.seed) as env:
        outcome = run_loop(mpc, env, config.duration, controller=controller,
                           pd=JointPD(config.pd), q0=q0, recorder=recorder)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu
    # config.plant stays "pybullet": run_metrics then takes the tactile noise, 0.05 N on both.
    result = run_metrics(system, config, task, recorder, outcome, wall)
    result["realtime_factor_cpu"] = outcome.simulated / cpu if cpu > 0 else None
    return result


def summary(result: dict[str, Any]) -> dict[str, Any]:
    keep = ("status", "reason", "simulated_s", "rotation_speed_rad_s", "avg_slippage",
            "avg_joint_speed_rad_s", "realtime_factor", "realtime_factor_cpu",
            "position_error_m", "orientation_error_rad")
    out = {key: result[key] for key in keep if key in result}
    out["plant_share"] = result["timing"]["plant_s"] / result["timing"]["total_s"]
    out.update(metrics.agreement_figures(result))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="rotz_sphere")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--controllers", nargs="+", default=["contact", "open-loop"])
    parser.add_argument("--engines", nargs="+", choices=ENGINES, default=list(ENGINES))
    parser.add_argument("--steps", type=int, default=2000, help="plant-alone steps (0: skip)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_drake.json"))
    args = parser.parse_args()

    report: dict[str, Any] = {"system": args.system, "duration_s": args.duration,
                              "plant_alone": {}, "closed_loop": {}}
    if args.steps > 0:
        for engine in args.engines:
            report["plant_alone"][engine] = plant_speed(engine, args.steps)
            print(engine, "plant alone:", json.dumps(report["plant_alone"][engine]), flush=True)
    for controller in args.controllers:
        for seed in args.seeds:
            config = RunConfig(system=args.system, controller=controller,
                               duration=args.duration, seed=seed)
            for engine in args.engines:
                row = summary(closed_loop(engine, config))
                report["closed_loop"][f"{engine} {controller} seed {seed}"] = row
                print(engine, controller, seed, json.dumps(row, default=str), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())

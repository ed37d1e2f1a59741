"""Wall time of one MPC step (N = 10, one BoxDDP iteration), and where it goes.

For ``rotz_sphere`` and ``free_sphere``, with 1 and 2 Crocoddyl threads and
both warm starts (``"rollout"``, the default, and ``"shift"``), the MPC runs
in closed loop on the CQDC plant (yaw rate 0.79 rad/s) and every
``mpc.step`` is timed: median and 95th percentile. A profile then replays the
planned trajectories of the run through the solver's parts: rollout, the
problem's calc and calcDiff (parallel over nodes), the backward pass, one
forward pass (a line-search trial), the step's Python around the solver, and
the model's Newton iterations per calc.

    PYTHONPATH=. python benchmarks/bench_mpc.py [--steps 200] [--out results/bench_mpc.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import crocoddyl
import numpy as np

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.metrics import object_yaw
from crocoddyl_cqdc.planning import ContactImplicitMPC, MPCResult, default_config
from crocoddyl_cqdc.sim import CQDCPlant
from crocoddyl_cqdc.planning import YawRate

SYSTEMS = ("rotz_sphere", "free_sphere")
THREADS = (1, 2)
WARM_STARTS = ("rollout", "shift")
RATE = 0.79
WARMUP = 10


def stats(seconds: list[float] | np.ndarray) -> dict[str, float]:
    """Median, 95th percentile and mean in milliseconds, and the median's rate in Hz."""
    ms = 1e3 * np.asarray(seconds)
    median = float(np.median(ms))
    return {"median_ms": median, "p95_ms": float(np.percentile(ms, 95)),
            "mean_ms": float(np.mean(ms)), "median_hz": 1e3 / median}


def timed(fn, repeat: int) -> float:
    """Median wall time of ``fn()`` over ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def profile(mpc: ContactImplicitMPC, plans: list[MPCResult], repeat: int = 5) -> dict[str, Any]:
    """Median time of each part of a solver iteration over the recorded plans."""
    problem, solver = mpc.problem, mpc.solver
    parts: dict[str, list[float]] = {k: [] for k in
                                     ("rollout", "calc", "calcDiff", "backwardPass", "forwardPass")}
    iterations: list[int] = []
    for plan in plans:
        xs, us = list(plan.xs), list(plan.us)
        problem.x0 = plan.xs[0]
        parts["rollout"].append(timed(lambda us=us: problem.rollout(us), repeat))
        parts["calc"].append(timed(lambda xs=xs, us=us: problem.calc(xs, us), repeat))
        iterations.extend(d.iterations for d in problem.runningDatas)
        parts["calcDiff"].append(timed(lambda xs=xs, us=us: problem.calcDiff(xs, us), repeat))
        solver.setCandidate(xs, us, True)
        parts["backwardPass"].append(timed(solver.backwardPass, repeat))
        parts["forwardPass"].append(timed(lambda: solver.forwardPass(1.0), repeat))
    out: dict[str, Any] = {f"{k}_ms": 1e3 * float(np.median(v)) for k, v in parts.items()}
    out["newton_iterations_per_calc"] = {
        "median": float(np.median(iterations)), "p95": float(np.percentile(iterations, 95)),
        "max": int(np.max(iterations))}
    return out


def run(name: str, nthreads: int, warm_start: str, steps: int) -> dict[str, Any]:
    system = cq.load_system(name)
    config = default_config(system, iterations=1, nthreads=nthreads, warm_start=warm_start)
    mpc = ContactImplicitMPC(system, YawRate(system, RATE), config=config)
    plant = CQDCPlant(system, h=config.h)
    q = system.q0.copy()
    step_times, solve_times, step_lengths, plans, qs = [], [], [], [], [q]
    for k in range(WARMUP + steps):
        start = time.perf_counter()
        result = mpc.step(q, k * config.h)
        elapsed = time.perf_counter() - start
        q = plant.transition(q, result.u0)
        qs.append(q)
        if k >= WARMUP:
            step_times.append(elapsed)
            solve_times.append(result.solve_time)
            step_lengths.append(mpc.solver.stepLength)
            if k % 10 == 0:
                plans.append(result)
    return {
        "system": name, "nthreads": nthreads, "warm_start": warm_start,
        "iterations": config.iterations,
        "horizon": config.horizon, "steps": steps,
        "step": stats(step_times), "solver": stats(solve_times),
        "python_outside_solver_ms": float(np.median(1e3 * (np.array(step_times)
                                                            - np.array(solve_times)))),
        "object_yaw_rad": float(object_yaw(system, np.array(qs))[-1]),
        "accepted_step_length": {str(a): int(np.sum(np.isclose(step_lengths, a)))
                                 for a in sorted(set(step_lengths), reverse=True)},
        "profile": profile(mpc, plans),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path("results/bench_mpc.json"))
    args = parser.parse_args()
    load_before = os.getloadavg()
    results = [run(name, n, warm, args.steps)
               for name in SYSTEMS for warm in WARM_STARTS for n in THREADS]
    report = {
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": os.cpu_count(), "load_average_before": load_before,
                    "load_average_after": os.getloadavg(),
                    "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "")},
        "crocoddyl": crocoddyl.__version__,
        "results": results,
    }
    args.out.write_text(json.dumps(report, indent=2))
    for r in results:
        print(f"{r['system']:12s} {r['warm_start']:8s} threads={r['nthreads']}"
              f"  step median {r['step']['median_ms']:.3f} ms"
              f"  p95 {r['step']['p95_ms']:.3f} ms  ({r['step']['median_hz']:.0f} Hz)")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()

"""Timings of ActionModelCQDC.calc / calcDiff along a real rotation.

States are those of a real rotation: every node (x, u) that the
contact-implicit MPC plans during a closed-loop run (yaw rate 0.79 rad/s,
CQDC plant), so contacts make and break as in use. Each timing is one call
in C++ (a one-node ShootingProblem, 1 thread), with the same model
differentiated by crocoddyl.ActionModelNumDiff beside it (NumDiff also
differentiates the cost Hessian numerically: (nv + nu)^2 calcs).

    python benchmarks/bench_model.py [--calls 2000] [--output results/bench_model.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import crocoddyl
import numpy as np

import crocoddyl_cqdc as cq


def make_model(system: cq.System) -> cq.ActionModelCQDC:
    costs = crocoddyl.CostModelSum(system.state, system.nu)
    residual = cq.ResidualModelConfiguration(system.state, system.q0, system.nu)
    costs.addCost("state", crocoddyl.CostModelResidual(system.state, residual), 1.0)
    costs.addCost("control", crocoddyl.CostModelResidual(system.state, crocoddyl.ResidualModelControl(system.state, system.nu)), 0.04)
    return cq.ActionModelCQDC(system, costs, h=0.1, kappa=100.0)


def trajectory(system: cq.System, calls: int) -> tuple[list, list]:
    """The (x, u) of every node planned along a closed-loop MPC rotation."""
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79))
    xs: list[np.ndarray] = []
    us: list[np.ndarray] = []

    def record(_: int, result: cq.MPCResult) -> None:
        xs.extend(result.xs[:-1])
        us.extend(result.us)

    cq.run_closed_loop(mpc, cq.CQDCPlant(system), -(-calls // mpc.horizon), callback=record)
    return xs[:calls], us[:calls]


def time_calls(function, args: list, repeat: int = 1) -> np.ndarray:
    samples = np.empty(len(args))
    for i, a in enumerate(args):
        start = time.perf_counter()
        for _ in range(repeat):
            function(*a)
        samples[i] = (time.perf_counter() - start) / repeat * 1e6
    return samples


def summary(samples: np.ndarray) -> dict[str, float]:
    return {"median_us": float(np.median(samples)), "p95_us": float(np.percentile(samples, 95)), "calls": int(samples.size)}


def bench_system(name: str, calls: int) -> dict:
    system = cq.load_system(name)
    model = make_model(system)
    xs, us = trajectory(system, calls)
    # One-node problems time the C++ call without Python in between.
    problem = crocoddyl.ShootingProblem(system.q0, [model], model)
    problem.nthreads = 1
    pairs = [([x, x], [u]) for x, u in zip(xs, us)]
    calc = time_calls(problem.calc, pairs, repeat=5)
    problem_diff = []
    for p in pairs:
        problem.calc(*p)
        start = time.perf_counter()
        problem.calcDiff(*p)
        problem_diff.append((time.perf_counter() - start) * 1e6)
    calc_diff = np.array(problem_diff)
    iterations, active = [], []
    data = model.createData()
    for x, u in zip(xs, us):
        model.calc(data, x, u)
        iterations.append(data.iterations)
        active.append(sum(c.active for c in data.contacts))
    numdiff = crocoddyl.ActionModelNumDiff(model, True)
    numdiff_data = numdiff.createData()
    subset = list(zip(xs, us))[:: max(1, calls // 100)]
    nd = time_calls(lambda x, u: (numdiff.calc(numdiff_data, x, u), numdiff.calcDiff(numdiff_data, x, u)), subset)
    return {
        "system": name,
        "nq": system.nq,
        "nv": system.nv,
        "pairs": len(system.pair_names),
        "calc": summary(calc),
        "calcDiff": summary(calc_diff),
        "calc_plus_calcDiff_median_us": float(np.median(calc) + np.median(calc_diff)),
        "newton_iterations": {"median": float(np.median(iterations)), "p95": float(np.percentile(iterations, 95)), "max": int(max(iterations))},
        "active_pairs_mean": float(np.mean(active)),
        "numdiff_calc_plus_calcDiff": summary(nd),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--systems", nargs="+", default=["rotz_sphere", "free_sphere"])
    parser.add_argument("--output", type=Path, default=Path("results/bench_model.json"))
    args = parser.parse_args()
    report = {
        "benchmark": "ActionModelCQDC calc/calcDiff",
        "machine": {"processor": platform.processor() or platform.machine(), "python": platform.python_version()},
        "results": [],
    }
    args.output.parent.mkdir(parents=True, exist_ok=True)
    for name in args.systems:
        report["results"].append(bench_system(name, args.calls))
        args.output.write_text(json.dumps(report, indent=2))  # written as it goes
        r = report["results"][-1]
        print(f"{name}: calc {r['calc']['median_us']:.1f} us (p95 {r['calc']['p95_us']:.1f}), "
              f"calcDiff {r['calcDiff']['median_us']:.1f} us (p95 {r['calcDiff']['p95_us']:.1f}), "
              f"Newton {r['newton_iterations']['median']:.0f} it, NumDiff {r['numdiff_calc_plus_calcDiff']['median_us']:.0f} us")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()

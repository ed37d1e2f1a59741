"""This version against another build of crocoddyl-cqdc, in the same minutes.

Wall times move with the machine (virtual machines of different speeds, and
the load of a shared host from minute to minute), so a speed target set on
one machine is checked here as a ratio: both versions are timed on the same
machine, alternating run by run, and the ratio of their medians is compared.
The other version is a checkout whose extension is built in place::

    git worktree add /tmp/baseline d33e0c8    # the version issue 10 was filed on
    (cd /tmp/baseline && python setup.py build_ext --inplace -j 2)
    python benchmarks/compare_versions.py --baseline /tmp/baseline [--rounds 5]

Each round runs, in a fresh process of each version in turn:

- ``node``: bench_model.py's node (`make_model`: configuration and control
  costs, h 0.1, kappa 100) replayed over saved plans (its `plans`), one ``problem.calc`` and
  ``problem.calcDiff`` per plan (10 nodes and the terminal) divided by the
  horizon, median over three passes. Both versions replay the same plans:
  those this version's MPC makes and those the baseline's makes (each in a
  closed-loop yaw rotation on the CQDC plant, saved once per run);
- ``step``: `ContactImplicitMPC.step` with ``default_config(system,
  nthreads=1)`` in closed loop on the CQDC plant at 0.79 rad/s, 10 warm-up
  steps, then ``--steps`` timed (median), as ``bench_mpc.py``'s default case.

A version is imported from its directory (``PYTHONPATH``) and the worker
checks that the package it imported is that one; it uses only names every
version exports at the package's top level (the plant's step from any q is
``transition``, ``step`` in the first versions). The JSON file is rewritten
after every round.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

RATE = 0.79
WARMUP = 10
HERE = Path(__file__).resolve()


def _import_package(expected: str | None):
    import crocoddyl_cqdc as cq

    where = Path(cq.__file__).resolve()
    if expected is not None and Path(expected).resolve() not in where.parents:
        raise RuntimeError(f"imported {where}, expected the package under {expected}")
    return cq


def worker_plans(cq, system_name: str, out: str) -> dict[str, Any]:
    """bench_model.py's plans (a closed-loop rotation) saved to ``out``."""
    from bench_model import plans

    _, xs, us = plans(cq.load_system(system_name), 2000)
    np.savez(out, xs=np.array(xs), us=np.array(us))
    return {"plans": len(xs)}


def worker_node(cq, system_name: str, plans: str, passes: int = 3) -> dict[str, Any]:
    import crocoddyl
    from bench_model import make_model

    system = cq.load_system(system_name)
    model = make_model(system)
    saved = np.load(plans)
    horizon = saved["us"].shape[1]
    problem = crocoddyl.ShootingProblem(system.q0, [model] * horizon, model)
    problem.nthreads = 1
    calc, diff, iterations = [], [], []
    for _ in range(passes):
        for x, u in zip(saved["xs"], saved["us"]):
            x, u = list(x), list(u)
            start = time.perf_counter()
            problem.calc(x, u)
            middle = time.perf_counter()
            problem.calcDiff(x, u)
            calc.append((middle - start) / horizon)
            diff.append((time.perf_counter() - middle) / horizon)
            iterations.extend(d.iterations for d in problem.runningDatas)
    c, d = 1e6 * float(np.median(calc)), 1e6 * float(np.median(diff))
    return {"calc_us": c, "calcDiff_us": d, "node_us": c + d,
            "newton_iterations_mean": float(np.mean(iterations))}


def worker_step(cq, system_name: str, steps: str) -> dict[str, Any]:
    system = cq.load_system(system_name)
    config = cq.default_config(system, nthreads=1)
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, RATE), config=config)
    plant = cq.CQDCPlant(system, h=config.h)
    # The model's step from any q: `transition` now, `step` in the first versions.
    step = getattr(plant, "transition", plant.step)
    q = system.q0.copy()
    times = []
    for k in range(WARMUP + int(steps)):
        start = time.perf_counter()
        result = mpc.step(q, k * config.h)
        elapsed = time.perf_counter() - start
        q = step(q, result.u0)
        if k >= WARMUP:
            times.append(elapsed)
    median = 1e3 * float(np.median(times))
    return {"step_median_ms": median, "step_median_hz": 1e3 / median,
            "iterations": int(config.iterations)}


def run_worker(directory: str | None, *args: str) -> dict[str, Any]:
    """One worker in a fresh process of the version in ``directory`` (None: this one)."""
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if directory is not None:
        env["PYTHONPATH"] = str(Path(directory).resolve())
    command = [sys.executable, str(HERE), "--worker", *args, "--expect", directory or ""]
    done = subprocess.run(command, env=env, capture_output=True, text=True, cwd=tempfile.gettempdir())
    if done.returncode != 0:
        raise RuntimeError(f"worker {args} of {directory or 'this version'} failed:\n{done.stderr}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def ratios(current: list[float], baseline: list[float]) -> dict[str, float]:
    """Median of each version, and of the round-by-round ratios current / baseline."""
    r = np.asarray(current) / np.asarray(baseline)
    return {"current_median": float(np.median(current)), "baseline_median": float(np.median(baseline)),
            "ratio_median": float(np.median(r)), "ratio_min": float(r.min()), "ratio_max": float(r.max())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", help="a checkout of the other version, its extension built in place")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--systems", nargs="+", default=["free_sphere", "rotz_sphere"])
    parser.add_argument("--out", type=Path, default=Path("results/compare_versions.json"))
    parser.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    parser.add_argument("--expect", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        cq = _import_package(args.expect or None)
        kind, system, rest = args.worker[0], args.worker[1], args.worker[2:]
        work = {"plans": worker_plans, "node": worker_node, "step": worker_step}[kind]
        print(json.dumps(work(cq, system, *rest)))
        return
    if not args.baseline:
        parser.error("--baseline is required")
    baseline = str(Path(args.baseline).resolve())
    if not list(Path(baseline, "crocoddyl_cqdc").glob("_core*.so")):
        parser.error(f"{baseline}/crocoddyl_cqdc has no built extension: run "
                     "'python setup.py build_ext --inplace' there first")
    head = subprocess.run(["git", "-C", baseline, "rev-parse", "HEAD"], capture_output=True, text=True)
    report: dict[str, Any] = {
        "baseline": baseline, "baseline_commit": head.stdout.strip() or None,
        "rounds": args.rounds, "steps": args.steps, "rate_rad_s": RATE,
        "load_average_before": os.getloadavg(), "systems": {},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    versions = {"current": None, "baseline": baseline}
    with tempfile.TemporaryDirectory() as scratch:
        plans = {}
        for system in args.systems:
            for name, directory in versions.items():
                path = str(Path(scratch, f"{system}-{name}.npz"))
                run_worker(directory, "plans", system, path)
                plans[(system, name)] = path
        samples: dict[str, dict[str, dict[str, list[float]]]] = {
            s: {kind: {v: [] for v in versions} for kind in
                ("node_us_on_current_plans", "node_us_on_baseline_plans", "step_ms")}
            for s in args.systems}
        newton: dict[str, dict[str, float]] = {s: {} for s in args.systems}
        for round_ in range(args.rounds):
            for system in args.systems:
                for name, directory in versions.items():
                    for source in ("current", "baseline"):
                        node = run_worker(directory, "node", system, plans[(system, source)])
                        samples[system][f"node_us_on_{source}_plans"][name].append(node["node_us"])
                        newton[system][f"{name} version on {source} plans"] = node["newton_iterations_mean"]
                    step = run_worker(directory, "step", system, str(args.steps))
                    samples[system]["step_ms"][name].append(step["step_median_ms"])
                report["systems"][system] = {
                    "samples": samples[system],
                    "summary": {kind: ratios(v["current"], v["baseline"])
                                for kind, v in samples[system].items()},
                    "newton_iterations_mean": newton[system],
                }
            report["load_average_after"] = os.getloadavg()
            report["rounds_done"] = round_ + 1
            args.out.write_text(json.dumps(report, indent=2))  # as it goes
            print(f"round {round_ + 1}/{args.rounds} written to {args.out}", flush=True)
    for system, entry in report["systems"].items():
        for kind, s in entry["summary"].items():
            print(f"{system:12s} {kind:26s} this version {s['current_median']:8.2f}  "
                  f"baseline {s['baseline_median']:8.2f}  ratio {s['ratio_median']:.3f} "
                  f"({s['ratio_min']:.3f}-{s['ratio_max']:.3f})")


if __name__ == "__main__":
    main()

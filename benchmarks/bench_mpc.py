"""Wall time of one MPC step as users run it, and where it goes.

For ``rotz_sphere`` and ``free_sphere``, the MPC runs in closed loop on the
CQDC plant (yaw rate 0.79 rad/s, one Crocoddyl thread) with

- ``default``: ``default_config(system)`` as shipped (``free_sphere``: up to
  two BoxDDP iterations per step, the second skipped when the first leaves
  Crocoddyl's stopping criterion below ``th_stop`` = 500, the
  regularization floored at 2; ``rotz_sphere``: one),
- ``th_stop=None``: the same with both iterations at every step,
- ``th_stop=2000``: the second iteration skipped below 2000 (the design
  ``saturated+th_stop2000``: the speed floor's trade, docs/performance.md),
- ``previous_default``: both iterations, Crocoddyl's regularization (1,
  divided by 10 after the first iteration's full step): ``free_sphere``'s
  default before the floor and ``th_stop``,
- ``line_search=full``: both iterations, with Crocoddyl's line search from
  step length 1 at every iteration (the default starts where recent steps
  accepted, `SolverBoxDDPRecentStep`),
- ``iterations=1``: one BoxDDP iteration,
- ``early_rejection=False``: the default with every line-search trial
  rolled out to the end (the default stops a trial at the node where its
  partial cost already fails the Armijo test: the same plans, bit for bit),
- ``actuator_limit=inf``: the model's joint springs unsaturated (the default
  saturates them at the hand's torque limit),
- ``coulomb_iterations=3``: every step re-solved three times so that sliding
  pairs touch (`ActionModelCQDC.coulomb_iterations`, the design ``coulomb``),
- ``whole_hand+sharp_coulomb``: the whole hand in the model, the step at kappa 1e4
  with three Coulomb iterations and the derivatives at kappa 100 (the MPC of the
  design ``whole_hand+sharp_coulomb+valve_contact_0.03``, docs/plan-plant.md),
- ``issue29_filed``: the defaults when issue 29 was filed (no joint limits in
  the input bounds, springs unsaturated), the step its speed floor compares to,

and, with ``--variants``, two threads. Every ``mpc.step`` is timed (median, 95th percentile) and split, with
`ContactImplicitMPC.timings`, into the solver (the C++ call ``solve_step``:
the warm start's shifted inputs and initial states, references and x0
written into the problem, ``solver.solve``, the plan, its contact forces and
interpolator read out) and the Python around it: ``references`` (the object
and finger references evaluated), ``warm_start`` (the steps elapsed since
the previous solution), ``result`` (the `MPCResult`). A profile
then replays planned trajectories of the run through the solver's parts
(rollout, the problem's calc and calcDiff, backward pass, one forward pass)
and counts the model's Newton iterations per calc; ``accepted_step_length``
counts the step lengths the solver accepted in each step's last iteration and
``last_iteration_line_search_trials`` the forward passes that took (from
where the search started). The JSON file is rewritten after every run.

    python benchmarks/bench_mpc.py [--steps 200] [--variants] [--cases default ...]
        [--out results/bench_mpc.json]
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
from crocoddyl_cqdc.planning import ContactImplicitMPC, MPCResult, YawRate, default_config
from crocoddyl_cqdc.sim import CQDCPlant

SYSTEMS = ("rotz_sphere", "free_sphere")
RATE = 0.79
WARMUP = 10
PARTS = ("references", "warm_start", "solver", "result")


def stats(seconds: list[float] | np.ndarray) -> dict[str, float]:
    """Median, 95th percentile and mean in milliseconds, and the median's rate in Hz."""
    ms = 1e3 * np.asarray(seconds)
    median = float(np.median(ms))
    return {"median_ms": median, "p95_ms": float(np.percentile(ms, 95)),
            "mean_ms": float(np.mean(ms)), "median_hz": 1e3 / median if median > 0 else None}


def trials(alphas, start: float, accepted: float) -> int:
    """Line-search trials from the step length ``start`` down ``alphas`` to ``accepted``."""
    alphas = np.asarray(alphas)
    return int(np.argmin(np.abs(alphas - accepted)) - np.argmin(np.abs(alphas - start))) + 1


def stats_count(counts: list[int]) -> dict[str, float]:
    """Median, mean and largest of a count."""
    return {"median": float(np.median(counts)), "mean": float(np.mean(counts)),
            "max": int(np.max(counts))}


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


def run(name: str, label: str, steps: int, early_rejection: bool = True,
        contacts: str = "fingertips", **overrides: Any) -> dict[str, Any]:
    system = cq.load_system(name, contacts)
    config = default_config(system, **{"nthreads": 1, **overrides})
    mpc = ContactImplicitMPC(system, YawRate(system, RATE), config=config)
    if hasattr(mpc.solver, "early_rejection"):
        mpc.solver.early_rejection = early_rejection
    step_plant = CQDCPlant(system, h=config.h).transition
    q = system.q0.copy()
    step_times, parts, step_lengths, iterations = [], {k: [] for k in PARTS}, [], []
    starts = []  # where the last iteration's line search started
    skipped = []  # node calcs the line searches skipped (early rejection)
    plain = crocoddyl.SolverBoxDDP(mpc.problem)  # kept alive: alphas refers into it
    full_alphas = [float(a) for a in plain.alphas]
    plans, qs = [], [q]
    for k in range(WARMUP + steps):
        start = time.perf_counter()
        result = mpc.step(q, k * config.h)
        elapsed = time.perf_counter() - start
        q = step_plant(q, result.u0)
        qs.append(q)
        if k < WARMUP:
            continue
        step_times.append(elapsed)
        for part in PARTS:
            parts[part].append(mpc.timings[part])
        step_lengths.append(mpc.solver.stepLength)
        starts.append(mpc.solver.starts[-1] if hasattr(mpc.solver, "starts") else full_alphas[0])
        iterations.append(result.iterations)
        skipped.append(getattr(mpc.solver, "skipped_nodes", 0))
        if k % 10 == 0:
            plans.append(result)
    step_times = np.array(step_times)
    python = step_times - np.array(parts["solver"])
    yaw = object_yaw(system, np.array(qs))
    return {
        "system": name, "config": label, "overrides": overrides, "contacts": contacts,
        "nthreads": config.nthreads, "iterations": config.iterations,
        "line_search": type(mpc.solver).__name__,
        "horizon": config.horizon, "steps": steps,
        "step": stats(step_times),
        "solver": stats(parts["solver"]),
        "python_outside_solver": stats(python),
        "python_share_of_median_step": float(np.median(python) / np.median(step_times)),
        "python_parts": {part: stats(parts[part]) for part in PARTS
                         if part != "solver" and parts[part]},
        "object_yaw_rad": float(yaw[-1] - yaw[0]),
        "object_yaw_rate_rad_s": float((yaw[-1] - yaw[0]) / ((WARMUP + steps) * config.h)),
        "solver_iterations_median": float(np.median(iterations)),
        "share_of_steps_with_two_iterations": float(np.mean(np.array(iterations) > 1)),
        "early_rejection": early_rejection,
        "early_rejected_node_calcs_per_step": float(np.mean(skipped)),
        "accepted_step_length": {str(a): int(np.sum(np.isclose(step_lengths, a)))
                                 for a in sorted(set(step_lengths), reverse=True)},
        # Forward passes the last iteration's line search ran (each a rollout of the horizon).
        "last_iteration_line_search_trials": stats_count(
            [trials(full_alphas, s, a) for s, a in zip(starts, step_lengths)]),
        "profile": profile(mpc, plans),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS))
    parser.add_argument("--variants", action="store_true",
                        help="also two threads")
    parser.add_argument("--cases", nargs="+", default=None,
                        help="only these cases, by label (default all)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_mpc.json"))
    args = parser.parse_args()
    cases: list[tuple[str, dict[str, Any]]] = [
        ("default", {}), ("th_stop=None", {"th_stop": None}), ("th_stop=2000", {"th_stop": 2000.0}),
        ("previous_default", {"th_stop": None, "regularization": 1.0, "regularization_min": None}),
        ("line_search=full", {"line_search": "full", "th_stop": None}),
        ("iterations=1", {"iterations": 1}),
        ("early_rejection=False", {"early_rejection": False}),
        ("actuator_limit=inf", {"actuator_limit": float("inf")}),
        ("coulomb_iterations=3", {"coulomb_iterations": 3}),
        ("whole_hand+sharp_coulomb", {"contacts": "whole_hand", "coulomb_iterations": 3,
                                      "kappa": 1e4, "derivative_kappa": 100.0}),
        ("issue29_filed", {"actuator_limit": float("inf"), "joint_limits": False})]
    if args.variants:
        cases += [("nthreads=2", {"nthreads": 2})]
    if args.cases is not None:
        unknown = sorted(set(args.cases) - {label for label, _ in cases})
        if unknown:
            parser.error(f"unknown cases {unknown}; the cases are {[c for c, _ in cases]}")
        cases = [case for case in cases if case[0] in args.cases]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "cpus": os.cpu_count(), "load_average_before": os.getloadavg(),
                    "OMP_WAIT_POLICY": os.environ.get("OMP_WAIT_POLICY", "")},
        "crocoddyl": crocoddyl.__version__, "numpy": np.__version__,
        "rate_rad_s": RATE, "warmup_steps": WARMUP, "results": [],
    }
    for name in args.systems:
        for label, overrides in cases:
            r = run(name, label, args.steps, **overrides)
            report["results"].append(r)
            report["machine"]["load_average_after"] = os.getloadavg()
            args.out.write_text(json.dumps(report, indent=2))  # as it goes
            py = r["python_outside_solver"]
            print(f"{name:12s} {label:20s} step median {r['step']['median_ms']:.3f} ms"
                  f" p95 {r['step']['p95_ms']:.3f} ms ({r['step']['median_hz']:.0f} Hz);"
                  f" solver {r['solver']['median_ms']:.3f} ms, Python {py['median_ms']:.3f} ms"
                  f" ({100 * r['python_share_of_median_step']:.0f} %);"
                  f" two iterations {100 * r['share_of_steps_with_two_iterations']:.0f} %;"
                  f" yaw rate {r['object_yaw_rate_rad_s']:.2f} rad/s", flush=True)
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()

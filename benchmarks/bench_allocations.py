"""Heap allocations of ActionModelCQDC.calc / calcDiff per node, counted.

A malloc counter (``malloc_counter.c``, compiled here with the system's C
compiler) is preloaded into a child process, which replays the plans of a
closed-loop MPC rotation (as ``bench_model.py``) through a ShootingProblem
and counts the mallocs of each ``problem.calc`` and ``problem.calcDiff``. The
binding's conversion of the argument lists allocates too; a problem of
``crocoddyl.ActionModelLQR`` nodes of the same sizes, which allocate nothing,
measures it, and it is subtracted. What remains is the nodes' own: zero,
except when a state penetrates and the number of active contacts changed
since the node's last penetrating start (the factorization of its small
least-squares problem is resized then).

    python benchmarks/bench_allocations.py [--calls 1000] [--out results/bench_allocations.json]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build_counter(directory: Path) -> Path:
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        raise SystemExit("bench_allocations needs a C compiler (cc or gcc, or set CC)")
    library = directory / "libmalloc_counter.so"
    subprocess.run([compiler, "-O2", "-shared", "-fPIC", str(HERE / "malloc_counter.c"), "-o",
                    str(library), "-ldl"], check=True)
    return library


def count(system_names: list[str], calls: int) -> list[dict]:
    """In the child: mallocs per node of calc and calcDiff, per system."""
    import crocoddyl
    import numpy as np

    sys.path.insert(0, str(HERE))
    import bench_model

    import crocoddyl_cqdc as cq

    counter = ctypes.CDLL(None).malloc_count  # the preloaded library
    counter.restype = ctypes.c_long

    def mallocs(function, *args) -> int:
        start = counter()
        function(*args)
        return counter() - start

    results = []
    for name in system_names:
        system = cq.load_system(name)
        horizon, xs, us = bench_model.plans(system, calls)
        model = bench_model.make_model(system)
        problem = crocoddyl.ShootingProblem(system.q0, [model] * horizon, model)
        problem.nthreads = 1
        lqr = crocoddyl.ActionModelLQR(system.nq, system.nu)
        baseline = crocoddyl.ShootingProblem(np.zeros(system.nq), [lqr] * horizon, lqr)
        zeros_x, zeros_u = [np.zeros(system.nq)] * (horizon + 1), [np.zeros(system.nu)] * horizon
        baseline.calc(zeros_x, zeros_u)
        baseline.calcDiff(zeros_x, zeros_u)
        conversion_calc = mallocs(baseline.calc, zeros_x, zeros_u)
        conversion_diff = mallocs(baseline.calcDiff, zeros_x, zeros_u)
        per_calc, per_diff = [], []
        problem.calc(list(xs[0]), list(us[0]))  # first calls size lazily built data
        problem.calcDiff(list(xs[0]), list(us[0]))
        for x, u in zip(xs, us):
            x, u = list(x), list(u)
            per_calc.append((mallocs(problem.calc, x, u) - conversion_calc) / horizon)
            per_diff.append((mallocs(problem.calcDiff, x, u) - conversion_diff) / horizon)
        results.append({
            "system": name, "horizon": horizon, "problems": len(per_calc),
            "binding_conversions_per_call": {"calc": conversion_calc, "calcDiff": conversion_diff},
            "calc_per_node": {"mean": float(np.mean(per_calc)), "max": float(np.max(per_calc)),
                              "share_of_problems_with_none": float(np.mean(np.array(per_calc) == 0))},
            "calcDiff_per_node": {"mean": float(np.mean(per_diff)), "max": float(np.max(per_diff)),
                                  "share_of_problems_with_none": float(np.mean(np.array(per_diff) == 0))},
        })
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--calls", type=int, default=1000)
    parser.add_argument("--systems", nargs="+", default=["rotz_sphere", "free_sphere"])
    parser.add_argument("--out", type=Path, default=Path("results/bench_allocations.json"))
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        json.dump(count(args.systems, args.calls), sys.stdout)
        return
    with tempfile.TemporaryDirectory() as directory:
        library = build_counter(Path(directory))
        env = {**os.environ, "LD_PRELOAD": str(library), "OMP_NUM_THREADS": "1"}
        child = subprocess.run([sys.executable, __file__, "--child", "--calls", str(args.calls),
                                "--systems", *args.systems], env=env, check=True,
                               capture_output=True, text=True)
    results = json.loads(child.stdout)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"benchmark": "heap allocations per node", "results": results},
                                   indent=2))
    for r in results:
        print(f"{r['system']}: calc {r['calc_per_node']['mean']:.2f} per node (max {r['calc_per_node']['max']:.1f}, "
              f"{100 * r['calc_per_node']['share_of_problems_with_none']:.0f}% of problems none), "
              f"calcDiff {r['calcDiff_per_node']['mean']:.2f} (max {r['calcDiff_per_node']['max']:.1f})")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

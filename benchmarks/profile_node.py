"""Replay the MPC's plans through calc + calcDiff and nothing else, for a profiler.

The plans are those of `bench_model.py` (a closed-loop rotation on the CQDC
plant); they are made first and saved to ``--plans`` (made once, reused), so
that a profiler run sees only the replay. Under callgrind, count the
instructions of the model's calls alone::

    python benchmarks/profile_node.py free_sphere --plans /tmp/plans.npz   # make the plans
    valgrind --tool=callgrind --toggle-collect='*ActionModelCQDC::calc*' \\
        python benchmarks/profile_node.py free_sphere --plans /tmp/plans.npz --nodes 600

(``docs/performance.md`` quotes these counts: 60 plans of the 10-node
horizon, 600 nodes.) ``perf record`` works the same way.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import crocoddyl
import numpy as np

import crocoddyl_cqdc as cq

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_model import make_model, plans  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("system", help="rotz_sphere, rotz_cuboid, rotz_valve or free_sphere")
    parser.add_argument("--plans", type=Path, required=True,
                        help="npz of the plans: made and written if missing, else read")
    parser.add_argument("--nodes", type=int, default=600, help="nodes to replay (whole plans)")
    parser.add_argument("--contacts", choices=["fingertips", "whole_hand"], default="fingertips",
                        help="the model that replays the (fingertip MPC's) plans")
    args = parser.parse_args()
    system = cq.load_system(args.system)
    if not args.plans.exists():
        horizon, xs, us = plans(system, 2000)
        np.savez(args.plans, xs=np.array(xs), us=np.array(us))
        print(f"wrote {len(xs)} plans of {horizon} nodes to {args.plans}")
        return
    saved = np.load(args.plans)
    xs, us = saved["xs"], saved["us"]
    horizon = us.shape[1]
    if args.contacts != "fingertips":
        system = cq.load_system(args.system, args.contacts)
    model = make_model(system)
    problem = crocoddyl.ShootingProblem(system.q0, [model] * horizon, model)
    problem.nthreads = 1  # as the MPC and bench_model.py
    count = max(1, args.nodes // horizon)
    for x, u in zip(xs[:count], us[:count]):
        problem.calc(list(x), list(u))
        problem.calcDiff(list(x), list(u))
    print(f"replayed {count} plans ({count * horizon} nodes) of {args.system} ({args.contacts})")


if __name__ == "__main__":
    main()

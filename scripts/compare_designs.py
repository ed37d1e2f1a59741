"""Run the issue-29 designs (`crocoddyl_cqdc.experiments.designs.DESIGNS`) on the tasks that
judge them, over seeds, in parallel processes; one JSON line per run, written as it goes.

    python scripts/compare_designs.py OUT.jsonl [--designs today torque_plan ...]
        [--seeds 0-4] [--tasks rotz_sphere:yaw free_sphere:yaw free_sphere:goal] [--jobs 2]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

from crocoddyl_cqdc.cli.options import seed_range  # noqa: E402
from crocoddyl_cqdc.experiments.designs import DESIGNS, compare  # noqa: E402
from crocoddyl_cqdc.experiments.run import RunConfig  # noqa: E402

DURATION = {"yaw": 20.0, "goal": 15.0}


def one(args: tuple[str, str, str, int, Path, float | None]) -> None:
    design, system, task, seed, out, duration = args
    config = RunConfig(system=system, task=task, seed=seed,
                       duration=duration or DURATION[task])
    compare([design], [config], out.with_name(f"{out.stem}.{design}.{system}.{task}.{seed}.jsonl"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--designs", nargs="+", default=list(DESIGNS), choices=list(DESIGNS))
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--tasks", nargs="+",
                        default=["rotz_sphere:yaw", "free_sphere:yaw", "free_sphere:goal"])
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    jobs = [(d, *t.split(":"), s, args.out, args.duration) for d in args.designs
            for t in args.tasks for s in seed_range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        list(pool.map(one, jobs))
    # gather the per-run files into OUT, in job order
    lines = []
    for design, system, task, seed, out, _ in jobs:
        part = out.with_name(f"{out.stem}.{design}.{system}.{task}.{seed}.jsonl")
        if part.exists():
            lines += part.read_text().splitlines()
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out} ({len(lines)} runs)", file=sys.stderr)


if __name__ == "__main__":
    main()

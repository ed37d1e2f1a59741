"""Run the issue-29 designs (`crocoddyl_cqdc.experiments.designs.DESIGNS`) on the tasks that
judge them, over seeds, in parallel processes; one JSON line per run, written as it goes.

    python scripts/compare_designs.py OUT.jsonl [--designs today torque_plan ...]
        [--seeds 0-4] [--tasks rotz_sphere:yaw free_sphere:yaw free_sphere:goal] [--jobs 2]
        [--mpc NAME=VALUE ...] [--plant-set NAME=VALUE ...] [--mpc-period SECONDS]

A task's system is a scene name or a scene file's path (``my_scene.toml:yaw``).

``--mpc`` sets `MPCConfig` fields over every design's, as ``cqdc run --mpc`` does (a
per-system field such as ``object_weight`` only with one system's tasks).
"""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, get_type_hints

os.environ.setdefault("OMP_NUM_THREADS", "1")

from crocoddyl_cqdc.cli.assignments import assignments, mpc_assignments  # noqa: E402
from crocoddyl_cqdc.cli.options import seed_range  # noqa: E402
from crocoddyl_cqdc.experiments.designs import DESIGNS, compare  # noqa: E402
from crocoddyl_cqdc.experiments.run import RunConfig  # noqa: E402
from crocoddyl_cqdc.loop import MPC_PERIOD  # noqa: E402
from crocoddyl_cqdc.sim.settings import PyBulletSettings  # noqa: E402

DURATION = {"yaw": 20.0, "goal": 15.0}


def part(out: Path, design: str, system: str, task: str, seed: int) -> Path:
    """One run's file next to ``out`` (a scene file's system by its file's stem)."""
    return out.with_name(f"{out.stem}.{design}.{Path(system).stem}.{task}.{seed}.jsonl")


def one(args: tuple[str, str, str, int, Path, float | None, dict[str, Any], dict[str, Any],
                    float]) -> None:
    design, system, task, seed, out, duration, mpc, plant, period = args
    config = RunConfig(system=system, task=task, seed=seed,
                       duration=duration or DURATION[task], mpc_period=period)
    compare([design], [config], part(out, design, system, task, seed), mpc, plant)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--designs", nargs="+", default=list(DESIGNS), choices=list(DESIGNS))
    parser.add_argument("--seeds", default="0-4")
    parser.add_argument("--tasks", nargs="+",
                        default=["rotz_sphere:yaw", "free_sphere:yaw", "free_sphere:goal"])
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--mpc", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--plant-set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--mpc-period", type=float, default=MPC_PERIOD, metavar="SECONDS")
    args = parser.parse_args()
    mpc = mpc_assignments(args.mpc)
    plant = assignments(args.plant_set, "--plant-set", get_type_hints(PyBulletSettings))
    jobs = [(d, *t.split(":"), s, args.out, args.duration, mpc, plant, args.mpc_period)
            for d in args.designs
            for t in args.tasks for s in seed_range(args.seeds)]
    with ProcessPoolExecutor(args.jobs) as pool:
        list(pool.map(one, jobs))
    # gather the per-run files into OUT, in job order
    lines = []
    for design, system, task, seed, out, *_ in jobs:
        path = part(out, design, system, task, seed)
        if path.exists():
            lines += path.read_text().splitlines()
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out} ({len(lines)} runs)", file=sys.stderr)


if __name__ == "__main__":
    main()

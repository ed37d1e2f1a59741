"""SO(3) goals on the free sphere in the form of the authors' benchmark: random goals, success rate.

``--goals`` goals (50) are drawn from a fixed seed: a rotation axis uniform on
the sphere and an angle uniform up to ``--max-angle`` (135 degrees) from the
start. Each is a `RunConfig` with ``task="goal"`` of ``--duration`` (30 s),
seed = ``--first-seed`` + the goal's index (its posture noise); success means within 10 degrees
and 3 cm, held for 1 s (`metrics.goal_reached`). One JSON line per goal goes
to ``OUT/goals.jsonl`` as it is run (a rerun skips the goals already there),
then ``OUT/goals.md`` gives the success rate, the quartiles of the final
errors and the mean time to success. ``--design`` and ``--mpc NAME=VALUE``
(`MPCConfig` fields over the design's) change every goal's run alike.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import options
from ..cli.assignments import mpc_assignments
from ..cli.checks import check_runs, make_folder
from ..errors import UsageError
from ..loop import MPC_PERIOD
from .designs import DESIGNS, configure
from .run import RunConfig, execute

SYSTEM = "free_sphere"
GOAL_SEED = 2024
"""The goals' draw: the same 50 goals for every design and engine."""


def draw_goals(count: int, max_angle: float, seed: int = GOAL_SEED) -> list[tuple[tuple[float, ...], float]]:
    """``count`` (axis, angle) pairs: axes uniform on the unit sphere, angles uniform on
    ``[0, max_angle]`` [rad]."""
    rng = np.random.default_rng(seed)
    goals = []
    for _ in range(count):
        axis = rng.standard_normal(3)
        goals.append((tuple(float(a) for a in axis / np.linalg.norm(axis)),
                      float(rng.uniform(0.0, max_angle))))
    return goals


def goal_configs(base: RunConfig, goals: list[tuple[tuple[float, ...], float]],
                 first_seed: int = 0) -> list[RunConfig]:
    """One run per goal: ``base`` with the goal, seed ``first_seed + index``."""
    return [replace(base, system=SYSTEM, task="goal", goal_axis=axis, goal_angle=angle,
                    seed=first_seed + i) for i, (axis, angle) in enumerate(goals)]


def summarize(entries: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, final-error quartiles and mean time to success of the goal runs."""
    if not entries:
        return {"goals": 0}
    success = [e for e in entries if e["success"]]
    final = np.array([e["final_orientation_error_rad"] for e in entries])
    return {"goals": len(entries), "success_rate": len(success) / len(entries),
            "final_error_deg_quartiles": [float(np.rad2deg(v))
                                          for v in np.percentile(final, [25, 50, 75])],
            "mean_time_to_success_s": (float(np.mean([e["time_s"] for e in success]))
                                       if success else None),
            "lost": sum(e["status"] != "ok" for e in entries)}


def markdown(summary: dict[str, Any], command: str) -> str:
    if not summary.get("goals"):
        return "No goal was run.\n"
    q = summary["final_error_deg_quartiles"]
    time = summary["mean_time_to_success_s"]
    return "\n".join([
        f"`{command}`", "",
        "| goals | success (10 deg, 3 cm, held 1 s) | final error quartiles [deg] | "
        "mean time to success [s] | runs not ok |", "|---|---|---|---|---|",
        f"| {summary['goals']} | {100 * summary['success_rate']:.0f}% | "
        f"{q[0]:.1f} / {q[1]:.1f} / {q[2]:.1f} | {'n/a' if time is None else f'{time:.1f}'} | "
        f"{summary['lost']} |", ""])


def run_goals(configs: list[RunConfig], out: Path, design: str = "default",
              mpc: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """Run the goals not yet in ``out/goals.jsonl``, appending a line per goal as it ends
    (``mpc``: the `MPCConfig` fields set over the design's, recorded in each line)."""
    path = out / "goals.jsonl"
    entries = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    done = {e["index"] for e in entries}
    for index, config in enumerate(configs):
        if index in done:
            continue
        metrics = execute(config)
        reached = metrics.get("goal_reached", {"success": False, "time_s": None})
        entry = {"index": index, "design": design, **({"mpc_changes": mpc} if mpc else {}),
                 **({"mpc_period": config.mpc_period}
                    if config.mpc_period != MPC_PERIOD else {}),
                 "axis": list(config.goal_axis),
                 "angle_rad": config.goal_angle,
                 "seed": config.seed, "status": metrics["status"],
                 "success": bool(reached["success"]) and metrics["status"] == "ok",
                 "time_s": reached["time_s"],
                 "final_orientation_error_rad": metrics["orientation_error_rad"]["final"],
                 "final_position_error_m": metrics["position_error_m"]["final"]}
        with path.open("a") as stream:
            stream.write(json.dumps(entry) + "\n")
        entries.append(entry)
    return entries


def _check_resume(path: Path, configs: list[RunConfig], design: str,
                  mpc: dict[str, Any]) -> None:
    """A folder resumed must hold the same goals with the same seeds, design and changes."""
    if not path.exists():
        return
    for line in path.read_text().splitlines():
        entry = json.loads(line)
        index = entry["index"]
        if index >= len(configs) or entry["seed"] != configs[index].seed or not np.isclose(
                entry["angle_rad"], configs[index].goal_angle):
            raise UsageError(f"{path} holds goal {index} with another seed or angle: use "
                             "another --out, or the same --first-seed and --max-angle")
        if entry.get("design", "today") != design:  # written before --design: today's
            raise UsageError(f"{path} holds goals of the design {entry.get('design', 'today')}: "
                             f"use another --out for {design}")
        period = entry.get("mpc_period", MPC_PERIOD)
        if period != configs[index].mpc_period:
            raise UsageError(f"{path} holds goals replanned every {period} s: use another --out "
                             f"for --mpc-period {configs[index].mpc_period}")
        if entry.get("mpc_changes", {}) != json.loads(json.dumps(mpc)):
            raise UsageError(f"{path} holds goals run with --mpc {entry.get('mpc_changes', {})}: "
                             "use another --out for other --mpc changes")


def parents() -> list[argparse.ArgumentParser]:
    return [options.controller(), options.design(), options.mpc_period(),
            options.out(Path("runs/goals"), "folder of the results (default %(default)s)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--goals", type=options.positive_int, default=50,
                        help="how many goals (default %(default)s)")
    parser.add_argument("--max-angle", type=options.positive_float, default=135.0,
                        help="largest goal angle from the start [deg] (default %(default)s)")
    parser.add_argument("--first-seed", type=options.non_negative_int, default=0,
                        help="goal i runs with seed FIRST + i (its posture noise; 100: the "
                             "seeds nothing was tuned on) (default %(default)s)")
    parser.add_argument("--duration", type=options.positive_float, default=30.0,
                        help="seconds per goal (default %(default)s)")
    parser.add_argument("--mpc", dest="mpc_params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="a field of the MPC's configuration over the design's (repeatable), "
                             "as cqdc run --mpc")


def main(args: argparse.Namespace) -> int:
    base = RunConfig(system=SYSTEM, controller=args.controller, task="goal",
                     duration=args.duration, mpc_period=args.mpc_period)
    mpc = mpc_assignments(args.mpc_params)
    configs = [configure(DESIGNS[args.design], config) for config in
               goal_configs(base, draw_goals(args.goals, np.deg2rad(args.max_angle)),
                            args.first_seed)]
    if mpc:
        try:
            configs = [replace(c, mpc=replace(c.mpc_config(), **mpc)) for c in configs]
        except (TypeError, ValueError) as error:
            raise UsageError(f"--mpc: {error}") from None
    check_runs(configs)
    _check_resume(args.out / "goals.jsonl", configs, args.design, mpc)
    make_folder(args.out)
    entries = run_goals(configs, args.out, args.design, mpc)
    summary = summarize(entries)
    (args.out / "goals.json").write_text(json.dumps(summary, indent=2))
    command = (f"cqdc experiment goals --controller {args.controller} --goals {args.goals} "
               f"--max-angle {args.max_angle:g} --first-seed {args.first_seed} "
               f"--duration {args.duration:g}"
               + (f" --design {args.design}" if args.design != "default" else "")
               + (f" --mpc-period {args.mpc_period:g}" if args.mpc_period != MPC_PERIOD else "")
               + "".join(f" --mpc {item}" for item in args.mpc_params))
    (args.out / "goals.md").write_text(markdown(summary, command))
    print(markdown(summary, command), end="")
    print(f"wrote {args.out / 'goals.jsonl'}, goals.json, goals.md")
    return 0

"""The free sphere's yaw and goal tasks on each torque plant: a table per task, engine by controller.

Each (task, plant, controller, seed) is one ``--duration`` run of
``free_sphere``: the yaw task commands the sphere's yaw rate (`RunConfig.rate`),
the goal task the SO(3) goal `RunConfig.goal_angle` about the vertical,
held. The seed draws the start posture's perturbation and the tactile noise.
Runs go through `run_trials`: resumable from ``OUT/trials.jsonl``, each
appended as it ends. Then ``OUT/engines.json`` and ``OUT/engines.md``: per
task a row per engine and controller with the task's figures (the yaw rate,
or the final orientation error and the share of goals reached), the sphere's
distance from its start, the agreement of plan and plant and the real-time
factors (mean +- std over the runs that ended ok).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import options
from ..cli.checks import check_runs, make_folder
from ..control import CONTROLLERS
from ..metrics import agreement_figures
from ..sim.engines import ENGINES
from .run import TASKS, RunConfig
from .table1 import AGREEMENT, LABELS, REALTIME, cell_text, grouped, realtime_cpu, statistics
from .trials import Trial, run_trials

SYSTEM = "free_sphere"
DEFAULT_CONTROLLERS = ("contact", "open-loop-knots")
FIGURES = {
    "yaw": ("yaw_rate_rad_s", "final_distance_cm", "max_distance_cm"),
    "goal": ("final_orientation_error_deg", "goal_reached", "final_distance_cm",
             "max_distance_cm"),
}
"""The task's own columns, before the agreement and the real-time factors."""
COLUMN_LABELS = {**LABELS, "yaw_rate_rad_s": "yaw rate (rad/s)",
                 "final_distance_cm": "distance from start, final (cm)",
                 "max_distance_cm": "distance from start, largest (cm)",
                 "final_orientation_error_deg": "orientation error, final (deg)",
                 "goal_reached": "goal reached (10 deg, 3 cm, 1 s)"}


def summarize_run(metrics: dict[str, Any]) -> dict[str, Any]:
    """What a record keeps of a run: the task's figures, agreement and timing."""
    position = metrics.get("position_error_m", {})
    orientation = metrics.get("orientation_error_rad", {})
    reached = metrics.get("goal_reached")
    return {"yaw_rate_rad_s": metrics.get("rotation_speed_rad_s"),
            "final_distance_cm": 100 * position["final"] if position else None,
            "max_distance_cm": 100 * position["max"] if position else None,
            "final_orientation_error_deg": (float(np.rad2deg(orientation["final"]))
                                            if orientation else None),
            "goal_reached": None if reached is None else float(reached["success"]),
            "realtime_factor": metrics.get("realtime_factor"),
            "simulated_s": metrics.get("simulated_s"), **agreement_figures(metrics)}


def trials(tasks: tuple[str, ...], plants: tuple[str, ...], controllers: tuple[str, ...],
           seeds: int, first_seed: int, duration: float) -> list[Trial]:
    """Every (task, plant, controller, seed) on the free sphere."""
    return [Trial(key=f"{task}/{plant}/{controller}/{seed}",
                  config=RunConfig(system=SYSTEM, controller=controller, plant=plant,
                                   task=task, duration=duration, seed=seed),
                  labels={"task": task, "plant": plant, "controller": controller})
            for task in tasks for plant in plants for controller in controllers
            for seed in range(first_seed, first_seed + seeds)]


def table(records: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Mean and standard deviation per task, plant, controller and figure (ok runs only)."""
    records = [{**r, "realtime_factor_cpu": realtime_cpu(r)} for r in records]
    return {task: {plant: {controller: statistics(runs, (*FIGURES[task], *AGREEMENT,
                                                         *REALTIME))
                           for controller, runs in controllers.items()}
                   for plant, controllers in plants.items()}
            for task, plants in grouped(records, "task", "plant", "controller").items()}


def task_table(rows: dict[str, dict[str, dict[str, Any]]], task: str) -> str:
    """One task's table as markdown: a row per engine and controller."""
    columns = (*FIGURES[task], *AGREEMENT, *REALTIME)
    lines = ["| engine | controller | runs ok | "
             + " | ".join(COLUMN_LABELS[c] for c in columns) + " |",
             "|---|---|---|" + "---|" * len(columns)]
    for plant, controllers in rows.items():
        for controller, cell in controllers.items():
            lines.append("| " + " | ".join(
                [ENGINES[plant].title, controller, f"{cell['runs'] - cell['failed']}/{cell['runs']}",
                 *(cell_text(cell[c], 1.0) for c in columns)]) + " |")
    return "\n".join(lines) + "\n"


def command(document: dict[str, Any]) -> str:
    """The `cqdc experiment engines` command line that regenerates ``document``."""
    return (f"cqdc experiment engines --plants {' '.join(document['plants'])} "
            f"--tasks {' '.join(document['table'])} "
            f"--controllers {' '.join(document['controllers'])} --seeds {document['seeds']} "
            f"--first-seed {document['first_seed']} --duration {document['duration_s']:g}")


def markdown(document: dict[str, Any]) -> str:
    """``engines.md`` from ``engines.json``: its command, then a table per task."""
    first, seeds = document["first_seed"], document["seeds"]
    which = f"seed {first}" if seeds == 1 else f"seeds {first}-{first + seeds - 1}"
    lines = [f"### The free sphere on each engine: {document['duration_s']:g} s, {which}", "",
             f"`{command(document)}`", "",
             "Mean +- standard deviation over the runs that ended ok; the distance is the "
             "sphere's centre from where it started.", ""]
    for task, rows in document["table"].items():
        lines += [f"#### {task}", "", task_table(rows, task)]
    return "\n".join(lines)


def parents() -> list[argparse.ArgumentParser]:
    """The shared options (`crocoddyl_cqdc.cli.options`)."""
    return [options.duration(), options.plants(tuple(ENGINES)), options.workers(),
            options.ray_address(),
            options.out(Path("runs/engines"), "study folder (default %(default)s)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS,
                        metavar="TASK", help="a table per task: some of %(choices)s "
                                             "(default both)")
    parser.add_argument("--controllers", nargs="+", default=list(DEFAULT_CONTROLLERS),
                        choices=tuple(CONTROLLERS), metavar="NAME",
                        help="the rows of each engine: some of %(choices)s (default "
                             + " ".join(DEFAULT_CONTROLLERS) + ")")
    parser.add_argument("--seeds", type=options.positive_int, default=10,
                        help="seeds per cell (default %(default)s)")
    parser.add_argument("--first-seed", type=options.non_negative_int, default=0,
                        help="the first seed (default 0; seeds 100-109 are those nothing is "
                             "tuned on)")


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    plants = tuple(dict.fromkeys(args.plants))
    controllers = tuple(dict.fromkeys(args.controllers))
    tasks = tuple(dict.fromkeys(args.tasks))
    todo = trials(tasks, plants, controllers, args.seeds, args.first_seed, args.duration)
    check_runs(trial.config for trial in todo)
    make_folder(args.out)
    with tqdm(total=len(todo), unit="run", desc="engines") as bar:
        records = run_trials(todo, args.out, workers=args.workers, ray_address=args.ray_address,
                             summarize=summarize_run, on_record=lambda record: bar.update())
    document = {"plants": list(plants), "controllers": list(controllers),
                "seeds": args.seeds, "first_seed": args.first_seed,
                "duration_s": args.duration, "table": table(records)}
    (args.out / "engines.json").write_text(json.dumps(document, indent=2))
    text = markdown(document)
    (args.out / "engines.md").write_text(text)
    print(text)
    print(f"wrote {args.out}/engines.json, engines.md and trials.jsonl")
    return 0

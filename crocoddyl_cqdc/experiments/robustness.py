"""Fig. 7: rotation and position errors of the free sphere vs the size of a disturbance and noise.

The paper's robustness study (Sec. IV-A, "Third, ..."), as a repeatable
experiment. The sphere of ``free_sphere`` in PyBullet is commanded to turn
about the vertical (task ``yaw``, the paper's `YAW_RATE`; or ``goal``, an
SO(3) goal a quarter turn about the vertical, held). At each *level* L
(rad, 0.1 to 0.8 by default):

- a one-off disturbance: the object's Euler angles at the start are
  perturbed by Gaussian angles of standard deviation L rad (the target is
  not: the disturbance shows at t = 0 as an orientation error);
- per-step noise: every controller tick (100 Hz) the measured hand joints,
  object position and quaternion seen by the MPC and the controller get
  Gaussian noise of ``L / NOISE_UNIT`` multiples of sigma = 0.03 rad, 1 mm
  and 0.01 (``NOISE_UNIT`` = 0.1 rad: the 0.1 rad level has 1 sigma, the
  0.8 rad level 8 sigma). ``--perturbation disturbance`` or ``noise``
  applies only one of the two.

A *step* is an MPC step: the MPC replans at 20 Hz, so ``--steps 400`` (the
paper's "within 400 steps") is 20 s of simulated time; the controller runs
at 100 Hz and the PD and PyBullet at 1 kHz in between.

Per trial (one record in ``OUT/trials.jsonl``): the orientation error
(geodesic angle between the true and the target orientation) and the
position error (distance of the object's centre from its target, the start
position) as mean over the run's controller ticks, final and max (Fig. 7
plots each trial's mean over all the study's steps, the last error held
after an early end: `held_mean`); whether
the object was *dropped*: its centre got more than ``--drop-distance``
(0.03 m, half the sphere's radius) from its start at any time, or the
plant ended the run because the object left its 0.1 m bound; the status
(``ok``; ``diverged`` or ``mpc_error``: the run ended early, its errors are
over the part that ran; ``error``: an exception, no errors); the seed, the
wall and the CPU time.

Seeds: trial i uses seed ``--seed + i`` at every level and for every
controller (common random numbers): the same start posture perturbation,
the same direction of the Euler disturbance (scaled by the level) and the
same noise sequence, so the curves compare controllers and levels on the
same draws.

Per level and controller (``OUT/summary.json``, a pure function of
``trials.jsonl``): mean and standard deviation (population, ddof = 0) of the
trials' mean orientation and position errors (and of their final errors)
over the trials that have errors (dropped ones included), the number of
trials, errors, early ends and drops, and the MPC steps the trials ran (a
trial that the plant ends when the object is 0.1 m away runs fewer);
``OUT/robustness.md`` tables them.
``OUT/timing.json`` has the wall and CPU times; the plots are ``OUT/robustness.png`` and ``.pdf`` (rotation and
position error vs level, mean line and +- half std band per controller,
like Fig. 7; drawn by `crocoddyl_cqdc.viz.plots.robustness`) and
``OUT/robustness_dropped`` (the fraction of dropped trials).

    cqdc experiment robustness --levels 0.1 0.2 ... 0.8 --trials 100 --steps 400 \\
        --controllers contact open-loop --workers N --out DIR [--ray-address ADDR]
    cqdc experiment robustness --summarize DIR
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import options
from ..cli.checks import make_folder
from ..control import CONTROLLERS as REGISTERED
from ..errors import UsageError
from ..loop import MPC_PERIOD
from ..metrics import agreement_figures
from ..planning.references import YAW_RATE
from ..systems import SPECS
from .designs import DESIGNS, configure
from .run import NOISE_TARGETS, TASKS, RunConfig
from .trials import TRIALS_FILE, Trial, latest_records, read_records, run_trials

SYSTEM = "free_sphere"
LEVELS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
"""The paper's levels: the disturbance's standard deviation [rad]."""
TRIALS = 100
STEPS = 400
"""MPC steps of a trial: ``steps * loop.MPC_PERIOD`` seconds."""
CONTROLLERS = ("contact", "open-loop")
NOISE_TARGET = "mpc"
"""The paper perturbs "the dimensions of hand, object position, and quaternion in x": the
MPC's state, not what the controller sees."""
NOISE_UNIT = 0.1
"""The level [rad] whose measurement noise is one sigma (noise multiple = level / NOISE_UNIT)."""
DROP_DISTANCE = 0.03
"""The object is dropped once its centre is farther than this from its start [m]."""
PERTURBATIONS = ("both", "disturbance", "noise")
STUDY_FILE = "study.json"
SUMMARY_FILE = "summary.json"
TIMING_FILE = "timing.json"

_FIXED = ("system", "task", "steps", "seed", "perturbation", "noise_unit", "noise_target",
          "drop_distance", "rate", "goal_angle", "contacts", "design")
"""Study parameters that change results but are not in a trial's key: a resumed study must
keep them (levels, trials and controllers may change: they only add or leave out trials)."""


def trial_key(controller: str, level: float, index: int) -> str:
    return f"{controller}/{level:g}/{index}"


def trial_config(controller: str, level: float, index: int, *, steps: int = STEPS,
                 task: str = "yaw", seed: int = 0, perturbation: str = "both",
                 noise_unit: float = NOISE_UNIT, mpc_threads: int | None = 1,
                 noise_target: str = NOISE_TARGET, **overrides: Any) -> RunConfig:
    """The run of one trial: ``steps`` MPC steps of ``controller`` at ``level``."""
    if perturbation not in PERTURBATIONS:
        raise ValueError(f"unknown perturbation {perturbation!r}; "
                         f"valid: {', '.join(PERTURBATIONS)}")
    disturbance = level if perturbation in ("both", "disturbance") else 0.0
    noise = level / noise_unit if perturbation in ("both", "noise") else 0.0
    mpc = None if mpc_threads is None else replace(SPECS[SYSTEM].mpc, nthreads=mpc_threads)
    return RunConfig(system=SYSTEM, controller=controller, plant="pybullet",
                     duration=steps * MPC_PERIOD, seed=seed + index, task=task,
                     measurement_noise=noise, noise_target=noise_target,
                     euler_disturbance=disturbance, mpc=mpc, **overrides)


def make_trials(levels: Sequence[float] = LEVELS, trials: int = TRIALS,
                controllers: Sequence[str] = CONTROLLERS, *, steps: int = STEPS,
                task: str = "yaw", seed: int = 0, perturbation: str = "both",
                noise_unit: float = NOISE_UNIT, mpc_threads: int | None = 1,
                rate: float = YAW_RATE, noise_target: str = NOISE_TARGET,
                contacts: str = "fingertips", design: str = "default") -> list[Trial]:
    """Every trial of a study, level by level (the first levels finish first), each under
    the plan-plant ``design`` (`experiments.designs.DESIGNS`)."""
    out = []
    for level in levels:
        for index in range(trials):
            for controller in controllers:
                config = trial_config(controller, level, index, steps=steps, task=task, seed=seed,
                                      perturbation=perturbation, noise_unit=noise_unit,
                                      mpc_threads=mpc_threads, rate=rate,
                                      noise_target=noise_target, contacts=contacts)
                config = configure(DESIGNS[design], config)
                out.append(Trial(trial_key(controller, level, index), config,
                                 {"controller": controller, "level": float(level),
                                  "trial": index, "euler_disturbance_rad": config.euler_disturbance,
                                  "noise_multiple": config.measurement_noise}))
    return out


def summarize_run(metrics: dict[str, Any]) -> dict[str, Any]:
    """What a trial's record keeps of its run's metrics (module level: picklable)."""
    keep = ("orientation_error_rad", "position_error_m", "simulated_s", "realtime_factor",
            "mpc_solve_ms", "rotation_rad")
    record = {key: metrics[key] for key in keep if key in metrics}
    record["mpc_steps"] = int(math.ceil(round(metrics.get("simulated_s", 0.0) / MPC_PERIOD, 6)))
    figures = agreement_figures(metrics)
    record["rotation_agreement"] = figures["rotation_agreement"]
    record["force_agreement"] = figures["force_agreement"]
    return record


def is_dropped(record: dict[str, Any], drop_distance: float = DROP_DISTANCE) -> bool | None:
    """The object's centre got farther than ``drop_distance`` from its start, or the plant
    ended the run because the object left its bound (0.1 m); None: no errors recorded."""
    position = record.get("position_error_m")
    if not position:
        return None
    left = record.get("status") == "diverged" and "from its start" in record.get("reason", "")
    return bool(position["max"] > drop_distance or left)


def _stats(values: list[float]) -> dict[str, float | None]:
    if not values:
        return {"mean": None, "std": None}
    array = np.asarray(values, float)
    return {"mean": float(array.mean()), "std": float(array.std())}


def held_mean(record: dict[str, Any], metric: str, steps: int | None) -> float:
    """A trial's mean error over all ``steps`` MPC steps, its last error held after an early end.

    A run that the plant ends early (the object 0.1 m away) has errors over the part that
    ran only; a dropped object stays dropped, so its final error stands for the rest
    (weighted by time). Without ``steps`` (or for a full run) it is the recorded mean.
    """
    error = record[metric]
    ran = record.get("simulated_s")
    if steps is None or ran is None:
        return error["mean"]
    duration = steps * MPC_PERIOD
    if ran >= duration - 1e-9:
        return error["mean"]
    return (error["mean"] * ran + error["final"] * (duration - ran)) / duration


def summarize(records: list[dict[str, Any]], drop_distance: float = DROP_DISTANCE,
              steps: int | None = None) -> dict[str, Any]:
    """Per controller and level: error statistics and counts (independent of record order).

    ``orientation_error_rad`` and ``position_error_m`` are over each trial's
    `held_mean` (all ``steps`` MPC steps, the last error held after an early
    end: Fig. 7's errors); the ``*_ran`` ones over the recorded part only.
    """
    cells: dict[str, dict[float, list[dict[str, Any]]]] = {}
    for record in sorted(records, key=lambda r: (r["controller"], r["level"], r["trial"])):
        levels = cells.setdefault(record["controller"], {})
        levels.setdefault(float(record["level"]), []).append(record)
    out: dict[str, Any] = {}
    for controller, levels in cells.items():
        rows = []
        for level in sorted(levels):
            runs = levels[level]
            measured = [r for r in runs if r.get("orientation_error_rad")]
            dropped = [r for r in measured if is_dropped(r, drop_distance)]
            rows.append({
                "level": level, "trials": len(runs),
                "errors": sum(r["status"] == "error" for r in runs),
                "ended_early": sum(r["status"] in ("diverged", "mpc_error") for r in runs),
                "dropped": len(dropped),
                "drop_rate": len(dropped) / len(measured) if measured else None,
                "measured": len(measured),
                "orientation_error_rad": _stats(
                    [held_mean(r, "orientation_error_rad", steps) for r in measured]),
                "position_error_m": _stats([held_mean(r, "position_error_m", steps)
                                            for r in measured]),
                "orientation_error_rad_ran": _stats(
                    [r["orientation_error_rad"]["mean"] for r in measured]),
                "position_error_m_ran": _stats([r["position_error_m"]["mean"] for r in measured]),
                "final_orientation_error_rad": _stats(
                    [r["orientation_error_rad"]["final"] for r in measured]),
                "final_position_error_m": _stats(
                    [r["position_error_m"]["final"] for r in measured]),
                "mpc_steps_run": _stats([r["mpc_steps"] for r in measured if "mpc_steps" in r]),
                "rotation_agreement": _stats([r["rotation_agreement"] for r in measured
                                              if r.get("rotation_agreement") is not None]),
                "seeds": [r["seed"] for r in runs],
            })
        out[controller] = rows
    return out


def timing(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Wall and CPU time per trial and per MPC step by controller (machine-dependent, so
    not in summary.json)."""
    out: dict[str, Any] = {}
    for controller in sorted({r["controller"] for r in records}):
        runs = [r for r in records if r["controller"] == controller and r.get("wall_s")]
        steps = float(sum(r.get("mpc_steps", 0) for r in runs))
        cell: dict[str, Any] = {"trials": len(runs), "mpc_steps": int(steps)}
        for field in ("wall_s", "cpu_s"):
            values = [r[field] for r in runs if r.get(field) is not None]
            cell.update({f"{field}_{k}": v for k, v in _stats(values).items()})
            cell[f"{field}_per_mpc_step"] = (float(np.sum(values) / steps)
                                             if values and steps and len(values) == len(runs)
                                             else None)
        out[controller] = cell
    return out


def write_summary(out: Path | str, study: dict[str, Any] | None = None) -> dict[str, Any]:
    """Rewrite ``summary.json``, ``robustness.md``, ``timing.json`` and the plots from
    ``out/trials.jsonl``."""
    out = Path(out)
    if study is None:
        path = out / STUDY_FILE
        study = json.loads(path.read_text()) if path.is_file() else {}
    records = [r for r in latest_records(out) if "controller" in r and "level" in r]
    drop = float(study.get("drop_distance", DROP_DISTANCE))
    summary = {"study": {key: study[key] for key in sorted(study) if key in _FIXED},
               "definitions": {
                   "level": "std of the one-off Euler-angle disturbance [rad]",
                   "noise_multiple": f"level / {study.get('noise_unit', NOISE_UNIT)} x sigma "
                                     "(0.03 rad, 1 mm, 0.01) per controller tick",
                   "step": f"one MPC step, {MPC_PERIOD} s",
                   "errors": "per trial: mean over the run's 100 Hz ticks, over all the "
                             "study's steps with the last error held after an early end "
                             "(*_ran: over the part that ran); here mean and std (ddof 0) "
                             "over the trials with errors",
                   "dropped": f"object centre more than {drop} m from its start at any time"},
               "trials_recorded": len(records),
               "controllers": summarize(records, drop, study.get("steps"))}
    (out / SUMMARY_FILE).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    (out / TIMING_FILE).write_text(json.dumps(timing(records), indent=2) + "\n")
    (out / MARKDOWN_FILE).write_text(markdown(summary))
    summary["plots"] = [str(p) for p in plot(summary["controllers"], out, records,
                                              study.get("steps"))]
    return summary


MARKDOWN_FILE = "robustness.md"
_DEFAULTS = {"seed": 0, "perturbation": PERTURBATIONS[0], "noise_unit": NOISE_UNIT,
             "noise_target": NOISE_TARGET, "drop_distance": DROP_DISTANCE, "rate": 0.79,
             "contacts": "fingertips", "design": "default"}
"""`cqdc experiment robustness`'s defaults: a command line names only the settings that differ."""


def _mean_std(stats: dict[str, float | None], scale: float = 1.0, digits: int = 2) -> str:
    if stats["mean"] is None:
        return "n/a"
    return f"{scale * stats['mean']:.{digits}f} +- {scale * stats['std']:.{digits}f}"


def _most_trials(cells: dict[str, list[dict[str, Any]]]) -> int:
    """The trials of the fullest level of a summary's ``controllers``."""
    return max((row["trials"] for rows in cells.values() for row in rows), default=0)


def command(summary: dict[str, Any]) -> str:
    """The `cqdc experiment robustness` command line that regenerates ``summary``."""
    study, cells = summary["study"], summary["controllers"]
    levels = sorted({row["level"] for rows in cells.values() for row in rows})
    trials = _most_trials(cells)
    words = ["cqdc experiment robustness", f"--task {study.get('task', 'yaw')}",
             "--levels " + " ".join(f"{level:g}" for level in levels), f"--trials {trials}",
             f"--steps {study.get('steps', STEPS)}", "--controllers " + " ".join(cells)]
    words += [f"--{key.replace('_', '-')} {study[key]:g}" if isinstance(study[key], float)
              else f"--{key.replace('_', '-')} {study[key]}"
              for key, default in _DEFAULTS.items() if key in study and study[key] != default]
    return " ".join(words)


def markdown(summary: dict[str, Any]) -> str:
    """``robustness.md`` from ``summary.json``: per level, each controller's mean errors
    (+- std over the trials) and its dropped trials."""
    study, cells = summary["study"], summary["controllers"]
    steps, seed = study.get("steps", STEPS), study.get("seed", 0)
    trials = _most_trials(cells)
    header = ["level [rad]"]
    for controller in cells:
        header += [f"{controller}: rotation error [rad]", "position error [mm]", "dropped",
                   "plant/plan rotation"]
    lines = [f"### Robustness: {study.get('system', SYSTEM)}, {study.get('task', 'yaw')} task, "
             f"{steps} MPC steps ({steps * MPC_PERIOD:g} s), up to {trials} trials a level "
             f"(seeds {seed}-{seed + trials - 1})", "", f"`{command(summary)}`", "",
             "Mean +- standard deviation over the trials of each trial's mean error (its last "
             "error held after an early end); dropped: the trials whose object got farther than "
             f"{study.get('drop_distance', DROP_DISTANCE):g} m from its start, of those measured.",
             "", "| " + " | ".join(header) + " |", "|---" * len(header) + "|"]
    rows = {controller: {row["level"]: row for row in rows} for controller, rows in cells.items()}
    for level in sorted({level for by_level in rows.values() for level in by_level}):
        line = [f"{level:g}"]
        for by_level in rows.values():
            row = by_level.get(level)
            line += (["n/a"] * 4 if row is None else
                     [_mean_std(row["orientation_error_rad"]),
                      _mean_std(row["position_error_m"], 1e3, 0),
                      f"{row['dropped']}/{row['measured']}",
                      _mean_std(row.get("rotation_agreement", {"mean": None}))])
        lines.append("| " + " | ".join(line) + " |")
    return "\n".join(lines) + "\n"


def plot(cells: dict[str, list[dict[str, Any]]], out: Path, records: list[dict[str, Any]],
         steps: int | None = None) -> list[Path]:
    """Fig. 7 from a summary and its records: error vs level per controller (mean and
    +- half std band, `viz.plots.robustness`) and the fraction of dropped trials."""
    from ..viz import plots

    if not cells:
        return []
    panels = {}
    for metric, error_label, scale in _PANELS:
        levels, errors = _error_arrays(cells, records, metric, steps)
        panels[error_label] = {c: scale * e for c, e in errors.items()}
    paths = list(plots.robustness(out, levels, panels, level_label=LEVEL_LABEL, name="robustness"))
    drops = {controller: ([r["level"] for r in rows if r["drop_rate"] is not None],
                          [r["drop_rate"] for r in rows if r["drop_rate"] is not None])
             for controller, rows in cells.items()}
    return paths + list(plots.drop_rates(out, drops, level_label="disturbance std [rad]",
                                         name="robustness_dropped"))


def _error_arrays(cells: dict[str, list[dict[str, Any]]], records: list[dict[str, Any]],
                  metric: str, steps: int | None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(levels, {controller: (n_levels, n_trials) per-trial mean errors, NaN-padded})."""
    levels = np.array(sorted({row["level"] for rows in cells.values() for row in rows}))
    width = max(1, max(row["trials"] for rows in cells.values() for row in rows))
    errors = {}
    for controller in cells:
        array = np.full((len(levels), width), np.nan)
        for r in records:
            if r["controller"] == controller and r.get(metric):
                row = int(np.searchsorted(levels, float(r["level"])))
                column = np.where(np.isnan(array[row]))[0]
                if column.size:
                    array[row, column[0]] = held_mean(r, metric, steps)
        errors[controller] = array
    return levels, errors


LEVEL_LABEL = "disturbance std [rad] (noise: level / 0.1 x sigma)"
_PANELS = (("orientation_error_rad", "mean rotation error [rad]", 1.0),
           ("position_error_m", "mean position error [mm]", 1e3))


def _check_study(out: Path, study: dict[str, Any]) -> None:
    """Write ``study.json``, or check that a resumed study keeps its fixed parameters."""
    path = out / STUDY_FILE
    if path.is_file():
        before = json.loads(path.read_text())
        before.setdefault("contacts", "fingertips")  # studies from before --contacts
        before.setdefault("design", "default")  # and from before --design
        changed = [f"{key} {before.get(key)!r} -> {study[key]!r}" for key in _FIXED
                   if before.get(key) != study[key]]
        if changed:
            raise UsageError(f"{out} holds a study with other settings ({'; '.join(changed)}): "
                             "use another --out, or the same settings to resume")
    elif (out / TRIALS_FILE).is_file():
        raise UsageError(f"{out}/{TRIALS_FILE} exists but {STUDY_FILE} does not: use another --out")
    make_folder(out)
    path.write_text(json.dumps(study, indent=2, sort_keys=True) + "\n")


def parents() -> list[argparse.ArgumentParser]:
    """The shared options the study takes (`crocoddyl_cqdc.cli.options`)."""
    return [options.rate(), options.seed("trial i has seed SEED + i (default %(default)s)"),
            options.contacts(), options.design(), options.workers(), options.ray_address(),
            options.out(None, "study folder (default runs/robustness-TASK)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--levels", type=options.non_negative_float, nargs="+",
                        default=list(LEVELS),
                        help="disturbance std per level [rad] (default 0.1 ... 0.8)")
    parser.add_argument("--trials", type=options.positive_int, default=TRIALS,
                        help=f"trials per level and controller (default {TRIALS})")
    parser.add_argument("--steps", type=options.positive_int, default=STEPS,
                        help=f"MPC steps per trial, {MPC_PERIOD} s each (default {STEPS} = 20 s)")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS),
                        choices=tuple(REGISTERED), metavar="NAME",
                        help="low-level controllers: some of %(choices)s "
                             "(default contact open-loop)")
    parser.add_argument("--task", default="yaw", choices=TASKS,
                        help="yaw (turn about the vertical at --rate, the paper's) or goal "
                             "(an SO(3) goal a quarter turn about the vertical)")
    parser.add_argument("--perturbation", default="both", choices=PERTURBATIONS,
                        help="both (default), disturbance (Euler angles only) or noise (only)")
    parser.add_argument("--noise-unit", type=options.positive_float, default=NOISE_UNIT,
                        help="level with 1 sigma of noise: multiple = level / this (default 0.1)")
    parser.add_argument("--noise-target", default=NOISE_TARGET, choices=NOISE_TARGETS,
                        help="who sees the noise: mpc (default: the MPC's state x at each MPC "
                             "step, the paper's) or all (the MPC and the controller, every tick)")
    parser.add_argument("--drop-distance", type=options.positive_float, default=None,
                        help="dropped: the object's centre this far from its start [m] "
                             "(default 0.03; with --summarize it overrides the study's)")
    parser.add_argument("--mpc-threads", type=options.positive_int, default=1,
                        help="OpenMP threads of each trial's MPC (default 1: parallel over trials)")
    parser.add_argument("--retry-errors", action="store_true",
                        help="rerun the trials recorded with status error")
    parser.add_argument("--summarize", nargs="?", type=Path, const=True, default=None,
                        metavar="DIR", help="only rewrite summary.json and the plots from "
                                            "DIR/trials.jsonl (DIR defaults to --out)")


def main(args: argparse.Namespace) -> int:
    """Run (or resume) the study, then write the summary and plots."""
    from tqdm import tqdm

    if args.summarize is not None:
        out = args.out if args.summarize is True else args.summarize
        if out is None:
            raise UsageError("--summarize needs a folder: --summarize DIR or --out DIR")
        if not (out / TRIALS_FILE).is_file():
            raise UsageError(f"no {TRIALS_FILE} in {out}")
        study = None
        if args.drop_distance is not None:
            path = out / STUDY_FILE
            study = {**(json.loads(path.read_text()) if path.is_file() else {}),
                     "drop_distance": args.drop_distance}
        _report(write_summary(out, study), out)
        return 0
    out = args.out or Path(f"runs/robustness-{args.task}")
    if args.drop_distance is None:
        args.drop_distance = DROP_DISTANCE
    study = {"system": SYSTEM, "task": args.task, "steps": args.steps, "seed": args.seed,
             "perturbation": args.perturbation, "noise_unit": args.noise_unit,
             "noise_target": args.noise_target, "drop_distance": args.drop_distance, "rate": args.rate,
             "goal_angle": RunConfig.goal_angle, "levels": list(args.levels),
             "trials": args.trials, "controllers": list(args.controllers),
             "contacts": args.contacts, "design": args.design}
    _check_study(out, study)
    todo = make_trials(args.levels, args.trials, args.controllers, steps=args.steps,
                       task=args.task, seed=args.seed, perturbation=args.perturbation,
                       noise_unit=args.noise_unit, mpc_threads=args.mpc_threads, rate=args.rate,
                       noise_target=args.noise_target, contacts=args.contacts,
                       design=args.design)
    finished = {r["key"] for r in read_records(out)
                if not (args.retry_errors and r.get("status") == "error")}
    done = sum(t.key in finished for t in todo)
    counts = {"error": 0, "dropped": 0}
    start = time.perf_counter()
    with tqdm(total=len(todo), initial=done, unit="trial", desc="robustness", smoothing=0.1) as bar:
        def record(r: dict[str, Any]) -> None:
            counts["error"] += r["status"] == "error"
            counts["dropped"] += bool(is_dropped(r, args.drop_distance))
            bar.set_postfix(errors=counts["error"], dropped=counts["dropped"], refresh=False)
            bar.update()

        try:
            run_trials(todo, out, workers=args.workers, ray_address=args.ray_address,
                       summarize=summarize_run, on_record=record, retry_errors=args.retry_errors)
        except KeyboardInterrupt:
            bar.close()
            print(f"interrupted: {len(read_records(out))} trials are in {out}/{TRIALS_FILE}; "
                  "rerun the same command to resume")
            return 130
        except (RuntimeError, ConnectionError) as error:  # e.g. Ray missing or unreachable
            raise UsageError(f"{error} ({len(read_records(out))} trials are in "
                             f"{out}/{TRIALS_FILE})".replace("\n", " ")) from None
    ran = len(todo) - done
    wall = time.perf_counter() - start
    if ran:
        print(f"{ran} trials in {wall:.0f} s ({60 * ran / wall:.2f} trials/min)")
    _report(write_summary(out, study), out)
    return 0


def _report(summary: dict[str, Any], out: Path) -> None:
    print(f"{'controller':<18} {'level':>5} {'n':>4} {'drop':>4} {'err':>3}  "
          f"{'rotation err [rad]':>18}  {'position err [mm]':>17}")
    for controller, rows in summary["controllers"].items():
        for r in rows:
            rot, pos = r["orientation_error_rad"], r["position_error_m"]
            rot_text = "n/a" if rot["mean"] is None else f"{rot['mean']:.3f} +- {rot['std']:.3f}"
            pos_text = ("n/a" if pos["mean"] is None
                        else f"{1e3 * pos['mean']:.1f} +- {1e3 * pos['std']:.1f}")
            print(f"{controller:<18} {r['level']:>5g} {r['trials']:>4} {r['dropped']:>4} "
                  f"{r['errors']:>3}  {rot_text:>18}  {pos_text:>17}")
    print(f"wrote {out}/{SUMMARY_FILE}, {MARKDOWN_FILE}, {TIMING_FILE}" +
          "".join(f", {Path(p).name}" for p in summary.get("plots", [])))

"""Complex tasks (Fig. 8): the valve turned by finger gaiting, the free sphere held at an SO(3) goal under disturbances.

Two tasks, each with the contact controller and without it (open loop):

- ``valve``: ``rotz_valve`` commanded at the paper's yaw rate (`YAW_RATE`) for 20 s; the fingers
  push the capsule aside and step over it (the valve's sinusoidal reset
  reference). The valve's contact controller starts each plan's ``q_d`` on
  the plan's set-point (its `SceneSpec.contact`); ``contact-paper``
  runs it in the paper's form. Reported: total rotation, turns, mean rate,
  contact events per finger (makes/breaks: the pushing and stepping over),
  slippage, the hinge torques of planned and measured fingertip forces.
- ``sphere``: ``free_sphere`` with task ``"goal"`` (an SO(3) goal a quarter
  turn about the vertical, held) while spatial force disturbances hit the
  object during 2.0-2.5 s and the ring finger's distal link during
  10.0-10.5 s (`crocoddyl_cqdc.loop.Disturbance`). Reported: orientation
  and position errors (mean, final, max; and the mean over the last second
  before each disturbance and over the last second of the run).

Runs go in parallel (``--workers``) and are resumable: every run keeps its
folder ``OUT/<task>/<controller>`` (metrics.json, timeseries.npy, plans.npy)
and a run whose metrics.json exists is not run again. Writes ``OUT/complex.json`` and, for
the sphere, the tracking-error plot of each controller
(``OUT/tracking_<controller>.png``/``.pdf``, `viz.plots.tracking_errors`)
and the valve's yaw and contacts (``OUT/valve_<controller>.png``,
`viz.plots.finger_gaiting`); ``OUT/complex.md`` tables the report (`markdown`).

    cqdc experiment complex [--tasks valve sphere] [--controllers contact contact-paper ...]
                            [--valve-duration 20] [--sphere-duration 15] [--workers 2] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import options
from ..cli.checks import check_runs, make_folder
from ..control import CONTROLLERS as REGISTERED, ContactControllerParams
from ..loop import Disturbance
from ..metrics import agreement_table
from ..recording import SeriesWriter, read_series
from .run import RunConfig, execute, make_task

TASKS = ("valve", "sphere")
CONTROLLERS = ("contact", "contact-paper", "open-loop-knots", "open-loop-setpoint")
"""With the contact controller, and the two open-loop executions of the plan ("w/o ctrl").
``contact-paper`` is the contact controller in the paper's form on the valve, without the
valve's own settings (`SceneSpec.contact`); on the sphere it is ``contact``."""

VARIANTS = {"contact-paper": ("contact", ContactControllerParams())}
"""Run labels that are a registered controller with parameters: label -> (controller, params)."""

OBJECT_FORCE = (0.5, 0.5, 0.0)
"""Force on the free sphere during 2.0-2.5 s [N] (world frame): half the sphere's weight
sideways (the model's 1 kg object would slide off under a larger push at its 10 1/s damping)."""
OBJECT_TORQUE = (0.0, 0.0, 0.01)
"""Torque on the free sphere during 2.0-2.5 s [N m]: the "spatial" part of the disturbance."""
RING_FORCE = (0.0, 1.5, 0.0)
"""Force on the ring finger's distal link during 10.0-10.5 s [N]: about twice the tip force
the 0.7 N m joints hold at a 5 cm lever."""


def disturbances(sphere_duration: float, object_window: tuple[float, float] = (2.0, 2.5),
                 ring_window: tuple[float, float] = (10.0, 10.5)) -> tuple[Disturbance, ...]:
    """The paper's two disturbances (those that start within the run)."""
    out = [Disturbance("object", *object_window, OBJECT_FORCE, OBJECT_TORQUE),
           Disturbance("ring", *ring_window, RING_FORCE)]
    return tuple(d for d in out if d.start < sphere_duration)


def configs(tasks: tuple[str, ...], controllers: tuple[str, ...], valve_duration: float,
            sphere_duration: float, seed: int = 0, contacts: str = "fingertips",
            torque_limit: float | None = None) -> dict[tuple[str, str], RunConfig]:
    """(task, controller) -> the run's configuration; ``torque_limit`` changes the hand's."""
    out: dict[tuple[str, str], RunConfig] = {}
    for label in controllers:
        controller, params = VARIANTS.get(label, (label, None))
        if "valve" in tasks:
            out["valve", label] = RunConfig(system="rotz_valve", controller=controller,
                                            duration=valve_duration, seed=seed, task="yaw",
                                            contacts=contacts, contact=params
                                            ).with_torque_limit(torque_limit)
        if "sphere" in tasks and label not in VARIANTS:
            out["sphere", label] = RunConfig(system="free_sphere", controller=controller,
                                             duration=sphere_duration, seed=seed, task="goal",
                                             disturbances=disturbances(sphere_duration),
                                             contacts=contacts
                                             ).with_torque_limit(torque_limit)
    return out


def hinge_torques(system, qs: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Torque of each fingertip's force about the hinge [N m], (ticks, 4): ``G_i' F_i`` at
    the configurations ``qs`` (ticks, nq), with ``forces`` (ticks, 4, 3) on the object, world
    frame (planned or measured), applied at the fingertips' witness points on the object."""
    from ..control.contact_frames import ContactFrameComputer

    frames = ContactFrameComputer(system)
    out = np.empty(forces.shape[:2])
    for k, q in enumerate(qs):
        G = frames.compute(q).G  # (4, 3, 1)
        out[k] = np.einsum("ij,ij->i", G[:, :, 0], forces[k])
    return out


def torque_balance(torques: np.ndarray) -> dict[str, float]:
    """``net``: mean of the summed torque; ``squeeze``: mean of the sum of the fingers'
    |torques|; ``net_share``: net / squeeze (1: every finger turns the valve the same way; near 0:
    the fingers' torques cancel, i.e. the force is an internal squeeze)."""
    net = float(np.mean(torques.sum(axis=1)))
    squeeze = float(np.mean(np.abs(torques).sum(axis=1)))
    return {"net": net, "squeeze": squeeze, "net_share": net / squeeze if squeeze > 0.0 else 0.0}


def _window_mean(times: np.ndarray, values: np.ndarray, start: float, end: float) -> float | None:
    mask = (times >= start) & (times < end)
    return float(values[mask].mean()) if mask.any() else None


def summarize(task: str, config: RunConfig, folder: Path) -> dict[str, Any]:
    """The task's numbers from the run's metrics and series."""
    from ..metrics import object_yaw, tracking_errors
    from ..systems import load_system

    metrics = json.loads((folder / "metrics.json").read_text())
    keep = ("status", "reason", "rotation_rad", "rotation_speed_rad_s", "avg_slippage",
            "avg_joint_speed_rad_s", "contact_events", "orientation_error_rad", "position_error_m",
            "peak_torque_nm", "rms_torque_nm", "realtime_factor", "simulated_s")
    result = {key: metrics[key] for key in keep if key in metrics}
    result["agreement"] = metrics.get("agreement")
    log = read_series(folder / SeriesWriter.SERIES_FILE)
    times = log["t"]
    system = load_system(config.system, contacts=config.contacts)
    if task == "valve" and "rotation_rad" in result:
        result["turns"] = abs(result["rotation_rad"]) / (2.0 * np.pi)
        yaw = object_yaw(system, log["q"])
        result["yaw_at_s"] = {f"{s:g}": float(yaw[min(np.searchsorted(times, s), yaw.size - 1)] - yaw[0])
                              for s in (5.0, 10.0, 15.0, 20.0) if s <= times[-1] + 1e-9}
        # The plan's fingertip forces mostly cancel about the hinge (a squeeze the smoothed
        # model exerts at a distance); the measured ones show what actually turned the valve.
        result["hinge_torque_nm"] = {
            name: torque_balance(hinge_torques(system, log["q"], log[key]))
            for name, key in (("planned", "planned_forces"), ("measured", "tactile_true"))}
    if task == "sphere" and len(times):
        errors, _ = tracking_errors(system, log["q"], times, make_task(system, config).targets)
        windows = {"before_object_1s": (1.0, 2.0), "before_ring_1s": (9.0, 10.0),
                   "last_1s": (times[-1] - 1.0, times[-1] + 1.0)}
        result["orientation_error_window_rad"] = {name: _window_mean(times, errors, *w)
                                                  for name, w in windows.items()}
    return result


def plot(task: str, controller: str, config: RunConfig, folder: Path, out: Path) -> list[str]:
    """The task's figure for one controller (PNG + PDF paths)."""
    from ..metrics import object_yaw, tracking_errors
    from ..systems import load_system
    from ..viz import plots

    log = read_series(folder / SeriesWriter.SERIES_FILE)
    times = log["t"]
    if len(times) < 2:
        return []
    system = load_system(config.system, contacts=config.contacts)
    if task == "sphere":
        errors, positions = tracking_errors(system, log["q"], times,
                                            make_task(system, config).targets)
        paths = plots.tracking_errors(out, times, errors, positions,
                                      disturbances=[(d.start, d.end) for d in config.disturbances],
                                      name=f"tracking_{controller}",
                                      title=f"Free sphere, SO(3) goal held: {controller}")
    else:
        paths = plots.finger_gaiting(out, times, log["phi"], object_yaw(system, log["q"]),
                                     name=f"valve_{controller}",
                                     title=f"Valve: finger gaiting ({controller})")
    return [str(p) for p in paths]


def _number(value: float | None, scale: float = 1.0, digits: int = 2) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def _valve_rows(entries: dict[str, dict[str, Any]]) -> list[str]:
    from ..systems.allegro import FINGERS
    from .gaiting import finger_events

    lines = ["| controller | status | turns | rate [rad/s] | slippage | makes/breaks ("
             + ", ".join(FINGERS) + ") | hinge torque, planned: net / squeeze [N m] "
             "| measured: net / squeeze [N m] |", "|---|---|---|---|---|---|---|---|"]
    for controller, e in entries.items():
        torques = e.get("hinge_torque_nm") or {}
        balance = [" / ".join(_number(torques[k].get(part), digits=4) for part in ("net", "squeeze"))
                   if k in torques else "n/a" for k in ("planned", "measured")]
        cells = [controller, e.get("status") or "n/a", _number(e.get("turns")),
                 _number(e.get("rotation_speed_rad_s")), _number(e.get("avg_slippage"), 1e3),
                 ", ".join(finger_events(e.get("contact_events"))), *balance]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _sphere_rows(entries: dict[str, dict[str, Any]]) -> list[str]:
    lines = ["| controller | status | orientation error, mean / final / max [rad] "
             "| 1 s before the object's push | 1 s before the ring's push | last 1 s "
             "| final position error [mm] |", "|---|---|---|---|---|---|---|"]
    for controller, e in entries.items():
        error = e.get("orientation_error_rad") or {}
        window = e.get("orientation_error_window_rad") or {}
        position = e.get("position_error_m") or {}
        cells = [controller, e.get("status") or "n/a",
                 " / ".join(_number(error.get(k)) for k in ("mean", "final", "max")),
                 *(_number(window.get(k)) for k in ("before_object_1s", "before_ring_1s", "last_1s")),
                 _number(position.get("final"), 1e3, 1)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def markdown(report: dict[str, Any]) -> str:
    """``complex.md`` from ``complex.json``: one table per task, a row per controller."""
    tasks = report["tasks"]
    controllers = list(dict.fromkeys(c for entries in tasks.values() for c in entries))
    seed = report.get("seed", 0)
    durations = {"valve": report.get("valve_duration_s"), "sphere": report.get("sphere_duration_s")}
    words = ["cqdc experiment complex", "--tasks " + " ".join(tasks),
             "--controllers " + " ".join(controllers),
             *(f"--{task}-duration {durations[task]:g}" for task in tasks
               if durations[task] is not None), f"--seed {seed}"]
    lines = [f"### Complex tasks: seed {seed}", "", f"`{' '.join(words)}`", ""]
    if "valve" in tasks:
        lines += [f"#### Valve, {_number(durations['valve'], digits=0)} s", "",
                  "Slippage in 1e-3 m^2/s^2; hinge torques of the fingertip forces, planned and "
                  "measured in PyBullet (net: the mean of their sum; squeeze: the mean of the sum "
                  "of their magnitudes).", "", *_valve_rows(tasks["valve"]), ""]
    if "sphere" in tasks:
        pushes = ", ".join(f"{d['target']} {d['start']:g}-{d['end']:g} s"
                           for d in report.get("disturbances", []))
        lines += [f"#### Free sphere, SO(3) goal, {_number(durations['sphere'], digits=0)} s, "
                  f"pushes: {pushes or 'none'}", "",
                  "Orientation error to the goal; the windows are mean errors over 1 s.", "",
                  *_sphere_rows(tasks["sphere"]), ""]
    lines += ["#### Plan against plant", "",
              *agreement_table({f"{task}/{controller}": entry for task, entries in tasks.items()
                                for controller, entry in entries.items()}), ""]
    return "\n".join(lines)


def run(tasks: tuple[str, ...], controllers: tuple[str, ...], out: Path, *,
        valve_duration: float = 20.0, sphere_duration: float = 15.0, seed: int = 0,
        workers: int | None = None, contacts: str = "fingertips", make_plots: bool = True,
        torque_limit: float | None = None) -> dict[str, Any]:
    """Run every (task, controller) not yet in ``out``; write ``out/complex.json``; return it."""
    from concurrent.futures import ProcessPoolExecutor

    out.mkdir(parents=True, exist_ok=True)
    todo = configs(tasks, controllers, valve_duration, sphere_duration, seed, contacts,
                   torque_limit)
    folders = {key: out / key[0] / key[1] for key in todo}
    pending = [key for key in todo if not (folders[key] / "metrics.json").is_file()]
    if workers == 1 or len(pending) <= 1:
        for key in pending:
            execute(todo[key], folders[key])
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for future in [pool.submit(execute, todo[key], folders[key]) for key in pending]:
                future.result()
    report: dict[str, Any] = {"seed": seed, "valve_duration_s": valve_duration,
                              "sphere_duration_s": sphere_duration, "tasks": {}, "disturbances": [
        {"target": d.target, "start": d.start, "end": d.end, "force": list(d.force),
         "torque": None if d.torque is None else list(d.torque)}
        for d in disturbances(sphere_duration)]}
    for (task, controller), config in todo.items():
        entry = summarize(task, config, folders[task, controller])
        if make_plots:
            entry["plots"] = plot(task, controller, config, folders[task, controller], out)
        report["tasks"].setdefault(task, {})[controller] = entry
    (out / "complex.json").write_text(json.dumps(report, indent=2))
    (out / "complex.md").write_text(markdown(report))
    return report


def parents() -> list[argparse.ArgumentParser]:
    """The shared options Fig. 8 takes (`crocoddyl_cqdc.cli.options`)."""
    return [options.seed(), options.torque_limit(), options.contacts(), options.workers(),
            options.out(Path("runs/complex"), "folder of the runs and plots (default %(default)s)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS, metavar="TASK",
                        help="some of %(choices)s (default both)")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS),
                        choices=(*REGISTERED, *VARIANTS), metavar="NAME",
                        help=f"some of %(choices)s (default {' '.join(CONTROLLERS)})")
    parser.add_argument("--valve-duration", type=options.positive_float, default=20.0,
                        help="simulated seconds of the valve task (default %(default)g)")
    parser.add_argument("--sphere-duration", type=options.positive_float, default=15.0,
                        help="simulated seconds of the sphere task (default %(default)g)")
    parser.add_argument("--no-plots", action="store_true",
                        help="write complex.json without the plots")


def main(args: argparse.Namespace) -> int:
    check_runs(configs(tuple(args.tasks), tuple(args.controllers), args.valve_duration,
                       args.sphere_duration, args.seed, args.contacts,
                       args.torque_limit).values())
    make_folder(args.out)
    report = run(tuple(args.tasks), tuple(args.controllers), args.out,
                 valve_duration=args.valve_duration, sphere_duration=args.sphere_duration,
                 seed=args.seed, workers=args.workers, contacts=args.contacts,
                 make_plots=not args.no_plots, torque_limit=args.torque_limit)
    for task, entries in report["tasks"].items():
        for controller, e in entries.items():
            if task == "valve":
                print(f"valve/{controller}: {e.get('status')}, {e.get('turns', float('nan')):.2f} turns, "
                      f"{e.get('rotation_speed_rad_s', float('nan')):.3f} rad/s")
            else:
                o = e.get("orientation_error_rad", {})
                print(f"sphere/{controller}: {e.get('status')}, orientation error mean "
                      f"{o.get('mean', float('nan')):.3f} rad, final {o.get('final', float('nan')):.3f} rad")
    return 0

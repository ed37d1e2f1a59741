"""Fig. 6: the finger gaiting the optimizer finds on the sphere and the cuboid, in PyBullet.

Each object is turned at the paper's yaw rate (`YAW_RATE`) for 10 s (200 MPC iterations at 20 Hz)
with the contact controller; per finger, the time spent in contact
(``phi < 3 mm``) and the object's yaw are plotted as in the paper's Fig. 6.
Each run's folder (``OUT/<system>``) holds its metrics, time series and
replay; ``OUT/gaiting.json`` gathers the contact events and rotation speeds, and
``OUT/gaiting.md`` tables them.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..cli import options
from ..cli.checks import check_runs, make_folder
from ..metrics import agreement_table, object_yaw
from ..recording import SeriesWriter, read_series
from ..systems import SYSTEM_NAMES, load_system
from .run import RunConfig, execute

SYSTEMS = ("rotz_sphere", "rotz_cuboid")


def finger_events(events: dict[str, dict[str, int]] | None) -> list[str]:
    """``makes/breaks`` per finger of a run's ``contact_events`` (``n/a`` where none is counted)."""
    from ..systems.allegro import FINGERS

    events = events or {}
    return [f"{events[f]['makes']}/{events[f]['breaks']}" if f in events else "n/a" for f in FINGERS]


def markdown(report: dict[str, dict[str, Any]]) -> str:
    """``gaiting.md`` from ``gaiting.json``: per system the rotation and the contact events."""
    from ..systems.allegro import FINGERS

    config = next(iter(report.values()))["config"]
    lines = [f"### Finger gaiting: {config['controller']} controller, {config['duration']:g} s, "
             f"seed {config['seed']}", "",
             f"`cqdc experiment gaiting --systems {' '.join(report)} --controller "
             f"{config['controller']} --duration {config['duration']:g} --seed {config['seed']}`", "",
             "Contact makes/breaks per finger (phi < 3 mm); slippage in 1e-3 m^2/s^2.", "",
             "| system | status | rotation [rad/s] | slippage | " + " | ".join(FINGERS) + " |",
             "|---|---|---|---|" + "---|" * len(FINGERS)]
    for name, entry in report.items():
        speed, slippage = entry.get("rotation_speed_rad_s"), entry.get("avg_slippage")
        cells = [name, entry.get("status") or "n/a",
                 "n/a" if speed is None else f"{speed:.2f}",
                 "n/a" if slippage is None else f"{1e3 * slippage:.2f}",
                 *finger_events(entry.get("contact_events"))]
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Plan against plant:", "", *agreement_table(report)]
    return "\n".join(lines) + "\n"


def gaiting_runs(out: Path, systems: tuple[str, ...] = SYSTEMS, controller: str = "contact",
                 duration: float = 10.0, seed: int = 0) -> dict[str, dict[str, Any]]:
    """Run each system; return per system its times, phi (T, 4), yaw and metrics."""
    runs = {}
    for name in systems:
        folder = out / name
        metrics = execute(RunConfig(system=name, controller=controller, duration=duration,
                                    seed=seed), folder)
        log = read_series(folder / SeriesWriter.SERIES_FILE)
        runs[name] = {"times": log["t"], "phi": log["phi"],
                      "yaw": object_yaw(load_system(name), log["q"]), "metrics": metrics}
    return runs


def parents() -> list[argparse.ArgumentParser]:
    """The shared options Fig. 6 takes (`crocoddyl_cqdc.cli.options`)."""
    return [options.controller(), options.duration(), options.seed(),
            options.out(Path("runs/gaiting"), "folder of the runs and plots (default %(default)s)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=SYSTEM_NAMES,
                        metavar="SYSTEM",
                        help=f"some of %(choices)s (default {' '.join(SYSTEMS)})")


def main(args: argparse.Namespace) -> int:
    from ..viz.plots import finger_gaiting

    check_runs(RunConfig(system=name, controller=args.controller, duration=args.duration,
                         seed=args.seed) for name in args.systems)
    make_folder(args.out)
    runs = gaiting_runs(args.out, tuple(args.systems), args.controller, args.duration, args.seed)
    paths = [path for name, run in runs.items()
             for path in finger_gaiting(args.out, run["times"], run["phi"], run["yaw"],
                                        name=f"gaiting_{name}",
                                        title=f"{name}: finger gaiting ({args.controller} controller)")]
    report = {name: {key: run["metrics"].get(key) for key in
                     ("status", "rotation_speed_rad_s", "contact_events", "avg_slippage",
                      "config", "blas_kernel", "agreement")}
              for name, run in runs.items()}
    (args.out / "gaiting.json").write_text(json.dumps(report, indent=2))
    (args.out / "gaiting.md").write_text(markdown(report))
    for name, entry in report.items():
        events = ", ".join(f"{finger} {e['makes']}/{e['breaks']}"
                           for finger, e in entry["contact_events"].items())
        print(f"{name}: {entry['rotation_speed_rad_s']:.3f} rad/s; makes/breaks {events}")
    print(f"wrote {args.out / 'gaiting.json'}, gaiting.md, " + ", ".join(str(p) for p in paths))
    return 0

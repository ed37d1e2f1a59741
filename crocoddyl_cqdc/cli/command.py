"""The `cqdc` command's parser and entry point (`main`).

Each experiment is a module of `crocoddyl_cqdc.experiments` with
``parents()`` (its shared options, `crocoddyl_cqdc.cli.options`),
``add_arguments(parser)`` (its own) and ``main(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ..errors import EXIT_USAGE, UsageError
from . import options
from .bench import benchmark_names, cmd_bench
from .run import EXIT_INTERRUPTED, cmd_demo, cmd_run, run_options
from .scene import cmd_scene_check
from .systems import cmd_systems
from .view import cmd_view

PROG = "cqdc"
EXPERIMENTS = ("table1", "kappa", "gaiting", "complex", "robustness", "goals", "engines",
               "calibration")


def _error_line(message: str) -> str:
    return f"{PROG}: error: {message}".replace("\n", " ") + "\n"


class CommandParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage error is one line on stderr (no usage text), status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, _error_line(message))


def build_parser() -> argparse.ArgumentParser:
    """The `cqdc` parser: its subcommands, each with its ``func(args) -> int``."""
    parser = CommandParser(
        prog=PROG, description="Contact-implicit MPC for in-hand manipulation (crocoddyl-cqdc).")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                     help="what to do (cqdc COMMAND --help for its options)")

    shared = run_options()
    run = commands.add_parser(
        "run", help="one closed-loop run: metrics, time series, replay.html and plots",
        parents=[options.system(), shared,
                 options.out(None, "run folder (default runs/SYSTEM-CONTROLLER-PLANT-seedN)")],
        description="One closed-loop run: the MPC at 20 Hz, the low-level controller at 100 Hz, "
                    "the PD and PyBullet at 1 kHz (or the CQDC model as the plant); then its "
                    "metrics, replay.html and plots. Ctrl-C stops it keeping what was "
                    "simulated (status interrupted, exit status 130).")
    run.set_defaults(func=cmd_run)

    demo = commands.add_parser(
        "demo", help="the main job: a run in PyBullet, its metrics, replay and gaiting plot",
        parents=[options.system("rotz_sphere"), shared,
                 options.out(None, "run folder (default runs/demo-SYSTEM)")],
        description="The main job: the closed loop in PyBullet with the contact controller "
                    "(rotz_sphere by default), its metrics, a replay.html and the plots.")
    demo.set_defaults(func=cmd_demo)

    systems = commands.add_parser("systems", help="the systems with their sizes and parameters")
    systems.set_defaults(func=cmd_systems)

    view = commands.add_parser(
        "view", help="open or serve a run's replay.html",
        description="Open a run's replay.html in the browser, or serve its folder over HTTP; "
                    "a run folder without one (an interrupted cqdc run, say) gets it written "
                    "first. The replay plays at once; its controls (Open Controls, then "
                    "Animations) play, pause and scrub. replay.html?t=SECONDS opens it paused "
                    "at SECONDS (what --at adds), replay.html?paused only pauses it.")
    view.add_argument("run_dir", type=Path, metavar="RUN_DIR",
                      help="a run folder (written by cqdc run or cqdc demo)")
    view.add_argument("--at", type=options.non_negative_float, default=None, metavar="SECONDS",
                      help="open the replay paused at SECONDS of the run (the page's ?t=SECONDS)")
    view.add_argument("--serve", action="store_true", help="serve it over HTTP on localhost")
    view.add_argument("--port", type=options.non_negative_int, default=0,
                      help="port for --serve (default: any free)")
    view.set_defaults(func=cmd_view)

    scene = commands.add_parser("scene", help="scene files: check one",
                                description="Scene files (.toml, docs/scenes.md): your own object.")
    scene_commands = scene.add_subparsers(dest="scene_command", required=True, metavar="ACTION",
                                          help="check")
    check = scene_commands.add_parser(
        "check", help="validate a scene file, print what it derives, replay its start",
        description="Validate a scene file; print the object's mass and inertia, the contact "
                    "pairs and the start posture's clearances; write a replay of the start "
                    "posture (replay.html).")
    check.add_argument("file", type=Path, metavar="FILE", help="the scene file (.toml)")
    check.add_argument("--out", type=options.out_folder, default=None, metavar="DIR",
                       help="folder of the replay (default runs/scene-NAME)")
    check.set_defaults(func=cmd_scene_check)

    bench = commands.add_parser("bench", help="the benchmarks of benchmarks/ into one JSON",
                                description="Run the benchmarks of benchmarks/ (each writes "
                                            "JSON) and merge them into one file.")
    bench.add_argument("--out", type=options.out_file, default=Path("results/bench.json"),
                       metavar="FILE", help="the merged JSON (default %(default)s)")
    bench.add_argument("--only", nargs="+", default=None, choices=benchmark_names(),
                       metavar="NAME", help="some of the benchmarks: %(choices)s")
    bench.set_defaults(func=cmd_bench)

    experiment = commands.add_parser("experiment", help="reproduce a result of the paper",
                                     description="Reproduce a result of the paper into a folder.")
    names = experiment.add_subparsers(dest="experiment", required=True, metavar="NAME",
                                      help="the experiment: " + ", ".join(EXPERIMENTS))
    for name in EXPERIMENTS:
        module = importlib.import_module(f"crocoddyl_cqdc.experiments.{name}")
        sub = names.add_parser(name, parents=module.parents(),
                               help=module.__doc__.splitlines()[0],
                               description=module.__doc__.split("\n\n")[0])
        module.add_arguments(sub)
        sub.set_defaults(func=module.main)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command ``argv`` (default: the process's arguments); return its exit status.

    A bad name or value is one line on stderr and status 2: argparse's own
    errors (`CommandParser`) and the commands' `UsageError`. Ctrl-C is one line
    too, and status `EXIT_INTERRUPTED`: a run it stops says so itself, with what
    it kept; anywhere else (setting up, writing the views) it is this line.
    """
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help printed, or a usage error (CommandParser.error)
        return int(stop.code or 0)
    try:
        return args.func(args)
    except UsageError as error:
        sys.stderr.write(_error_line(str(error)))
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write(f"{PROG}: interrupted\n")
        return EXIT_INTERRUPTED

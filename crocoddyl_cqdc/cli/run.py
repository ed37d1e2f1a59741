"""`cqdc run` and `cqdc demo`: one closed-loop run from the command line, with a progress bar."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import Any, get_type_hints

import numpy as np
from tqdm import tqdm

from ..control import ContactControllerParams, JointPDParams
from ..errors import UsageError
from ..experiments.run import RunConfig, execute, object_targets, with_fields, write_views
from ..planning import MPCConfig
from ..systems import SPECS, load_system
from . import options
from .assignments import assignments
from .checks import check_runs, make_folder
from .report import print_metrics


def run_options() -> argparse.ArgumentParser:
    """The options of a run that `cqdc run` and `cqdc demo` share (all but SYSTEM and --out)."""
    parser = argparse.ArgumentParser(
        add_help=False, parents=[options.controller(), options.plant(), options.duration(),
                                 options.seed(), options.task(), options.rate(),
                                 options.contacts(), options.pd_prediction()])
    parser.add_argument("--set", dest="controller_params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="a field of the contact controller's ContactControllerParams "
                             "(repeatable; over the system's), e.g. --set w_qd=5 --set "
                             "torque_limit=null; VALUE is read as JSON, else as a string")
    parser.add_argument("--mpc", dest="mpc_params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="a field of the MPC's configuration (repeatable; MPCConfig, over "
                             "the system's defaults), e.g. --mpc iterations=1 --mpc th_stop=1000; "
                             "VALUE is read as JSON, else as a string")
    parser.add_argument("--gui", action="store_true", help="open PyBullet's GUI")
    parser.add_argument("--live", action="store_true",
                        help="stream the run to a Meshcat viewer in the browser (prints its URL)")
    parser.add_argument("--meshcat-url", default=None, metavar="URL",
                        help="with --live: a running Meshcat server's zmq URL (default: start one)")
    return parser


def run_config(args: argparse.Namespace) -> RunConfig:
    """The run ``args`` name, checked as far as the run builds its parts (`check_runs`)."""
    if args.controller_params and args.controller != "contact":
        raise UsageError(f"--set sets the contact controller's parameters; the "
                         f"{args.controller} controller has none")
    contact = assignments(args.controller_params, "--set", get_type_hints(ContactControllerParams))
    mpc = {name: tuple(value) if isinstance(value, list) else value
           for name, value in assignments(args.mpc_params, "--mpc",
                                          get_type_hints(MPCConfig)).items()}
    spec = SPECS[args.system]
    try:
        config = RunConfig(system=args.system, controller=args.controller, plant=args.plant,
                           duration=args.duration, seed=args.seed,
                           task="yaw" if args.task is None else args.task, rate=args.rate,
                           contacts=args.contacts, gui=args.gui,
                           pd=JointPDParams(prediction=args.pd_prediction),
                           contact=with_fields(spec.contact, contact) if contact else None,
                           mpc=with_fields(spec.mpc, mpc) if mpc else None)
    except (ValueError, TypeError) as error:
        raise UsageError(str(error)) from None
    check_runs([config])
    return config


def _live_view(config: RunConfig, url: str | None) -> tuple[Any, Callable[..., None]]:
    """A Meshcat viewer and the loop callback that streams to it."""
    from ..viz.live import Viewer  # Meshcat: only with --live

    system = load_system(config.system, contacts=config.contacts)
    viewer = Viewer(system, url=url)  # prints the URL to open

    def show(obs, plan, target) -> None:
        viewer.show(obs.q, forces=obs.tactile, plan=plan,
                    target=object_targets(system, config, np.array([obs.t]))[0])

    return viewer, show


def _execute(config: RunConfig, out: Path, live: bool, url: str | None) -> dict[str, Any]:
    """Create ``out`` and run ``config`` into it under a progress bar (and a live viewer)."""
    make_folder(out)
    viewer, show = _live_view(config, url) if live else (None, None)
    with tqdm(total=config.duration, unit="s", desc=f"{config.system} {config.controller}",
              bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]"
              ) as bar:
        def progress(t: float) -> None:
            bar.update(max(0.0, min(t, config.duration) - bar.n))

        try:
            return execute(config, out, on_progress=progress, on_tick=show)
        finally:
            if viewer is not None:
                viewer.flush()
                viewer.close()


def cmd_run(args: argparse.Namespace) -> int:
    """One run: its metrics printed, its folder written."""
    config = run_config(args)
    out = args.out if args.out is not None else (
        Path("runs") / f"{args.system}-{args.controller}-{args.plant}-seed{args.seed}")
    metrics = _execute(config, out, args.live, args.meshcat_url)
    print_metrics(metrics, out)
    return 0 if metrics["status"] == "ok" else 1


def cmd_demo(args: argparse.Namespace) -> int:
    """A run, then its replay and plots: what a newcomer runs first."""
    if args.task is None and SPECS[args.system].free_object:
        args.task = "goal"  # the paper's SO(3) task
    config = run_config(args)
    out = args.out if args.out is not None else Path("runs") / f"demo-{args.system}"
    metrics = _execute(config, out, args.live, args.meshcat_url)
    print_metrics(metrics, out)
    for path in write_views(out):
        print(f"wrote {path}")
    replay = out / "replay.html"
    if replay.is_file():
        print(f"open the replay in a browser: {replay.resolve().as_uri()}  (or: cqdc view {out})")
    return 0 if metrics["status"] == "ok" else 1

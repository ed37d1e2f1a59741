"""`cqdc run` and `cqdc demo`: one closed-loop run from the command line, with a progress bar.

Both write the run's folder, print its metrics and write its replay and plots
(`write_views`). With ``--live`` the run streams to a Meshcat viewer: its URL
is printed, the run starts once a browser has it open (or after ``--wait``
seconds), and the viewer stays open after the run until Ctrl-C
(``--no-keep-open`` closes it); ``--realtime`` paces the run to the wall
clock. Ctrl-C during the run keeps what was simulated (status
"interrupted") and prints one line; the exit status is then
`EXIT_INTERRUPTED`.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from types import FrameType
from typing import Any, get_type_hints

import numpy as np
from tqdm import tqdm

from ..control import ContactControllerParams, JointPDParams
from ..errors import UsageError
from ..experiments.designs import DESIGNS, configure
from ..experiments.run import RunConfig, execute, object_targets, with_fields, write_views
from ..sim import Observation
from ..sim.engines import ENGINES
from ..systems import SceneSpec
from ..systems import load_system, scene_name, scene_spec
from . import options
from .assignments import assignments, mpc_assignments
from .checks import check_runs, make_folder
from .report import print_metrics

EXIT_INTERRUPTED = 130
"""Exit status after Ctrl-C: 128 + SIGINT, as a shell reports a command that SIGINT ended."""


def run_options() -> argparse.ArgumentParser:
    """The options of a run that `cqdc run` and `cqdc demo` share (all but SYSTEM and --out)."""
    parser = argparse.ArgumentParser(
        add_help=False, parents=[options.controller(), options.plant(), options.duration(),
                                 options.seed(), options.task(), options.rate(None),
                                 options.contacts(), options.pd_prediction(),
                                 options.design(), options.mpc_period()])
    for flag, dest, what, example in (
            ("--set", "controller_params", "the contact controller's ContactControllerParams "
             "(repeatable; over the system's)", "--set w_qd=5 --set torque_limit=null"),
            ("--mpc", "mpc_params", "the MPC's configuration (repeatable; MPCConfig, over the "
             "system's defaults)", "--mpc iterations=1 --mpc th_stop=1000"),
            ("--plant-set", "plant_params", "the torque plant's settings (repeatable; "
             "PyBulletSettings, MuJoCoSettings or DrakeSettings of --plant)",
             "--plant-set free_object_damping=0"),
            ("--pd-set", "pd_params", "the joint PD's JointPDParams (repeatable; over "
             "--pd-prediction)", "--pd-set prediction=tactile --pd-set dynamics=model "
             "--pd-set stick=coulomb")):
        parser.add_argument(flag, dest=dest, action="append", default=[], metavar="NAME=VALUE",
                            help=f"a field of {what}, e.g. {example}; VALUE is read as JSON, "
                                 "else as a string")
    parser.add_argument("--gui", action="store_true", help="open PyBullet's GUI")
    parser.add_argument("--live", action="store_true",
                        help="stream the run to a Meshcat viewer in the browser: prints its URL, "
                             "starts the run once a browser has it open (see --wait) and keeps "
                             "it open after the run until Ctrl-C (see --keep-open)")
    parser.add_argument("--wait", type=options.non_negative_float, default=None,
                        metavar="SECONDS",
                        help="with --live: start the run when a browser has the viewer open or "
                             "after SECONDS, whichever comes first (default: wait for the "
                             "browser; 0: start at once)")
    parser.add_argument("--keep-open", action=argparse.BooleanOptionalAction, default=None,
                        help="with --live: after the run keep the viewer open until Ctrl-C (the "
                             "default with --live; --no-keep-open closes it when the run ends)")
    parser.add_argument("--realtime", action="store_true",
                        help="run no faster than real time (each tick waits for the wall "
                             "clock), to watch it with --live or --gui")
    parser.add_argument("--meshcat-url", default=None, metavar="URL",
                        help="with --live: a running Meshcat server's zmq URL (default: start "
                             "one); --wait SECONDS needs the viewer's own server")
    return parser


def run_config(args: argparse.Namespace) -> RunConfig:
    """The run ``args`` name, checked as far as the run builds its parts (`check_runs`)."""
    _check_live(args)
    if args.controller_params and args.controller != "contact":
        raise UsageError(f"--set sets the contact controller's parameters; the "
                         f"{args.controller} controller has none")
    contact = assignments(args.controller_params, "--set", get_type_hints(ContactControllerParams))
    mpc = mpc_assignments(args.mpc_params)
    pd = assignments(args.pd_params, "--pd-set", get_type_hints(JointPDParams))
    spec = _spec(args.system)
    if args.plant_params and args.plant not in ENGINES:
        raise UsageError(f"--plant-set sets a torque plant's settings; the {args.plant} plant "
                         "has none")
    try:
        config = RunConfig(system=args.system, controller=args.controller, plant=args.plant,
                           duration=args.duration, seed=args.seed,
                           task=spec.task.kind if args.task is None else args.task,
                           rate=spec.task.rate if args.rate is None else args.rate,
                           goal_angle=spec.task.angle, goal_axis=spec.task.axis,
                           contacts=args.contacts, gui=args.gui, mpc_period=args.mpc_period,
                           pd=JointPDParams(prediction=args.pd_prediction))
        # The design's changes first, the options' fields over them.
        config = configure(DESIGNS[args.design], config)
        config = replace(
            config, pd=with_fields(config.pd, pd),
            contact=with_fields(config.contact_params(), contact) if contact else config.contact,
            mpc=with_fields(config.mpc_config(), mpc) if mpc else config.mpc)
        if args.plant_params:
            settings = config.plant_settings()
            values = assignments(args.plant_params, "--plant-set", get_type_hints(type(settings)))
            config = replace(config, **{ENGINES[args.plant].settings: with_fields(settings,
                                                                               values)})
    except (ValueError, TypeError) as error:
        raise UsageError(str(error)) from None
    check_runs([config])
    return config


def run_system(args: argparse.Namespace, default: str | None = None) -> str:
    """The system ``args`` name, SYSTEM or ``--scene FILE`` (not both; `default` if neither),
    set as ``args.system``: its file is checked before anything is written."""
    if args.scene is not None and args.system is not None:
        raise UsageError(f"give SYSTEM or --scene FILE, not both ({args.system}, {args.scene})")
    system = str(args.scene) if args.scene is not None else args.system or default
    if system is None:
        raise UsageError("give SYSTEM or --scene FILE")
    _spec(system)
    args.system = system
    return system


def _spec(system: str) -> SceneSpec:
    try:
        return scene_spec(system)
    except ValueError as error:  # a SceneFileError names the file and the field
        raise UsageError(str(error)) from None


def _check_live(args: argparse.Namespace) -> None:
    """The live viewer's options need --live; a timed wait needs the viewer's own server."""
    if not args.live:
        for given, flag in ((args.wait is not None, "--wait"),
                            (args.keep_open is not None, "--keep-open/--no-keep-open"),
                            (args.meshcat_url is not None, "--meshcat-url")):
            if given:
                raise UsageError(f"{flag} is an option of the live viewer: add --live")
    elif args.meshcat_url is not None and args.wait not in (None, 0.0):
        raise UsageError("--wait SECONDS needs the viewer's own server: with --meshcat-url "
                         "the run waits for a browser without a limit, or with --wait 0 not "
                         "at all")


class Pace:
    """Sleeps so that simulated time runs no faster than the wall clock (`--realtime`).

    The clock is set at the first call; a tick that comes late resets it, so that
    a slow stretch is not made up for by running fast afterwards.
    """

    def __init__(self) -> None:
        self._start: float | None = None  # the wall time [s] of simulated time 0

    def __call__(self, t: float) -> None:
        """Wait until the wall clock reaches simulated time `t` [s]."""
        now = time.perf_counter()
        if self._start is None or now - self._start > t:
            self._start = now - t
            return
        time.sleep(t - (now - self._start))


@contextmanager
def _live_viewer(config: RunConfig, args: argparse.Namespace) -> Iterator[Any]:
    """With --live, a Meshcat viewer (its URL printed) that a browser has open, or that
    waited ``--wait`` seconds for one; closed when the block ends. Without it, None."""
    if not args.live:
        yield None
        return
    from ..viz.live import Viewer  # Meshcat: only with --live

    system = load_system(config.system, contacts=config.contacts)
    viewer = Viewer(system, url=args.meshcat_url)  # prints the URL to open
    try:
        if args.wait != 0.0:
            limit = "" if args.wait is None else f" (at most {args.wait:g} s)"
            print(f"waiting for a browser to open it{limit}; Ctrl-C quits", flush=True)
            if viewer.wait(args.wait):
                print("a browser has it open: the run starts", flush=True)
            else:
                print(f"no browser after {args.wait:g} s: the run starts", flush=True)
        yield viewer
    finally:
        viewer.close()


class TickInterrupts:
    """Ctrl-C during the loop, raised at the next tick's callback (`tick`).

    The loop stops at its first Ctrl-C with the status "interrupted"; raised at
    the callback, which comes after the tick's row is written, the rows kept
    and the ticks counted agree, and a viewer's frame is never cut short.
    Before the first tick, and at a second Ctrl-C before the next tick, it is
    raised at once.
    """

    def __init__(self) -> None:
        self.ticking = False
        self.pending = False

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        if not self.ticking or self.pending:
            raise KeyboardInterrupt
        self.pending = True

    def tick(self) -> None:
        """Raise the Ctrl-C that came during the tick; ticks from now on defer one."""
        self.ticking = True
        if self.pending:
            self.pending = False
            raise KeyboardInterrupt

    @contextmanager
    def deferred(self) -> Iterator[TickInterrupts]:
        """This handler of SIGINT for the block (from the main thread; elsewhere Python
        allows none); one still pending at its end is raised there."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = signal.signal(signal.SIGINT, self._on_sigint)
        try:
            yield self
        finally:
            signal.signal(signal.SIGINT, previous)
        if self.pending:  # after the last tick: metrics being written
            raise KeyboardInterrupt


def _execute(config: RunConfig, out: Path, viewer: Any, realtime: bool) -> dict[str, Any]:
    """Run ``config`` into ``out`` under a progress bar, streamed to ``viewer`` (or None),
    paced to the wall clock if ``realtime``."""
    system = viewer.system if viewer is not None else None
    pace = Pace() if realtime else None
    interrupts = TickInterrupts()

    def tick(obs: Observation, plan: Any, target: Any) -> None:
        interrupts.tick()
        if viewer is not None:
            viewer.show(obs.q, forces=obs.tactile, plan=plan,
                        target=object_targets(system, config, np.array([obs.t]))[0])
        if pace is not None:
            pace(obs.t)

    with tqdm(total=config.duration, unit="s", desc=f"{config.system} {config.controller}",
              bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]"
              ) as bar, interrupts.deferred():
        def progress(t: float) -> None:
            bar.update(max(0.0, min(t, config.duration) - bar.n))

        metrics = execute(config, out, on_progress=progress, on_tick=tick)
    if viewer is not None and metrics["status"] != "interrupted":
        viewer.flush()  # the last state
    return metrics


def _keep_open(viewer: Any) -> None:
    """Block until Ctrl-C, the viewer left open."""
    try:  # before the line that invites Ctrl-C: one pressed as soon as it shows is caught
        print(f"the live viewer stays open at {viewer.web_url}: Ctrl-C closes it", flush=True)
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("closed the live viewer", flush=True)


def _run(config: RunConfig, out: Path, args: argparse.Namespace) -> int:
    """Run ``config`` into ``out``: metrics printed, replay and plots written; exit status."""
    make_folder(out)
    with _live_viewer(config, args) as viewer:
        metrics = _execute(config, out, viewer, args.realtime)
        if metrics["status"] == "interrupted":
            sys.stderr.write(f"cqdc: {metrics['reason']}; wrote {out}/ (metrics.json, "
                             f"timeseries.npy, plans.npy; cqdc view {out} replays it)\n")
            return EXIT_INTERRUPTED
        print_metrics(metrics, out)
        for path in write_views(out):
            print(f"wrote {path}")
        replay = out / "replay.html"
        if replay.is_file():
            print(f"open the replay in a browser: {replay.resolve().as_uri()}  "
                  f"(or: cqdc view {out})")
        if viewer is not None and args.keep_open is not False:
            _keep_open(viewer)
    return 0 if metrics["status"] == "ok" else 1


def cmd_run(args: argparse.Namespace) -> int:
    """One run: its folder written, its metrics printed, its replay and plots written."""
    name = scene_name(run_system(args))
    config = run_config(args)
    out = args.out if args.out is not None else (
        Path("runs") / f"{name}-{args.controller}-{args.plant}-seed{args.seed}")
    return _run(config, out, args)


def cmd_demo(args: argparse.Namespace) -> int:
    """`cmd_run` on the demo's defaults (rotz_sphere): what a newcomer runs first."""
    name = scene_name(run_system(args, default="rotz_sphere"))
    config = run_config(args)
    out = args.out if args.out is not None else Path("runs") / f"demo-{name}"
    return _run(config, out, args)

"""The `cqdc` command: argument parsing and printing only.

    cqdc run SYSTEM [--controller contact] [--plant pybullet] [--duration 10] [--seed 0] [--out DIR]
    cqdc demo [SYSTEM] [--live]  the main job: a run, its replay and its gaiting plot
    cqdc view RUN_DIR            open (or serve) a run's replay.html
    cqdc experiment NAME ...     a paper result into a folder (table1, kappa, gaiting, complex, robustness)
    cqdc bench [--out FILE]      the benchmarks of benchmarks/ into one JSON
    cqdc systems                 the systems, their sizes and parameters

Each experiment is a module of `crocoddyl_cqdc.experiments` with
``add_arguments(parser)`` and ``main(args) -> int``.

An unknown system, controller or plant is a one-line error listing the valid
names, with exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import sys
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .cli_options import add_link_contacts, add_pd_prediction

EXIT_USAGE = 2


class UsageError(Exception):
    """A bad name or value on the command line: one line, exit status 2."""


def _choice(what: str, value: str, valid: Sequence[str]) -> str:
    if value not in valid:
        raise UsageError(f"unknown {what} {value!r}; valid {what}s: {', '.join(valid)}")
    return value


def _run_arguments(parser: argparse.ArgumentParser, system_default: str | None) -> None:
    if system_default is None:
        parser.add_argument("system", help="rotz_sphere, rotz_cuboid, rotz_valve or free_sphere")
    else:
        parser.add_argument("system", nargs="?", default=system_default,
                            help=f"rotz_sphere, rotz_cuboid, rotz_valve or free_sphere "
                                 f"(default {system_default})")
    parser.add_argument("--controller", default="contact",
                        help="contact, open-loop (= open-loop-knots), open-loop-setpoint, "
                             "ff-torque or ff-pos (default contact)")
    parser.add_argument("--plant", default="pybullet", help="pybullet or cqdc (default pybullet)")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds (default 10)")
    parser.add_argument("--seed", type=int, default=0, help="perturbation and noise seed (default 0)")
    parser.add_argument("--task", default=None,
                        help="yaw (commanded yaw rate; the default) or goal (free_sphere: SO(3) "
                             "goal held; the demo's default on free_sphere)")
    parser.add_argument("--rate", type=float, default=0.79, help="commanded yaw rate [rad/s]")
    add_link_contacts(parser)
    parser.add_argument("--set", dest="controller_params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="a parameter of the controller (repeatable; for contact, a field of "
                             "ContactControllerParams), e.g. --set w_qd=5 --set torque_limit=null; "
                             "VALUE is read as JSON, else as a string")
    parser.add_argument("--mpc", dest="mpc_params", action="append", default=[],
                        metavar="NAME=VALUE",
                        help="a field of the MPC's configuration (repeatable; MPCConfig, over "
                             "the system's defaults), e.g. --mpc iterations=1 --mpc th_stop=1000; "
                             "VALUE is read as JSON, else as a string")
    add_pd_prediction(parser)
    parser.add_argument("--out", type=Path, default=None,
                        help="run folder (default runs/SYSTEM-CONTROLLER-PLANT-seedN)")
    parser.add_argument("--gui", action="store_true", help="open PyBullet's GUI")
    parser.add_argument("--live", action="store_true",
                        help="stream the run to a Meshcat viewer in the browser (prints its URL)")
    parser.add_argument("--meshcat-url", default=None,
                        help="with --live: a running Meshcat server's zmq URL (default: start one)")


def _config(args: argparse.Namespace):
    from .experiments import PLANTS, TASKS, RunConfig
    from .experiments.run import with_fields
    from .control import CONTROLLERS
    from .systems import SYSTEM_NAMES

    _choice("system", args.system, SYSTEM_NAMES)
    _choice("controller", args.controller, tuple(CONTROLLERS))
    _choice("plant", args.plant, PLANTS)
    task = "yaw" if args.task is None else args.task
    _choice("task", task, TASKS)
    from .control import JointPDParams
    from .systems import SPECS

    spec = SPECS[args.system]
    contact = _assignments(args.controller_params, "--set")
    mpc = _assignments(args.mpc_params, "--mpc")
    try:
        config = RunConfig(system=args.system, controller=args.controller, plant=args.plant,
                           duration=args.duration, seed=args.seed, task=task, rate=args.rate,
                           link_contacts=args.link_contacts, gui=args.gui,
                           pd=JointPDParams(prediction=args.pd_prediction),
                           contact=with_fields(spec.contact, contact) if contact else None,
                           mpc=with_fields(spec.mpc, mpc) if mpc else None)
        config.validate()
    except (TypeError, ValueError) as error:
        raise UsageError(str(error)) from None
    return config


def _assignments(items: Sequence[str], option: str) -> dict[str, Any]:
    """``["w_qd=5", "torque_limit=null"]`` -> ``{"w_qd": 5, "torque_limit": None}``."""
    values: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise UsageError(f"{option} wants NAME=VALUE, got {item!r}")
        try:
            values[name] = json.loads(text)
        except json.JSONDecodeError:
            values[name] = text
    return values


def _out(args: argparse.Namespace) -> Path:
    if args.out is not None:
        return args.out
    return Path("runs") / f"{args.system}-{args.controller}-{args.plant}-seed{args.seed}"


def _live_view(config, url: str | None):
    """A Meshcat viewer and the loop callback that streams to it."""
    from .experiments.run import object_targets
    from .systems import load_system
    from .viz.live import Viewer

    system = load_system(config.system, link_contacts=config.link_contacts)
    viewer = Viewer(system, url=url)  # prints the URL to open

    def show(obs, plan, target) -> None:
        viewer.show(obs.q, forces=obs.tactile, plan=plan,
                    target=object_targets(system, config, np.array([obs.t]))[0])

    return viewer, show


def _execute(config, out: Path, live: bool = False, url: str | None = None) -> dict[str, Any]:
    from tqdm import tqdm

    from .experiments import execute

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


def _print_metrics(metrics: dict[str, Any], out: Path) -> None:
    rows: list[tuple[str, str]] = [("status", metrics["status"] + (f": {metrics['reason']}"
                                                                   if metrics["reason"] else ""))]
    if "controller_params" in metrics:
        from .control import ContactControllerParams

        defaults = asdict(ContactControllerParams())
        changed = {k: v for k, v in metrics["controller_params"].items() if defaults.get(k, v) != v}
        if changed:
            rows.append(("controller settings", ", ".join(f"{k}={v}" for k, v in changed.items())
                         + " (over ContactControllerParams' defaults)"))
    if "rotation_speed_rad_s" in metrics:
        rows.append(("rotation speed", f"{metrics['rotation_speed_rad_s']:.3f} rad/s "
                                       f"({metrics['rotation_rad']:.2f} rad)"))
    if "avg_slippage" in metrics:
        rows.append(("average slippage", f"{metrics['avg_slippage']:.2e} m^2/s^2"))
        rows.append(("average joint speed", f"{metrics['avg_joint_speed_rad_s']:.3f} rad/s"))
    if "orientation_error_rad" in metrics:
        rows.append(("orientation error", "mean {mean:.3f}, final {final:.3f} rad".format(
            **metrics["orientation_error_rad"])))
        rows.append(("position error", "mean {mean:.4f}, final {final:.4f} m".format(
            **metrics["position_error_m"])))
    if "contact_events" in metrics:
        rows.append(("contact makes/breaks", ", ".join(
            f"{finger} {e['makes']}/{e['breaks']}" for finger, e in metrics["contact_events"].items())))
    if "fingertip_force_n" in metrics:
        rows.append(("fingertip force, planned/measured", ", ".join(
            f"{finger} {f['planned_mean']:.1f}/{f['measured_mean']:.1f} N"
            for finger, f in metrics["fingertip_force_n"].items())))
    solve = metrics["mpc_solve_ms"]
    rows.append(("MPC solve", f"p50 {solve['p50']:.2f} ms, p95 {solve['p95']:.2f} ms"))
    if np.isfinite(metrics.get("peak_torque_nm", float("nan"))):
        rows.append(("torque", f"peak {metrics['peak_torque_nm']:.2f} N m, "
                               f"RMS {metrics['rms_torque_nm']:.3f} N m"))
    rows.append(("real-time factor", f"{metrics['realtime_factor']:.2f} (simulated / wall time)"))
    if metrics.get("blas_kernel"):
        rows.append(("BLAS kernel", f"{metrics['blas_kernel']} (runs repeat on the same kernel)"))
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")
    print(f"wrote {out}/ (metrics.json, timeseries.npy, plans.npy)")


def cmd_run(args: argparse.Namespace) -> int:
    config = _config(args)
    out = _out(args)
    metrics = _execute(config, out, args.live, args.meshcat_url)
    _print_metrics(metrics, out)
    return 0 if metrics["status"] == "ok" else 1


def cmd_demo(args: argparse.Namespace) -> int:
    """A run, then its replay and plots: what a newcomer runs first."""
    from .experiments.run import write_views

    from .systems import SPECS

    spec = SPECS.get(args.system)
    if args.task is None and spec is not None and spec.free_object:
        args.task = "goal"  # the paper's SO(3) task
    config = _config(args)
    out = args.out if args.out is not None else Path("runs") / f"demo-{args.system}"
    metrics = _execute(config, out, args.live, args.meshcat_url)
    _print_metrics(metrics, out)
    views = write_views(out)
    for path in views:
        print(f"wrote {path}")
    replay = out / "replay.html"
    if replay.is_file():
        print(f"open the replay in a browser: {replay.resolve().as_uri()}  (or: cqdc view {out})")
    return 0 if metrics["status"] == "ok" else 1


def cmd_systems(args: argparse.Namespace) -> int:
    from .systems import SYSTEM_NAMES, load_system

    for name in SYSTEM_NAMES:
        system = load_system(name)
        spec = system.spec
        print(f"{name}: {spec.kind}, nq = {system.nq}, nv = {system.nv}, nu = {system.nu}, "
              f"{'free object' if spec.free_object else 'hinge'}{', table' if spec.table else ''}")
        print(f"  contact pairs: {', '.join(system.pair_names)}")
        print(f"  stiffness {system.stiffness[0]:g} N m/rad, friction {system.friction:g}, "
              f"detection distance {system.detection_distance:g} m, input bound "
              f"{system.u_bound:g} rad/step")
        from dataclasses import asdict

        from .control import ContactControllerParams
        from .planning import MPCConfig

        for what, values, defaults in (("MPC", spec.mpc, MPCConfig()),
                                       ("contact controller", spec.contact,
                                        ContactControllerParams())):
            changed = {k: v for k, v in asdict(values).items() if asdict(defaults)[k] != v}
            if changed:
                print(f"  {what} settings: " + ", ".join(f"{k}={v}" for k, v in changed.items()))
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    import webbrowser

    page = args.run_dir / "replay.html"
    if not page.is_file():
        raise UsageError(f"no replay.html in {args.run_dir} (run `cqdc demo` or `cqdc run` first)")
    if args.serve:
        import functools
        import http.server

        handler = functools.partial(http.server.SimpleHTTPRequestHandler,
                                    directory=str(args.run_dir))
        with http.server.ThreadingHTTPServer(("127.0.0.1", args.port), handler) as server:
            print(f"serving http://127.0.0.1:{server.server_address[1]}/replay.html (Ctrl-C stops)")
            try:
                server.serve_forever()
            except KeyboardInterrupt:
                pass
        return 0
    url = page.resolve().as_uri()
    opened = webbrowser.open(url)
    print(f"{'opened' if opened else 'open this in a browser:'} {url}")
    return 0


EXPERIMENTS = ("table1", "kappa", "gaiting", "complex", "robustness")


def _experiment_module(name: str):
    return importlib.import_module(f"crocoddyl_cqdc.experiments.{name}")


def cmd_bench(args: argparse.Namespace) -> int:
    """Run every ``benchmarks/bench_*.py`` of the source tree and merge their JSON."""
    import json
    import subprocess
    import tempfile

    folder = Path(__file__).resolve().parent.parent / "benchmarks"
    scripts = sorted(folder.glob("bench_*.py"))
    if not scripts:
        raise UsageError(f"no benchmarks/ beside the package ({folder}): run cqdc bench from a clone")
    if args.only:
        names = [s.stem.removeprefix("bench_") for s in scripts]
        for name in args.only:
            _choice("benchmark", name, names)
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in args.only]
    merged: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for script in scripts:
            name = script.stem.removeprefix("bench_")
            out = Path(tmp) / f"{name}.json"
            print(f"cqdc bench: {name} ...", flush=True)
            done = subprocess.run([sys.executable, str(script), "--out", str(out)])
            if done.returncode != 0 or not out.is_file():
                merged[name] = {"status": f"failed (exit status {done.returncode})"}
                continue
            merged[name] = json.loads(out.read_text())
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(merged, indent=2))  # as it goes
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(merged, indent=2))
    print(f"wrote {args.out}")
    return 0 if all("status" not in entry for entry in merged.values()) else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cqdc", description="Contact-implicit MPC for in-hand manipulation (crocoddyl-cqdc).")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="one closed-loop run, metrics and time series",
                              description="One closed-loop run: the MPC at 20 Hz, the low-level "
                                          "controller at 100 Hz, the PD and PyBullet at 1 kHz "
                                          "(or the CQDC model as the plant).")
    _run_arguments(run, None)
    run.set_defaults(func=cmd_run)

    demo = commands.add_parser(
        "demo", help="the main job: a run in PyBullet, its metrics, replay and gaiting plot",
        description="The main job: the closed loop in PyBullet with the contact controller "
                    "(rotz_sphere by default), its metrics, a replay.html and the plots.")
    _run_arguments(demo, "rotz_sphere")
    demo.set_defaults(func=cmd_demo)

    systems = commands.add_parser("systems", help="the systems with their sizes and parameters")
    systems.set_defaults(func=cmd_systems)

    view = commands.add_parser("view", help="open or serve a run's replay.html")
    view.add_argument("run_dir", type=Path)
    view.add_argument("--serve", action="store_true", help="serve it over HTTP on localhost")
    view.add_argument("--port", type=int, default=0, help="port for --serve (default: any free)")
    view.set_defaults(func=cmd_view)

    bench = commands.add_parser("bench", help="the benchmarks of benchmarks/ into one JSON",
                                description="Run the benchmarks of benchmarks/ (each writes "
                                            "JSON) and merge them into one file.")
    bench.add_argument("--out", type=Path, default=Path("results/bench.json"))
    bench.add_argument("--only", nargs="+", default=None,
                       help="some of the benchmarks (allocations, model, mpc, mujoco, loop)")
    bench.set_defaults(func=cmd_bench)

    experiment = commands.add_parser("experiment", help="reproduce a result of the paper",
                                     description="Reproduce a result of the paper into a folder.")
    names = experiment.add_subparsers(dest="experiment", metavar="NAME")
    for name in EXPERIMENTS:
        if importlib.util.find_spec(f"crocoddyl_cqdc.experiments.{name}") is None:
            continue
        module = _experiment_module(name)
        sub = names.add_parser(name, help=module.__doc__.splitlines()[0],
                               description=module.__doc__.split("\n\n")[0])
        module.add_arguments(sub)
        sub.set_defaults(func=module.main)
    experiment.set_defaults(func=lambda args: _unknown_experiment(args))
    return parser


def _unknown_experiment(args: argparse.Namespace) -> int:
    raise UsageError(f"name an experiment; valid experiments: {', '.join(EXPERIMENTS)}")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # An unknown experiment is a one-line error, as for systems and controllers.
    if len(argv) >= 2 and argv[0] == "experiment" and not argv[1].startswith("-") \
            and argv[1] not in EXPERIMENTS:
        print(f"cqdc: unknown experiment {argv[1]!r}; valid experiments: "
              f"{', '.join(EXPERIMENTS)}", file=sys.stderr)
        return EXIT_USAGE
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as error:
        print(f"cqdc: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    # `python -m crocoddyl_cqdc.cli`: run the imported module, whose UsageError the
    # experiments raise (this file as __main__ would define a second class).
    from crocoddyl_cqdc.cli import main as cli_main

    sys.exit(cli_main())

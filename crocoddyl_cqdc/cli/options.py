"""Options that several commands share, as argparse parent parsers (one wording each).

Each function returns a new parent parser (``parents=[...]`` of
`argparse.ArgumentParser`), so a command may set its own defaults without
changing another's. The value types reject a bad number when the command
line is parsed: a one-line error, exit status 2, before anything is written.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from ..control import CONTROL_DT, CONTROLLERS
from ..experiments.run import PLANTS, TASKS
from ..loop import MPC_PERIOD
from ..planning.references import YAW_RATE
from ..sim.engines import ENGINES
from ..systems import CONTACTS, SCENE_NAMES

Number = TypeVar("Number", int, float)


def _number(text: str, kind: Callable[[str], Number], need: str,
            accept: Callable[[Number], bool]) -> Number:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {need}, got {text!r}") from None
    if not accept(value):
        raise argparse.ArgumentTypeError(f"must be {need}, got {text!r}")
    return value


def non_negative_int(text: str) -> int:
    """An integer >= 0 (a seed)."""
    return _number(text, int, "an integer >= 0", lambda value: value >= 0)


def positive_int(text: str) -> int:
    """An integer >= 1 (a count)."""
    return _number(text, int, "an integer >= 1", lambda value: value >= 1)


def finite_float(text: str) -> float:
    """A finite number (a rate)."""
    return _number(text, float, "a finite number", math.isfinite)


def non_negative_float(text: str) -> float:
    """A finite number >= 0 (a level)."""
    return _number(text, float, "a finite number >= 0",
                   lambda value: math.isfinite(value) and value >= 0.0)


def positive_float(text: str) -> float:
    """A finite number > 0 (a duration, a limit)."""
    return _number(text, float, "a finite number > 0",
                   lambda value: math.isfinite(value) and value > 0.0)


def seed_range(text: str) -> list[int]:
    """Seeds as ``A-B`` (both included) or one seed, comma-separated parts: ``0-19,25``."""
    seeds: list[int] = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        try:
            first, last = int(low), int(high or low)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be seeds A-B or A, got {text!r}") from None
        if first < 0 or last < first:
            raise argparse.ArgumentTypeError(f"must be seeds A-B with 0 <= A <= B, got {text!r}")
        seeds += range(first, last + 1)
    return seeds


def out_folder(text: str) -> Path:
    """A folder to write into: not an existing file (it is created when the command starts)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} exists and is not a folder")
    return path


def out_file(text: str) -> Path:
    """A file to write: not an existing folder (its folder is created when the command starts)."""
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    return path


def _parent(*flags: str, **settings: Any) -> argparse.ArgumentParser:
    """A parent parser of one option (`argparse.ArgumentParser.add_argument`'s arguments)."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument(*flags, **settings)
    return parser


def system(default: str | None = None) -> argparse.ArgumentParser:
    """The positional SYSTEM, one of `SCENE_NAMES`, or ``--scene FILE`` instead (see
    `cli.run.run_system`); `default` is the command's when neither is given."""
    parser = _parent("system", metavar="SYSTEM", nargs="?", default=None, choices=SCENE_NAMES,
                     help="one of %(choices)s" + (f" (default {default})" if default else "")
                          + "; or --scene FILE")
    parser.add_argument("--scene", type=Path, default=None, metavar="FILE",
                        help="a scene file (.toml, docs/scenes.md) instead of SYSTEM: your own "
                             "object, its joint, start posture and task")
    return parser


def controller() -> argparse.ArgumentParser:
    """``--controller``: a low-level controller of `CONTROLLERS`."""
    return _parent("--controller", default="contact", choices=tuple(CONTROLLERS),
                   metavar="NAME", help="the low-level controller: %(choices)s (default "
                                        "%(default)s; open-loop is open-loop-knots)")


def plant() -> argparse.ArgumentParser:
    """``--plant``: the simulated world, one of `PLANTS`."""
    extras = ", ".join(name for name in ENGINES if name != "pybullet")  # a core dependency
    return _parent("--plant", default="pybullet", choices=PLANTS,
                   help="the simulated world: a torque plant at 1 kHz (optional extras: "
                        + extras + "; pip install \".[NAME]\") or the cqdc model itself "
                        "(default %(default)s)")


def plants(default: tuple[str, ...]) -> argparse.ArgumentParser:
    """``--plants``: the torque plants a study runs each trial on, some of `ENGINES`."""
    return _parent("--plants", nargs="+", default=list(default), choices=tuple(ENGINES),
                   metavar="PLANT",
                   help="the torque plants to run every trial on, a table row per plant and "
                        "controller: some of %(choices)s (default: "
                        + " ".join(default) + ")")


def task() -> argparse.ArgumentParser:
    """``--task``: what the object is asked to do, one of `TASKS` (None: the command's choice)."""
    return _parent("--task", default=None, choices=TASKS,
                   help="yaw (a commanded yaw rate) or goal (a free object: an SO(3) goal "
                        "held); default the scene's task (free_sphere's is goal)")


def rate(default: float | None = YAW_RATE) -> argparse.ArgumentParser:
    """``--rate``: the commanded yaw rate (None: the scene's)."""
    return _parent("--rate", type=finite_float, default=default,
                   help="commanded yaw rate [rad/s] (default "
                        + ("the scene's task rate" if default is None else "%(default)s") + ")")


def mpc_period() -> argparse.ArgumentParser:
    """``--mpc-period``: how often the MPC replans on a torque plant."""
    return _parent("--mpc-period", type=positive_float, default=MPC_PERIOD, metavar="SECONDS",
                   help="the MPC's replanning period on a torque plant [s], a multiple of the "
                        f"low-level controller's {CONTROL_DT:g} s (default %(default)g: 20 Hz)")


def duration() -> argparse.ArgumentParser:
    """``--duration``: simulated seconds of a run."""
    return _parent("--duration", type=positive_float, default=10.0,
                   help="simulated seconds of a run (default %(default)g)")


def seed(help_text: str = "perturbation and noise seed (default %(default)s)"
         ) -> argparse.ArgumentParser:
    """``--seed``: the seed of a run (or of a study's first trial)."""
    return _parent("--seed", type=non_negative_int, default=0, help=help_text)


def contacts() -> argparse.ArgumentParser:
    """``--contacts``: which hand bodies the model pairs with the object."""
    return _parent("--contacts", choices=CONTACTS, default="fingertips",
                   help="the hand bodies the model pairs with the object: the fingertips (the "
                        "paper's model, default) or the whole hand (palm and every link)")


def pd_prediction() -> argparse.ArgumentParser:
    """``--pd-prediction {free,contact,tactile}``: `JointPDParams.prediction`."""
    return _parent("--pd-prediction", default="free", choices=("free", "contact", "tactile"),
                   help="the joint PD's predicted state: free motion (default), fingertips "
                        "kept on the object they touch (the simulator's contact points), or "
                        "on it where the tactile sensors feel it (JointPDParams.prediction)")


def torque_limit() -> argparse.ArgumentParser:
    """``--torque-limit``: the torque plants' ``torque_limit`` (None: the plant's default)."""
    return _parent("--torque-limit", type=positive_float, default=None,
                   help="joint torque limit of the simulated hand [N m] (default: the "
                        "plant's torque_limit, the real Allegro's 0.7)")


def design() -> argparse.ArgumentParser:
    """``--design NAME``: a plan-plant design of `experiments.designs.DESIGNS`."""
    from ..experiments.designs import DESIGNS

    return _parent("--design", choices=tuple(DESIGNS), default="default", metavar="NAME",
                   help="a plan-plant design of experiments.designs, the same for every "
                        "controller's plans (default %(default)s: the system's own "
                        "settings): " + ", ".join(DESIGNS))


def workers() -> argparse.ArgumentParser:
    """``--workers``: local processes of a study."""
    return _parent("--workers", type=positive_int, default=None,
                   help="local worker processes (default: one per core)")


def ray_address_value(text: str) -> str:
    """A Ray address (a cluster's, auto or local), given that Ray is installed."""
    if importlib.util.find_spec("ray") is None:
        raise argparse.ArgumentTypeError("needs Ray, an optional extra: pip install \".[ray]\"")
    return text


def ray_address() -> argparse.ArgumentParser:
    """``--ray-address``: run a study's trials on a Ray cluster."""
    return _parent("--ray-address", type=ray_address_value, default=None, metavar="ADDRESS",
                   help="run the trials as Ray tasks: a cluster address, auto or local "
                        "(needs the optional extra: pip install \".[ray]\")")


def out(default: Path | None, help_text: str) -> argparse.ArgumentParser:
    """``--out``: the folder a command writes into."""
    return _parent("--out", type=out_folder, default=default, metavar="DIR", help=help_text)

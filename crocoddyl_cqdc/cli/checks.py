"""What a command checks before it writes anything: the runs it will make, its output folder.

A run's bad value or combination (``--set w_qd=-5``, ``--task goal`` on a
hinge) raises a ValueError only once the run builds its parts, and a plant
whose engine is not installed (``--plant mujoco`` without the extra) an
ImportError once it opens; `check_runs` builds them first, so the command
stops with a one-line `UsageError` and no folder. `make_folder` then creates the folder, an unwritable place being a
`UsageError` too.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from ..errors import UsageError
from ..control import make_controller
from ..experiments.run import RunConfig, make_task
from ..sim.engines import require
from ..systems import System, load_system


def check_runs(configs: Iterable[RunConfig]) -> None:
    """Validate each config, build its system, task and low-level controller, and find its
    torque plant's engine."""
    systems: dict[tuple[str, bool], System] = {}
    for config in configs:
        try:
            config.validate()
            key = (config.system, config.contacts)
            if key not in systems:
                systems[key] = load_system(*key)
            make_task(systems[key], config)
            if config.torque_plant:
                make_controller(config.controller, systems[key], config.contact)
                require(config.plant)
        except (ValueError, TypeError, ImportError) as error:
            raise UsageError(str(error)) from None


def make_folder(path: Path) -> None:
    """Create ``path`` (and its parents) unless it is a folder already."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"cannot create the folder {path}: {error.strerror or error}") from None

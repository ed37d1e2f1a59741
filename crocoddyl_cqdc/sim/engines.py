"""The torque plants by name: which module holds each engine, and the extra it needs.

Each engine's module is imported only when a run opens it (`plant_class`),
so the package imports without the optional engines; `require` says in
one line which extra to install when one is absent.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import NamedTuple


class Engine(NamedTuple):
    """Where a torque plant lives: ``crocoddyl_cqdc.sim.<module>.<class_name>``, built as
    ``class_name(system, settings, seed=...)`` from the `RunConfig` field ``settings``;
    ``package`` is what it imports (the optional extra of the same name as the plant),
    ``title`` the engine's name in messages."""

    module: str
    class_name: str
    settings: str
    package: str
    title: str


ENGINES: dict[str, Engine] = {
    "pybullet": Engine("bullet", "PyBulletEnv", "bullet", "pybullet", "PyBullet"),
    "mujoco": Engine("mujoco_env", "MuJoCoEnv", "mujoco", "mujoco", "MuJoCo"),
    "drake": Engine("drake_env", "DrakeEnv", "drake", "pydrake", "Drake"),
}
"""The torque plants, by the name ``--plant`` takes."""


def require(plant: str) -> Engine:
    """The engine of `plant`; a ValueError names the valid plants, an ImportError the
    extra to install when the engine's package is absent."""
    if plant not in ENGINES:
        raise ValueError(f"unknown torque plant {plant!r}; valid: {', '.join(ENGINES)}")
    engine = ENGINES[plant]
    if importlib.util.find_spec(engine.package) is None:
        raise ImportError(f"the {plant} plant needs {engine.title}, an optional extra: "
                          f"pip install \".[{plant}]\"")
    return engine


def plant_class(plant: str) -> type:
    """The class of the torque plant `plant`, its module imported now (see `require`)."""
    engine = require(plant)
    module = importlib.import_module(f"{__package__}.{engine.module}")
    return getattr(module, engine.class_name)

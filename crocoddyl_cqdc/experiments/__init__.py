"""The paper's experiments, each a function returning data: single runs first."""

from .run import PLANTS, TASKS, RunConfig, execute

__all__ = ["PLANTS", "RunConfig", "TASKS", "execute"]

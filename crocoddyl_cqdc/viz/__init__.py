"""Meshcat views of the systems: the shared scene, a live viewer, replays; and plots.

`plots` (matplotlib) is imported on demand: ``from crocoddyl_cqdc.viz import plots``.
"""

from .live import Viewer
from .replay import write_replay
from .scene import HandScene

__all__ = ["HandScene", "Viewer", "write_replay"]

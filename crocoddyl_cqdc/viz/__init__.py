"""Meshcat views of the systems: replays (and, later, a live viewer)."""

from .replay import write_replay

__all__ = ["write_replay"]

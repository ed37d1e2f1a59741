"""PyBullet, imported without its ``pybullet build time: ...`` line.

PyBullet's C code prints that line on import (to stderr), once per process
(each worker of a study too), in the middle of progress bars and of output
meant for pipes. File descriptors 1 and 2 point at /dev/null while it
loads, and C's stdio buffers are flushed there before they are restored.
An import error is still raised, after they are.
"""

from __future__ import annotations

import ctypes
import os
import sys
from types import ModuleType


def _import_quietly() -> ModuleType:
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as null:
            for fd in saved:
                os.dup2(null.fileno(), fd)
            import pybullet

            ctypes.CDLL(None).fflush(None)
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
    return pybullet


pybullet = _import_quietly()

__all__ = ["pybullet"]

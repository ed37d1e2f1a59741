"""PyBullet, imported without its ``pybullet build time: ...`` line.

PyBullet's C code prints that line to stdout on import, once per process
(each worker of a study too), in the middle of progress bars and of output
meant for pipes. File descriptor 1 points at /dev/null while it loads.
"""

from __future__ import annotations

import os
import sys
from types import ModuleType


def _import_quietly() -> ModuleType:
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            import pybullet
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    return pybullet


pybullet = _import_quietly()

__all__ = ["pybullet"]

"""The BLAS kernel numpy computes with, which a closed-loop run depends on.

numpy's OpenBLAS chooses its kernels by CPU (``OPENBLAS_CORETYPE`` overrides
the choice). Other kernels round the controllers' small matrix products
differently in the last bits, and the near-chaotic contact in PyBullet turns
that into another run: ``metrics.json`` records the kernel beside the seed.
"""

from __future__ import annotations

import numpy as np  # noqa: F401  (loads the BLAS that numpy uses)
from threadpoolctl import threadpool_info


def blas_kernel() -> str | None:
    """The kernel of the BLAS loaded in this process (OpenBLAS's architecture,
    e.g. ``"Haswell"``, ``"SkylakeX"``; another BLAS's name), None if none is found."""
    for library in threadpool_info():
        if library.get("user_api") == "blas":
            return library.get("architecture") or library.get("internal_api")
    return None

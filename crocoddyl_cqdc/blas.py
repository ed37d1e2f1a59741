"""The BLAS kernel numpy computes with, which a closed-loop run depends on.

numpy's OpenBLAS chooses its kernels by CPU (``OPENBLAS_CORETYPE`` overrides
the choice). Other kernels round the controllers' small matrix products
differently in the last bits, and the near-chaotic contact in PyBullet turns
that into another run: ``metrics.json`` records the kernel beside the seed.
"""

from __future__ import annotations

import ctypes
import sys

import numpy as np  # noqa: F401  (loads the OpenBLAS that numpy uses)

# OpenBLAS's corename query under the names its builds export (numpy's wheels
# ship scipy-openblas with prefixed, 64-bit-integer symbols).
_CORENAME_SYMBOLS = ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename")


def blas_kernel() -> str | None:
    """OpenBLAS's kernel name in this process (e.g. ``"Haswell"``, ``"SkylakeX"``),
    or None where numpy's BLAS is not an OpenBLAS found in the process's maps (Linux)."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps
                            if "openblas" in line.lower() and line.split()[-1].startswith("/")})
    except OSError:
        return None
    for path in paths:
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in _CORENAME_SYMBOLS:
            query = getattr(library, symbol, None)
            if query is not None:
                query.restype = ctypes.c_char_p
                name = query()
                return name.decode().strip() if name else None
    return None

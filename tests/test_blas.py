"""The BLAS kernel a run records: the one numpy's OpenBLAS computes with."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from crocoddyl_cqdc.blas import blas_kernel


def cpu_flags() -> set[str]:
    for line in Path("/proc/cpuinfo").read_text().splitlines():
        if line.startswith("flags"):
            return set(line.split(":", 1)[1].split())
    return set()


def kernel_in_subprocess(coretype: str) -> str:
    env = {**os.environ, "OPENBLAS_CORETYPE": coretype}
    code = "from crocoddyl_cqdc.blas import blas_kernel; print(blas_kernel())"
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True,
                            env=env, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout.strip()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the CPU flags in /proc/cpuinfo")
def test_blas_kernel_is_the_one_openblas_was_told_to_use() -> None:
    kernel = blas_kernel()
    if kernel is None:
        pytest.skip("threadpoolctl finds no BLAS loaded by numpy here")
    assert kernel.isidentifier()
    # The override users reproduce runs with: reported as given (where the CPU runs it).
    if {"avx2", "fma"} <= cpu_flags():
        assert kernel_in_subprocess("Haswell") == "Haswell"
    if "sse4_2" in cpu_flags():
        assert kernel_in_subprocess("Nehalem") == "Nehalem"

"""calc and calcDiff allocate nothing on the heap (counted by benchmarks/bench_allocations.py)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench_allocations.py"


@pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                    reason="needs a C compiler for the malloc counter")
def test_nodes_do_not_allocate(tmp_path: Path) -> None:
    out = tmp_path / "allocations.json"
    subprocess.run([sys.executable, str(BENCH), "--calls", "300", "--out", str(out)], check=True,
                   capture_output=True)
    results = {r["system"]: r for r in json.loads(out.read_text())["results"]}
    # The binding's own conversions are measured (so the subtraction is real) ...
    assert results["rotz_sphere"]["binding_conversions_per_call"]["calc"] > 0
    # ... and the nodes add none, but for the free sphere's separating start,
    # whose factorization is resized when the number of active contacts changes.
    assert results["rotz_sphere"]["calc_per_node"]["max"] == 0
    assert results["rotz_sphere"]["calcDiff_per_node"]["max"] == 0
    assert results["free_sphere"]["calcDiff_per_node"]["max"] == 0
    assert results["free_sphere"]["calc_per_node"]["mean"] < 1.0

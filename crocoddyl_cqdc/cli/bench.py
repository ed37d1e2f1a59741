"""`cqdc bench`: run the benchmarks of the source tree's benchmarks/ and merge their JSON."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from ..errors import UsageError
from .checks import make_folder

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
"""The ``bench_*.py`` scripts: beside the package in a clone (not installed)."""


def benchmark_names() -> tuple[str, ...]:
    """The benchmarks of `BENCHMARKS` (``bench_NAME.py``), empty outside a clone."""
    return tuple(sorted(s.stem.removeprefix("bench_") for s in BENCHMARKS.glob("bench_*.py")))


def cmd_bench(args: argparse.Namespace) -> int:
    """Run every benchmark (or those of --only), writing the merged JSON as it goes."""
    names = [name for name in benchmark_names() if not args.only or name in args.only]
    if not names:
        raise UsageError(f"no benchmarks/ beside the package ({BENCHMARKS}): "
                         "run cqdc bench from a clone")
    make_folder(args.out.parent)
    merged: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            out = Path(tmp) / f"{name}.json"
            print(f"cqdc bench: {name} ...", flush=True)
            done = subprocess.run([sys.executable, str(BENCHMARKS / f"bench_{name}.py"),
                                   "--out", str(out)])
            if done.returncode != 0 or not out.is_file():
                merged[name] = {"status": f"failed (exit status {done.returncode})"}
                continue
            merged[name] = json.loads(out.read_text())
            args.out.write_text(json.dumps(merged, indent=2))  # as it goes
    args.out.write_text(json.dumps(merged, indent=2))
    print(f"wrote {args.out}")
    return 0 if all("status" not in entry for entry in merged.values()) else 1

"""Peak memory of a closed-loop run against its duration: a long run costs no more than a short one.

Each duration runs ``cqdc run SYSTEM --duration D`` in a fresh process
(the series and the plans streamed to disk a second at a time, the metrics
read back from the files in chunks) and records the process's peak resident
memory (``ru_maxrss`` of ``os.wait4``), the wall time and the size of the
files it wrote. The growth from the shortest run to each longer one is the
figure to watch: it should stay near zero, whatever the duration.

    python benchmarks/bench_memory.py [--system rotz_sphere] [--durations 10 300 3600]
                                      [--out results/bench_memory.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def measure(system: str, duration: float, folder: Path) -> dict[str, float | str]:
    """One run in a child process: its peak resident memory [MB], wall time and files."""
    command = [sys.executable, "-m", "crocoddyl_cqdc.cli", "run", system, "--duration",
               f"{duration:g}", "--out", str(folder)]
    start = time.perf_counter()
    # The progress bar goes to a file: a pipe nobody reads would fill and block the run.
    with tempfile.TemporaryFile("w+") as log:
        child = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=log, text=True)
        _, status, usage = os.wait4(child.pid, 0)
        wall = time.perf_counter() - start
        log.seek(0)
        stderr = log.read()
    code = os.waitstatus_to_exitcode(status)
    if code != 0:
        raise RuntimeError(f"cqdc run {system} --duration {duration:g} exited {code}: "
                           f"{stderr.strip().splitlines()[-1] if stderr.strip() else ''}")
    metrics = json.loads((folder / "metrics.json").read_text())
    files = {path.name: path.stat().st_size / 1e6 for path in folder.iterdir() if path.is_file()}
    return {"duration_s": duration, "status": metrics["status"],
            "peak_rss_mb": usage.ru_maxrss / 1024.0, "wall_s": wall, "files_mb": files}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="rotz_sphere", help="the system to run")
    parser.add_argument("--durations", type=float, nargs="+", default=[10.0, 300.0, 3600.0],
                        help="simulated seconds of each run (the first is the reference)")
    parser.add_argument("--out", type=Path, default=Path("results/bench_memory.json"),
                        help="the JSON file, rewritten after every run")
    args = parser.parse_args()
    report: dict = {"benchmark": "peak memory of a run against its duration",
                    "system": args.system, "machine": platform.processor() or platform.machine(),
                    "runs": []}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for duration in args.durations:
            run = measure(args.system, duration, Path(tmp) / f"run-{duration:g}")
            run["growth_mb"] = run["peak_rss_mb"] - (report["runs"][0]["peak_rss_mb"]
                                                     if report["runs"] else run["peak_rss_mb"])
            report["runs"].append(run)
            args.out.write_text(json.dumps(report, indent=2))  # as it goes
            print(f"{args.system} {duration:g} s: peak {run['peak_rss_mb']:.0f} MB "
                  f"(+{run['growth_mb']:.1f} MB), {run['wall_s']:.0f} s wall, "
                  f"files {sum(run['files_mb'].values()):.1f} MB", flush=True)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

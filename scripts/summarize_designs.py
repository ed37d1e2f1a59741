"""Means per design and task of a `compare_designs.py` JSON-lines file, as a Markdown table.

One row per system, task, design, the changes set over it (``--mpc-period``, ``--mpc``,
``--plant-set``) and seed group (the tuning seeds below 100, the held-out ones from 100).
The means are over the runs that ended ok (a lost run's metrics stop where it was lost);
``270deg_3cm`` counts the runs that turned 4.7 rad or more and ended within 3 cm of the
start (issue 29's yaw-task floor).

    python scripts/summarize_designs.py OUT.jsonl [OUT.jsonl ...] [--columns NAME ...]

``--columns`` keeps some of the metric columns (`COLUMNS`), in the order given.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np

COLUMNS = ("rotation", "rotation_speed", "slippage", "joint_speed", "rotation_ratio",
           "position_ratio", "direction_error", "force_ratio", "reference_force_ratio",
           "tangential_force_ratio", "planned_force", "measured_force",
           "planned_across_gap_share", "moment_cosine", "net_moment_ratio",
           "orientation_error_rad", "position_error_m")
YAW_FLOOR = (4.7, 0.03)
"""Issue 29's yaw task: at least 4.7 rad (270 degrees) in 20 s, within 3 cm of the start."""


def changes(entry: dict) -> str:
    """The fields set over the design, compactly."""
    items = {**({"mpc_period": entry["mpc_period"]} if "mpc_period" in entry else {}),
             **entry.get("mpc_changes", {}), **entry.get("plant_changes", {})}
    return ", ".join(f"{k}={v}" for k, v in items.items()) or "-"


def main(paths: list[str], columns: tuple[str, ...] = COLUMNS) -> None:
    groups: dict[tuple[str, ...], list[dict]] = defaultdict(list)
    for path in paths:
        for line in open(path):
            if line.strip():
                entry = json.loads(line)
                seeds = "100-" if entry["seed"] >= 100 else "0-99"
                groups[(entry["system"], entry["task"], entry["design"], changes(entry),
                        seeds)].append(entry)
    print("| system | task | design | changes | seeds | runs ok | 270deg_3cm | "
          + " | ".join(columns) + " |")
    print("|" + "---|" * (7 + len(columns)))
    for key, rows in sorted(groups.items()):
        ok = [r for r in rows if r["status"] == "ok"]
        cells = []
        for name in columns:
            values = [r[name] for r in ok if r.get(name) is not None]
            cells.append(f"{np.mean(values):.3g}" if values else "-")
        floor = sum(r.get("rotation", 0.0) >= YAW_FLOOR[0]
                    and r.get("position_error_m", np.inf) <= YAW_FLOOR[1] for r in ok)
        print("| " + " | ".join(key) + f" | {len(ok)}/{len(rows)} | {floor} | "
              + " | ".join(cells) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", metavar="OUT.jsonl")
    parser.add_argument("--columns", nargs="+", choices=COLUMNS, default=list(COLUMNS),
                        metavar="NAME", help="metric columns to keep: " + ", ".join(COLUMNS))
    args = parser.parse_args()
    main(args.paths, tuple(args.columns))

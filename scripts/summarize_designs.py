"""Means per design and task of a `compare_designs.py` JSON-lines file, as a Markdown table.

    python scripts/summarize_designs.py OUT.jsonl
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict

import numpy as np

COLUMNS = ("rotation_speed", "slippage", "joint_speed", "rotation_ratio", "position_ratio",
           "force_ratio", "planned_force", "measured_force", "planned_across_gap_share",
           "orientation_error_rad", "position_error_m")


def main(path: str) -> None:
    groups: dict[tuple[str, str, str], list[dict]] = defaultdict(list)
    for line in open(path):
        if line.strip():
            entry = json.loads(line)
            groups[(entry["system"], entry["task"], entry["design"])].append(entry)
    print("| system | task | design | runs ok | " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * (4 + len(COLUMNS)))
    for (system, task, design), rows in sorted(groups.items()):
        cells = []
        for name in COLUMNS:
            values = [r[name] for r in rows if r.get(name) is not None]
            cells.append(f"{np.mean(values):.3g}" if values else "-")
        ok = sum(r["status"] == "ok" for r in rows)
        print(f"| {system} | {task} | {design} | {ok}/{len(rows)} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1])

"""Writes sphere_pair_baseline.npz: calc/calcDiff of the sphere-X pairs at fixed points.

Written with the build of the convex-convex pairs' merge, whose sphere pairs
gave the numbers of the build before them (commit 7b2b007) bit for bit: the
test `test_convex_pairs.py::test_sphere_pair_results_unchanged` asserts that a
build still does (regenerate it only for a deliberate change of the sphere
pairs' numbers, or other compiler flags). The points are stored, so
the file does not depend on how they were drawn.

    PYTHONPATH=. python tests/data/make_sphere_pair_baseline.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import crocoddyl_cqdc as cq  # noqa: E402
from conftest import make_model  # noqa: E402
from test_convex_pairs import distal_link_system  # noqa: E402
from test_model_derivatives import random_point  # noqa: E402

CASES = [(name, False) for name in cq.SYSTEM_NAMES] + [("rotz_sphere", True), ("free_sphere", True)]
POINTS = 6


def main() -> None:
    rng = np.random.default_rng(20261224)
    out: dict[str, np.ndarray] = {}
    for name, links in CASES:
        system = distal_link_system(name) if links else cq.load_system(name)
        model = make_model(system)
        data = model.createData()
        key = f"{name}{'_links' if links else ''}"
        rows = []
        while len(rows) < POINTS:
            q, u = random_point(system, rng)
            model.calc(data, q, u)
            if not any(c.active for c in data.contacts):
                continue
            model.calcDiff(data, q, u)
            rows.append(dict(q=q, u=u, xnext=data.xnext.copy(), cost=np.array(data.cost),
                             Fx=data.Fx.copy(), Fu=data.Fu.copy(), Lx=data.Lx.copy(),
                             Lu=data.Lu.copy(),
                             phi=np.array([c.phi for c in data.contacts]),
                             normal=np.array([c.normal for c in data.contacts]),
                             force=np.array([c.force for c in data.contacts])))
        for field in rows[0]:
            out[f"{key}/{field}"] = np.stack([r[field] for r in rows])
    np.savez_compressed(HERE / "sphere_pair_baseline.npz", **out)
    print(f"wrote {len(out)} arrays")


if __name__ == "__main__":
    main()

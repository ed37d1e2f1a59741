"""Where the plans' force across a gap comes from: the convex relaxation's boundary layer.

The MPC runs on the CQDC plant (yaw task, 0.79 rad/s); at every step, for every running
node's fingertip pair carrying more than 0.3 N, it compares the pair's distance at the
step's end as the relaxed step gives it, ``h s = gap + h n'W v*``, with ``mu h |v_t|``
(``v_t`` the pair's tangential relative velocity): a sliding pair with force is separated
by at least that much, where a rigid contact would touch.

    python scripts/boundary_layer.py [--systems rotz_sphere free_sphere] [--steps 60]
        [--mpc kappa=1e4 ...]
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import crocoddyl_cqdc as cq  # noqa: E402
from typing import get_type_hints  # noqa: E402

from crocoddyl_cqdc.cli.assignments import assignments  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC, MPCConfig, YawRate, default_config  # noqa: E402
from crocoddyl_cqdc.sim import CQDCPlant  # noqa: E402

FORCE = 0.3  # [N]: the pairs counted
GAP = 1e-3  # [m]: "across a gap", as in `metrics.planned_force_across_gap`


def measure(system: cq.System, steps: int, overrides: dict) -> dict[str, float]:
    config = default_config(system, **overrides)
    mpc = ContactImplicitMPC(system, YawRate(system, 0.79), config=config)
    plant = CQDCPlant(system)
    q = system.q0.copy()
    plant.reset(q)
    mu, h = system.friction, config.h
    rows = []  # force, h s, mu h |v_t|
    for k in range(steps):
        result = mpc.step(q, config.h * k)
        for data in mpc.problem.runningDatas:
            for i in system.fingertip_pairs:
                contact = data.contacts[i]
                force = float(np.linalg.norm(contact.force))
                if not contact.active or force < FORCE:
                    continue
                w = np.asarray(contact.jacobian) @ np.asarray(data.v)
                n = np.asarray(contact.normal)
                slide = np.linalg.norm(w - (n @ w) * n)
                rows.append((force, h * contact.s, mu * h * slide))
        plant.step(result.us[0])
        q = plant.observe().q
    r = np.array(rows)
    far = r[:, 1] > GAP
    ratio = r[far, 1] / np.maximum(r[far, 2], 1e-12)
    layer = far & (np.abs(r[:, 1] - r[:, 2]) <= 0.1 * r[:, 2])
    return {"pairs": int(len(r)), "force_across_gap_share": float(r[far, 0].sum() / r[:, 0].sum()),
            "end_distance_over_mu_h_vt_quartiles": [float(x) for x in np.percentile(ratio, [25, 50, 75])],
            "gap_force_within_10pct_of_mu_h_vt": float(r[layer, 0].sum() / r[far, 0].sum()),
            "median_end_distance_mm_across_gap": float(1e3 * np.median(r[far, 1])),
            "median_slide_m_s_across_gap": float(np.median(r[far, 2]) / (mu * h)),
            "mean_force_n": float(r[:, 0].mean())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--systems", nargs="+", default=["rotz_sphere", "free_sphere"])
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--mpc", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    overrides = assignments(args.mpc, "--mpc", get_type_hints(MPCConfig))
    for name in args.systems:
        print(json.dumps({"system": name, "mpc": overrides,
                          **measure(cq.load_system(name), args.steps, overrides)}))


if __name__ == "__main__":
    main()

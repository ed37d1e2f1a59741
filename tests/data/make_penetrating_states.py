"""Writes penetrating_states.npz: measured states at which the whole-hand model had no step.

PyBullet lets the hand's links and the table sink a few hundredths of a
millimetre into the free sphere; before the phase-I start (barrier-solver.cpp)
the whole-hand model raised "No strictly feasible velocity" at such states in
most of the free sphere's goal runs. This reruns those closed loops (the
same configuration as `cqdc run free_sphere --contacts whole_hand --task goal
--seed S`) with an MPC that records the measured configuration of every step
(the last one is where a run failed), and stores, per seed, the last few
states before the end. The states are stored, so the test does not depend on
PyBullet or on how they were reached.

    PYTHONPATH=. python tests/data/make_penetrating_states.py
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))

from crocoddyl_cqdc.experiments import run as runs  # noqa: E402
from crocoddyl_cqdc.planning.mpc import ContactImplicitMPC  # noqa: E402

SEEDS = [1, 2, 4, 9, 100, 103, 104, 106]
KEEP = 3  # states per seed: the failing one and the two before it


def main() -> None:
    out: dict[str, np.ndarray] = {}
    step = ContactImplicitMPC.step
    for seed in SEEDS:
        seen: list[np.ndarray] = []

        def recording(self, q, t, _seen=seen):
            _seen.append(np.array(q, dtype=float))
            return step(self, q, t)

        ContactImplicitMPC.step = recording
        try:
            config = runs.RunConfig(system="free_sphere", contacts="whole_hand", task="goal",
                                    seed=seed, duration=10.0)
            metrics = runs.execute(config)
        finally:
            ContactImplicitMPC.step = step
        print(seed, metrics["status"], metrics["reason"][:100])
        out[f"seed{seed}/q"] = np.stack(seen[-KEEP:])
        out[f"seed{seed}/failed"] = np.array(metrics["status"] == "mpc_error")
    np.savez_compressed(HERE / "penetrating_states.npz", **out)
    print(f"wrote {len(out)} arrays")


if __name__ == "__main__":
    main()

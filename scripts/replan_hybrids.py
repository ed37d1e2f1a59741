"""Why the plans made from a plant's states turn the object slower: replan from hybrids.

Replays a recorded run's measured states (``plans.npy``, the MPC's input at every step)
through a fresh MPC built from its ``metrics.json``, which reproduces its plans bit for
bit. At every step a second MPC, given the first one's warm start, also plans from a
hybrid state: the state the previous plan predicted for this time, with some parts
replaced by the measured ones; or the measured state with each pair that the previous
plan put farther off moved back along its normal to that predicted distance (the least
joint motion of its finger). Prints the median planned yaw rate of the plans' first step
and of their horizon [rad/s], about the system's vertical.

    python scripts/replan_hybrids.py RUN_DIR [RUN_DIR ...]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import crocoddyl  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from crocoddyl_cqdc import ActionModelCQDC  # noqa: E402
from crocoddyl_cqdc.experiments.run import config_from_dict, make_task  # noqa: E402
from crocoddyl_cqdc.metrics import object_yaw  # noqa: E402
from crocoddyl_cqdc.planning import ContactImplicitMPC  # noqa: E402
from crocoddyl_cqdc.systems import System, load_system  # noqa: E402


def plan_rates(system: System, xs: np.ndarray, h: float) -> tuple[float, float]:
    """(first step, whole horizon) yaw rates of a plan's knots about the vertical."""
    yaw = object_yaw(system, xs)
    return float(yaw[1] - yaw[0]) / h, float(yaw[-1] - yaw[0]) / (h * (len(xs) - 1))


class Lift:
    """The measured state with each hand pair closer than ``target`` moved back along its
    normal to it: ``q_hand += d J' / (J J')``, ``J = n'W`` on the hand's joints."""

    def __init__(self, system: System, h: float) -> None:
        self.system = system
        self.model = ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu),
                                     h, 100.0)
        self.data = self.model.createData()
        self.hand_v = np.asarray(system.hand_v)

    def __call__(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        self.model.calc(self.data, q, np.zeros(self.system.nu))
        out = q.copy()
        for c, distance in zip(self.data.contacts, target, strict=True):
            row = (c.normal @ c.jacobian)[self.hand_v]
            if not c.active or row @ row < 1e-12 or distance <= c.phi:
                continue  # far, not moved by the hand (the table), or not closer
            out[self.system.hand_q] += ((distance - c.phi) / (row @ row)) * row
        return out


def hybrids(run: Path) -> dict[str, tuple[float, float]]:
    metrics = json.loads((run / "metrics.json").read_text())
    config = config_from_dict(metrics["config"])
    system = load_system(config.system, contacts=config.contacts)
    reference = make_task(system, config).reference
    replay, probe = (ContactImplicitMPC(system, reference, config=config.mpc_config())
                     for _ in range(2))
    h = replay.config.h
    lift = Lift(system, h)
    plans = np.load(run / "plans.npy")
    parts = {"object": np.asarray(system.object_q), "hand": np.asarray(system.hand_q)}
    parts.update({f"{finger} finger": np.asarray(system.hand_q)[index]
                  for finger, index in system.fingers.items()})
    rows: dict[str, list] = {"recorded": [], "replayed": [], "measured": [], "predicted": [],
                             **{f"predicted, measured {name}": [] for name in parts},
                             "measured, lifted to the predicted distances": []}
    deviation = 0.0
    for xs, t in zip(plans["xs"], plans["t"], strict=True):
        q, t = xs[0], float(t)
        rows["recorded"].append(plan_rates(system, xs, h))
        previous = replay._previous
        if previous is not None:
            shift = (t - previous.t) / h
            i = min(int(math.floor(shift)), len(previous.xs) - 2)
            w = shift - i
            predicted = pin.interpolate(system.model, previous.xs[i], previous.xs[i + 1], w)
            distances = (1 - w) * previous.phi[i] + w * previous.phi[min(i + 1, len(previous.phi) - 1)]
            states = {"measured": q, "predicted": predicted,
                      "measured, lifted to the predicted distances": lift(q, distances)}
            for name, index in parts.items():
                state = predicted.copy()
                state[index] = q[index]
                if system.free_object:
                    quaternion = system.object_q[3:]
                    state[quaternion] /= np.linalg.norm(state[quaternion])
                states[f"predicted, measured {name}"] = state
            for name, state in states.items():
                probe._previous, probe._warm_plan = replay._previous, replay._warm_plan
                rows[name].append(plan_rates(system, probe.step(state, t).xs, h))
        replayed = replay.step(q, t).xs
        rows["replayed"].append(plan_rates(system, replayed, h))
        deviation = max(deviation, float(np.max(np.abs(replayed - xs))))
    print(f"{run}: the replayed plans differ from the recorded ones by {deviation:.1e} at most")
    return {name: tuple(np.median(values, axis=0)) for name, values in rows.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path)
    for run in parser.parse_args().runs:
        print(f"{run}: median planned yaw rate [rad/s], first step / horizon")
        for name, (first, horizon) in hybrids(run).items():
            print(f"  {name:46s} {first:7.3f} {horizon:7.3f}")


if __name__ == "__main__":
    main()

"""The issue's 20 s runs: contact-implicit MPC on all four systems, CQDC plant.

Each run starts from ``system.q0`` and takes 200 MPC steps (h = 0.1 s) with
the CQDC model as the plant (kappa = 1e4; the planner uses 100):

- ``rotz_sphere``, ``rotz_cuboid``: yaw rate 0.79 rad/s;
- ``rotz_valve``: yaw rate 0.79 rad/s, with the authors' sinusoidal finger
  reset, and -0.79 rad/s (the direction for which their finger phases lower
  the fingertips in the order the capsule sweeps past them);
- ``free_sphere``: an SO(3) goal 90 degrees about the vertical, and a yaw rate
  of 0.79 rad/s.

It prints and saves (JSON) the rotation, the contact events per finger
(``phi < 3 mm``, and force above 0.1 N: the model's relaxed friction cone lets
a fingertip sliding past the object push it from a few millimetres away), the
rotation made in steps with no fingertip within 3 mm, the free sphere's goal
error and drift, and solve times, and
plots the finger gaiting of the RotZ runs (contacts shaded, yaw in grey) as in
the paper's Fig. 6.

    PYTHONPATH=. python demos/rotation_runs.py [--steps 200] [--substeps 1] [--out demos/results]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin
from tqdm import tqdm

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.loop import ClosedLoopLog, run_closed_loop
from crocoddyl_cqdc.metrics import CONTACT_THRESHOLD, drift, object_yaw, pair_labels, summary
from crocoddyl_cqdc.planning import ContactImplicitMPC, GoalPose, Reference, YawRate
from crocoddyl_cqdc.sim import PLANT_KAPPA, CQDCPlant
from crocoddyl_cqdc.systems.allegro import FINGERS

RATE = 0.79


def run(system: cq.System, reference: Reference, steps: int, label: str,
        substeps: int) -> ClosedLoopLog:
    mpc = ContactImplicitMPC(system, reference)
    plant = CQDCPlant(system, substeps=substeps)
    with tqdm(total=steps, desc=label, leave=False) as bar:
        return run_closed_loop(mpc, plant, steps, callback=lambda k, r: bar.update())


def plot_gaiting(runs: dict[str, tuple[cq.System, ClosedLoopLog]], path: Path) -> None:
    plt.switch_backend("Agg")
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 2.6 * len(runs)), squeeze=False)
    for ax, (label, (system, log)) in zip(axes[:, 0], runs.items(), strict=True):
        t, labels = log.times[:-1], pair_labels(log.pair_names)
        for k, finger in enumerate(FINGERS):
            contact = log.phi[:, labels.index(finger)] < CONTACT_THRESHOLD
            ax.fill_between(t, k, k + 0.8, where=contact, step="post", alpha=0.6, label=finger)
        ax.set_yticks(np.arange(4) + 0.4, FINGERS)
        ax.set_title(f"{label}: contacts (phi < 3 mm) and object yaw")
        yaw_axis = ax.twinx()
        yaw_axis.plot(log.times, object_yaw(system, log.q), color="grey")
        yaw_axis.set_ylabel("yaw [rad]")
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--substeps", type=int, default=1,
                        help="plant substeps per MPC step (see crocoddyl_cqdc.sim.cqdc)")
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("results"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    report: dict[str, object] = {"steps": args.steps, "plant_kappa": PLANT_KAPPA,
                                 "plant_substeps": args.substeps}
    rotz_runs = {}
    for name, rate in (("rotz_sphere", RATE), ("rotz_cuboid", RATE),
                       ("rotz_valve", RATE), ("rotz_valve", -RATE)):
        system = cq.load_system(name)
        label = f"{name} {rate:+.2f} rad/s"
        log = run(system, YawRate(system, rate), args.steps, label, args.substeps)
        report[label] = summary(system, log)
        rotz_runs[label] = (system, log)
    free = cq.load_system("free_sphere")
    log = run(free, YawRate(free, RATE), args.steps, "free_sphere yaw rate", args.substeps)
    report["free_sphere +0.79 rad/s"] = summary(free, log) | drift(free, log)
    rotation = pin.Quaternion(free.q0[3:7]).toRotationMatrix()
    turned = pin.Quaternion(pin.exp3(np.pi / 2 * free.up) @ rotation).coeffs()
    goal = GoalPose(free, free.q0[:3], turned)
    log = run(free, goal, args.steps, "free_sphere goal", args.substeps)
    error = np.array([goal.angle_to_goal(q) for q in log.q])
    outside = np.flatnonzero(error >= 0.1)
    settled = int(outside[-1] + 1) if outside.size else 0  # within 0.1 rad from here on
    report["free_sphere goal 90 deg"] = {
        "first_within_0.1_rad_s": float(log.times[np.argmax(error < 0.1)]),
        "settled_within_0.1_rad_s": None if settled > args.steps else float(log.times[settled]),
        "max_error_second_half_rad": float(error[args.steps // 2:].max()),
        "final_error_rad": float(error[-1]),
        "solve_time_ms": summary(free, log)["solve_time_ms"],
    } | drift(free, log)
    (args.out / "rotation_runs.json").write_text(json.dumps(report, indent=2))
    plot_gaiting(rotz_runs, args.out / "finger_gaiting.png")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()

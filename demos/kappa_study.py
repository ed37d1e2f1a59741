"""The kappa study (the paper's Fig. 5): does smoothing keep the finger gaiting going?

The MPC turns ``rotz_sphere`` at 0.79 rad/s for 50 steps with the planner's
model at kappa in {10, 100, 500, 1000, 10000} (smaller: smoother contact,
force at a distance). In our C++ model one kappa serves the forward pass and
its implicit-function gradients (the paper changed the forward pass only).
Two plants:

- ``"stiff plant"``: the CQDC model at kappa = 1e4, the same world for all;
- ``"own model"``: the planner's own model is the world (the next state is
  the model's prediction), the setting of the paper's high-level study.

Per step it records the DDP cost, the object yaw, the input norms (of the
applied ``u0`` and the mean over the horizon) and the contacts, writes them
to JSON and plots them (warmer colours: more smoothing).

    PYTHONPATH=. python demos/kappa_study.py [--steps 50] [--out demos/results]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.loop import run_closed_loop
from crocoddyl_cqdc.metrics import CONTACT_THRESHOLD, contact_events, object_yaw
from crocoddyl_cqdc.planning import ContactImplicitMPC, MPCResult, YawRate, default_config
from crocoddyl_cqdc.sim import PLANT_KAPPA, CQDCPlant

KAPPAS = (10.0, 100.0, 500.0, 1000.0, 10000.0)
RATE = 0.79
PLANTS = ("stiff plant", "own model")


def study(system: cq.System, kappa: float, plant_kappa: float, steps: int) -> dict[str, Any]:
    """One closed-loop run; per-step series and a few summary figures."""
    config = default_config(system, kappa=kappa)
    mpc = ContactImplicitMPC(system, YawRate(system, RATE), config=config)
    horizon_norms: list[float] = []

    def record(_: int, result: MPCResult) -> None:
        horizon_norms.append(float(np.mean(np.linalg.norm(result.us, axis=1))))

    log = run_closed_loop(mpc, CQDCPlant(system, kappa=plant_kappa, h=config.h), steps,
                          callback=record)
    yaw = object_yaw(system, log.q)
    makes, breaks = contact_events(log.phi < CONTACT_THRESHOLD)
    half = steps // 2
    return {
        "kappa": kappa, "plant_kappa": plant_kappa,
        "cost": log.cost.tolist(), "yaw": yaw.tolist(),
        "u0_norm": np.linalg.norm(log.u, axis=1).tolist(), "u_horizon_mean_norm": horizon_norms,
        "final_yaw_rad": float(yaw[-1]),
        "rate_first_half_rad_s": float((yaw[half] - yaw[0]) / (log.times[half] - log.times[0])),
        "rate_second_half_rad_s": float((yaw[-1] - yaw[half]) / (log.times[-1] - log.times[half])),
        "contact_makes": makes.tolist(), "contact_breaks": breaks.tolist(),
    }


def plot(results: dict[str, list[dict[str, Any]]], path: Path) -> None:
    plt.switch_backend("Agg")
    fig, axes = plt.subplots(3, len(results), figsize=(6 * len(results), 9), sharex=True,
                             squeeze=False)
    colours = plt.cm.coolwarm(np.linspace(1.0, 0.0, len(KAPPAS)))  # warm: small kappa
    for column, (plant, runs) in enumerate(results.items()):
        for run, colour in zip(runs, colours, strict=True):
            label = f"kappa = {run['kappa']:g}"
            axes[0, column].semilogy(run["cost"], color=colour, label=label)
            axes[1, column].plot(run["yaw"], color=colour, label=label)
            axes[2, column].plot(run["u0_norm"], color=colour, label=label)
        axes[0, column].set_title(f"rotz_sphere, {plant}")
        axes[0, column].set_ylabel("DDP cost")
        axes[1, column].set_ylabel("object yaw [rad]")
        axes[2, column].set_ylabel("||u0|| [rad]")
        axes[2, column].set_xlabel("MPC step")
        axes[1, column].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=50)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("results"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    system = cq.load_system("rotz_sphere")
    results = {
        plant: [study(system, kappa, PLANT_KAPPA if plant == "stiff plant" else kappa, args.steps)
                for kappa in tqdm(KAPPAS, desc=plant)]
        for plant in PLANTS
    }
    (args.out / "kappa_study.json").write_text(json.dumps(
        {"system": system.name, "rate_rad_s": RATE, "steps": args.steps, "results": results},
        indent=2))
    plot(results, args.out / "kappa_study.png")
    for plant, runs in results.items():
        print(plant)
        for run in runs:
            print(f"  kappa {run['kappa']:>7g}: yaw after {args.steps} steps"
                  f" {run['final_yaw_rad']:6.2f}"
                  f" rad, rate {run['rate_first_half_rad_s']:5.2f} then"
                  f" {run['rate_second_half_rad_s']:5.2f} rad/s,"
                  f" makes per finger {run['contact_makes'][:4]}")
    print(f"written to {args.out}")


if __name__ == "__main__":
    main()

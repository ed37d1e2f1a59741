"""The kappa study (the paper's Fig. 5): does smoothing keep the finger gaiting going?

The MPC turns ``rotz_sphere`` at the paper's yaw rate for 50 steps with the planner's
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

    cqdc experiment kappa [--steps 50] [--out runs/kappa]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ..cli import options
from ..cli.checks import make_folder
from ..loop import run_closed_loop
from ..metrics import CONTACT_THRESHOLD, contact_events, object_yaw
from ..planning import ContactImplicitMPC, MPCResult, YawRate, default_config
from ..planning.references import YAW_RATE
from ..sim import PLANT_KAPPA, CQDCPlant
from ..systems import SPECS, System, load_system

KAPPAS = (10.0, 100.0, 500.0, 1000.0, 10000.0)
PLANTS = ("stiff plant", "own model")


def study(system: System, kappa: float, plant_kappa: float, steps: int) -> dict[str, Any]:
    """One closed-loop run; per-step series and a few summary figures."""
    config = default_config(system, kappa=kappa)
    mpc = ContactImplicitMPC(system, YawRate(system, YAW_RATE), config=config)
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


def _number(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.2f}"


def markdown(document: dict[str, Any]) -> str:
    """``kappa.md`` from ``kappa_study.json``: per plant and kappa, the yaw and the rates."""
    from ..systems.allegro import FINGERS

    steps, rate = document["steps"], document["rate_rad_s"]
    lines = [f"### Kappa study: {document['system']}, {steps} MPC steps of 0.1 s, "
             f"{rate:g} rad/s commanded", "", f"`cqdc experiment kappa --steps {steps}`", "",
             "Yaw at the end and mean rate over each half of the run; contact makes per "
             f"fingertip ({', '.join(FINGERS)}).", "",
             "| plant | plant kappa | model kappa | yaw [rad] | rate, first half [rad/s] "
             "| rate, second half [rad/s] | makes |", "|---|---|---|---|---|---|---|"]
    for plant, runs in document["results"].items():
        for run in runs:
            makes = run.get("contact_makes")
            cells = [plant, f"{run['plant_kappa']:g}", f"{run['kappa']:g}",
                     *(_number(run.get(key)) for key in
                       ("final_yaw_rad", "rate_first_half_rad_s", "rate_second_half_rad_s")),
                     "n/a" if makes is None else " / ".join(map(str, makes[:len(FINGERS)]))]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def kappa_study(steps: int = 50) -> dict[str, list[dict[str, Any]]]:
    """Per plant, one `study` per kappa of `KAPPAS` on rotz_sphere."""
    system = load_system("rotz_sphere")
    return {
        plant: [study(system, kappa, PLANT_KAPPA if plant == "stiff plant" else kappa, steps)
                for kappa in tqdm(KAPPAS, desc=plant)]
        for plant in PLANTS
    }


def parents() -> list[argparse.ArgumentParser]:
    """The shared options the kappa study takes (`crocoddyl_cqdc.cli.options`)."""
    return [options.out(Path("runs/kappa"), "study folder (default %(default)s)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps", type=options.positive_int, default=50,
                        help="MPC steps of 0.1 s (default 50)")


def main(args: argparse.Namespace) -> int:
    from ..viz.plots import kappa_study as kappa_plot

    make_folder(args.out)
    results = kappa_study(args.steps)
    (args.out / "kappa_study.json").write_text(json.dumps(
        {"system": "rotz_sphere", "rate_rad_s": YAW_RATE, "steps": args.steps, "results": results},
        indent=2))
    paths = [path for plant, runs in results.items()
             for path in kappa_plot(args.out, {run["kappa"]: run["yaw"] for run in runs},
                                    reference=YAW_RATE * SPECS["rotz_sphere"].mpc.h
                                    * np.arange(args.steps + 1),
                                    name=f"kappa_study_{plant.replace(' ', '_')}")]
    document = json.loads((args.out / "kappa_study.json").read_text())
    (args.out / "kappa.md").write_text(markdown(document))
    for plant, runs in results.items():
        print(plant)
        for run in runs:
            print(f"  kappa {run['kappa']:>7g}: yaw after {args.steps} steps"
                  f" {run['final_yaw_rad']:6.2f}"
                  f" rad, rate {run['rate_first_half_rad_s']:5.2f} then"
                  f" {run['rate_second_half_rad_s']:5.2f} rad/s,"
                  f" makes per finger {run['contact_makes'][:4]}")
    print(f"wrote {args.out / 'kappa_study.json'}, kappa.md, " + ", ".join(str(p) for p in paths))
    return 0

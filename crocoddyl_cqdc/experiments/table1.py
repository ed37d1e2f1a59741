"""Table I: every low-level controller on rotz_sphere in PyBullet, beside the paper's numbers.

Each cell is a mean and standard deviation over seeds (the seed draws a small
perturbation of the start posture and the tactile noise), because the
contacts in PyBullet are close to chaotic. The table is rerun with the
hinge damping and the object mass halved and doubled (`VARIANTS`). With
``--plants`` every trial runs on each of the torque plants named (MuJoCo,
Drake), and each variant's table has a row per engine and controller, with
the engine's real-time factor. Runs go through `run_trials`: in parallel,
resumable from ``OUT/trials.jsonl``, each appended as it ends. Writes
``OUT/table1.json``, ``OUT/table1.md`` and a chart per variant (and plant)
(``OUT/table1_<variant>.png``/``.pdf``).
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import options
from ..cli.checks import check_runs, make_folder
from ..control import JointPDParams
from ..loop import MPC_PERIOD
from ..metrics import agreement_figures
from ..systems import SYSTEM_NAMES
from ..sim.engines import ENGINES
from .run import RunConfig
from .designs import DESIGNS, configure
from .trials import Trial, run_trials

CONTROLLERS = ("contact", "open-loop-knots", "open-loop-setpoint", "ff-torque", "ff-pos")

PAPER = {
    "contact": {"avg_slippage": 3.26e-3, "rotation_speed_rad_s": 0.30, "avg_joint_speed_rad_s": 0.93},
    "open-loop-knots": {"avg_slippage": 8.04e-3, "rotation_speed_rad_s": 0.05,
                        "avg_joint_speed_rad_s": 0.83},
    "open-loop-setpoint": {"avg_slippage": 8.04e-3, "rotation_speed_rad_s": 0.05,
                           "avg_joint_speed_rad_s": 0.83},
    "ff-torque": {"avg_slippage": 9.47e-3, "rotation_speed_rad_s": 0.85,
                  "avg_joint_speed_rad_s": 1.17},
    "ff-pos": {"avg_slippage": 8.80e-3, "rotation_speed_rad_s": 0.85, "avg_joint_speed_rad_s": 1.18},
}
"""The paper's Table I ("Ours w/o ctrl" stands beside both open-loop variants)."""
PAPER_SYSTEM = "rotz_sphere"
"""The system of the paper's Table I: other systems' tables have no paper column."""

METRICS = ("avg_slippage", "rotation_speed_rad_s", "avg_joint_speed_rad_s")
AGREEMENT = ("rotation_agreement", "force_agreement", "planned_out_of_contact")
"""Plan against plant, per run: the median ratio of realized to planned rotation over the plans'
first intervals, the median ratio of measured to planned fingertip normal force in contact,
and the share of the planned fingertip force on fingertips out of contact."""
REALTIME = ("realtime_factor", "realtime_factor_cpu")
"""Simulated seconds per wall second of the loop, and per CPU second of the whole run (setup
and metrics included): the second does not count other processes on a shared core."""
LABELS = {"avg_slippage": "slippage (x1e-3)", "rotation_speed_rad_s": "rotation (rad/s)",
          "avg_joint_speed_rad_s": "joint speed (rad/s)",
          "rotation_agreement": "plant/plan rotation", "force_agreement": "measured/planned force",
          "planned_out_of_contact": "planned force out of contact",
          "realtime_factor": "real-time factor (wall)",
          "realtime_factor_cpu": "real-time factor (CPU)"}

HINGE_DAMPING = 0.01
"""The hinge's nominal damping [N m s/rad], the same on every torque plant
(`PyBulletSettings.hinge_damping`, `MuJoCoSettings`', `DrakeSettings`')."""
VARIANTS: dict[str, dict[str, float]] = {
    "nominal": {},
    "damping x0.5": {"hinge_damping": 0.5 * HINGE_DAMPING},
    "damping x2": {"hinge_damping": 2.0 * HINGE_DAMPING},
    "mass x0.5": {"object_mass_scale": 0.5},
    "mass x2": {"object_mass_scale": 2.0},
}


def summarize_run(metrics: dict[str, Any]) -> dict[str, Any]:
    """What a Table I record keeps of a run's metrics, its agreement figures included."""
    keep = (*METRICS, "rotation_rad", "peak_torque_nm", "rms_torque_nm", "realtime_factor",
            "simulated_s", "contact_events", "fingertip_force_n", "mpc_solve_ms")
    return {**{key: metrics[key] for key in keep if key in metrics},
            **agreement_figures(metrics)}


def run_config(system: str, controller: str, plant: str, variant: str, seed: int,
               duration: float, contacts: str = "fingertips", torque_limit: float | None = None,
               pd_prediction: str = "free", design: str = "default",
               mpc_period: float = MPC_PERIOD) -> RunConfig:
    """One run of the table: the plant's run settings with the variant's changes, under a
    plan-plant ``design`` (`experiments.designs`), replanned every ``mpc_period``."""
    base = configure(DESIGNS[design], RunConfig(
        system=system, controller=controller, plant=plant, duration=duration, seed=seed,
        contacts=contacts, pd=JointPDParams(prediction=pd_prediction), mpc_period=mpc_period))
    field = ENGINES[plant].settings
    return replace(base, **{field: replace(getattr(base, field), **VARIANTS[variant])}
                   ).with_torque_limit(torque_limit)


def trials(system: str, controllers: tuple[str, ...], seeds: int, duration: float,
           variants: tuple[str, ...], contacts: str = "fingertips",
           torque_limit: float | None = None, pd_prediction: str = "free",
           first_seed: int = 0, plants: tuple[str, ...] = ("pybullet",),
           design: str = "default", mpc_period: float = MPC_PERIOD) -> list[Trial]:
    """Every (plant, variant, controller, seed). PyBullet's trials keep the keys they had
    before there were other plants (``variant/controller/seed``): older folders resume."""
    return [Trial(key=(f"{variant}/{controller}/{seed}" if plant == "pybullet"
                       else f"{plant}/{variant}/{controller}/{seed}"),
                  config=run_config(system, controller, plant, variant, seed, duration,
                                    contacts, torque_limit, pd_prediction, design,
                                    mpc_period),
                  labels={"plant": plant, "variant": variant, "controller": controller})
            for plant in plants for variant in variants for controller in controllers
            for seed in range(first_seed, first_seed + seeds)]


def statistics(runs: list[dict[str, Any]], names: tuple[str, ...]) -> dict[str, Any]:
    """A cell of a table: how many runs and how many failed, and the mean and standard
    deviation of each metric of ``names`` over the runs that ended ok (None: none has it)."""
    ok = [r for r in runs if r["status"] == "ok"]
    cell: dict[str, Any] = {"runs": len(runs), "failed": len(runs) - len(ok)}
    for metric in names:
        values = np.array([r[metric] for r in ok if r.get(metric) is not None], dtype=float)
        cell[metric] = {"mean": float(values.mean()) if values.size else None,
                        "std": float(values.std()) if values.size else None}
    return cell


def grouped(records: list[dict[str, Any]], *labels: str) -> dict[Any, Any]:
    """The records nested by the values of ``labels``, in the order they first appear."""
    out: dict[Any, Any] = {}
    for record in records:
        level = out
        for label in labels[:-1]:
            level = level.setdefault(record[label], {})
        level.setdefault(record[labels[-1]], []).append(record)
    return out


def table(records: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """Mean and standard deviation per variant, controller and metric (ok runs only)."""
    return {variant: {controller: statistics(runs, (*METRICS, *AGREEMENT))
                      for controller, runs in controllers.items()}
            for variant, controllers in grouped(records, "variant", "controller").items()}


def realtime_cpu(record: dict[str, Any]) -> float | None:
    """Simulated seconds per CPU second of a run's process (None: it has no timing)."""
    if record.get("simulated_s") is None or not record.get("cpu_s"):
        return None
    return record["simulated_s"] / record["cpu_s"]


def engines_table(records: list[dict[str, Any]]) -> dict[str, dict[str, dict[str, Any]]]:
    """`table` with the real-time factors, per variant, plant and controller."""
    records = [{**r, "realtime_factor_cpu": realtime_cpu(r)} for r in records]
    return {variant: {plant: {controller: statistics(runs, (*METRICS, *AGREEMENT, *REALTIME))
                              for controller, runs in controllers.items()}
                      for plant, controllers in plants.items()}
            for variant, plants in grouped(records, "variant", "plant", "controller").items()}


def cell_text(value: dict[str, Any], scale: float) -> str:
    """``mean +- std`` of a metric, scaled; ``n/a`` when no run of the cell finished."""
    if value["mean"] is None:
        return "n/a"
    return f"{scale * value['mean']:.2f} +- {scale * value['std']:.2f}"


def variant_table(document: dict[str, Any], variant: str) -> str:
    """One variant of ``table1.json``'s table as markdown: ours (mean +- std), beside the
    paper's values on the paper's system."""
    paper = document["paper"] if document["system"] == PAPER_SYSTEM else None
    columns = [f"{LABELS[m]} | paper" if paper else LABELS[m] for m in METRICS]
    # Tables written before the agreement metrics have none.
    agreement = [m for m in AGREEMENT if m in next(iter(document["table"][variant].values()))]
    columns += [LABELS[m] for m in agreement]
    lines = ["| controller | runs ok | " + " | ".join(columns) + " |",
             "|---|---|" + ("---|---|" if paper else "---|") * len(METRICS)
             + "---|" * len(agreement)]
    for controller, cell in document["table"][variant].items():
        row = [controller, f"{cell['runs'] - cell['failed']}/{cell['runs']}"]
        for metric in METRICS:
            scale = 1e3 if metric == "avg_slippage" else 1.0
            row.append(cell_text(cell[metric], scale))
            if paper:
                row.append(f"{scale * paper[controller][metric]:.2f}")
        row += [cell_text(cell[metric], 1.0) for metric in agreement]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def engines_variant_table(document: dict[str, Any], variant: str) -> str:
    """One variant of a ``--plants`` document's table as markdown: a row per engine and
    controller (mean +- std), the paper's values beside them on the paper's system, the
    agreement and the real-time factors."""
    paper = document["paper"] if document["system"] == PAPER_SYSTEM else None
    columns = [f"{LABELS[m]} | paper" if paper else LABELS[m] for m in METRICS]
    columns += [LABELS[m] for m in (*AGREEMENT, *REALTIME)]
    lines = ["| engine | controller | runs ok | " + " | ".join(columns) + " |",
             "|---|---|---|" + ("---|---|" if paper else "---|") * len(METRICS)
             + "---|" * (len(AGREEMENT) + len(REALTIME))]
    for plant, controllers in document["table"][variant].items():
        for controller, cell in controllers.items():
            row = [ENGINES[plant].title, controller,
                   f"{cell['runs'] - cell['failed']}/{cell['runs']}"]
            for metric in METRICS:
                scale = 1e3 if metric == "avg_slippage" else 1.0
                row.append(cell_text(cell[metric], scale))
                if paper:
                    row.append(f"{scale * paper[controller][metric]:.2f}")
            row += [cell_text(cell[metric], 1.0) for metric in (*AGREEMENT, *REALTIME)]
            lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def _controllers(document: dict[str, Any]) -> list[str]:
    """The controllers of ``document``'s table, in their order."""
    rows = (document["table"].values() if "plants" not in document
            else (cells for plants in document["table"].values() for cells in plants.values()))
    return list(dict.fromkeys(c for cells in rows for c in cells))


def command(document: dict[str, Any]) -> str:
    """The `cqdc experiment table1` command line that regenerates ``document``."""
    table = document["table"]
    controllers = _controllers(document)
    words = ["cqdc experiment table1", f"--system {document['system']}",
             f"--seeds {document['seeds']}", f"--duration {document['duration_s']:g}"]
    if "plants" in document:
        words.append("--plants " + " ".join(document["plants"]))
    if document.get("first_seed", 0):
        words.append(f"--first-seed {document['first_seed']}")
    if list(table) != list(VARIANTS):
        words.append("--variants " + " ".join(f"'{v}'" if " " in v else v for v in table))
    if controllers != list(CONTROLLERS):
        words.append("--controllers " + " ".join(controllers))
    if document.get("pd_prediction", "free") != "free":
        words.append(f"--pd-prediction {document['pd_prediction']}")
    if document.get("torque_limit") is not None:
        words.append(f"--torque-limit {document['torque_limit']:g}")
    if document.get("contacts", "fingertips") != "fingertips":
        words.append(f"--contacts {document['contacts']}")
    if document.get("design", "default") != "default":
        words.append(f"--design {document['design']}")
    return " ".join(words)


def scale(document: dict[str, Any]) -> str:
    """The system, duration and seeds of ``document``, e.g. ``rotz_sphere, 10 s, seeds 0-9``,
    and the joint PD's prediction where it is not the default."""
    first = document.get("first_seed", 0)
    seeds = (f"seed {first}" if document["seeds"] == 1
             else f"seeds {first}-{first + document['seeds'] - 1}")
    text = f"{document['system']}, {document['duration_s']:g} s, {seeds}"
    prediction = document.get("pd_prediction", "free")
    if prediction != "free":
        text += f", joint PD prediction {prediction}"
    design = document.get("design", "default")
    return text if design == "default" else f"{text}, design {design}"


def markdown(document: dict[str, Any]) -> str:
    """``table1.md`` from ``table1.json``: the scale, its command, one table per variant."""
    paper = "; the paper's value beside each" if document["system"] == PAPER_SYSTEM else ""
    lines = [f"### Table I: {scale(document)}", "", f"`{command(document)}`", "",
             f"Mean +- standard deviation over the runs that ended ok; slippage in "
             f"1e-3 m^2/s^2{paper}.", ""]
    write = engines_variant_table if "plants" in document else variant_table
    for variant in document["table"]:
        lines += [f"#### {variant}", "", write(document, variant)]
    return "\n".join(lines)


_PLOT_KEYS = {"avg_slippage": ("slippage", 1e3), "rotation_speed_rad_s": ("rotation_speed", 1.0),
              "avg_joint_speed_rad_s": ("joint_speed", 1.0)}


def chart(controllers: dict[str, dict[str, Any]], folder: Path, name: str) -> tuple[Path, Path]:
    """One variant of the table as bars (mean +- std), the paper's values as diamonds."""
    from ..viz.plots import controller_table

    def cells(values: dict[str, Any]) -> dict[str, tuple[float, float]]:
        return {key: (scale * values[metric]["mean"], scale * values[metric]["std"])
                for metric, (key, scale) in _PLOT_KEYS.items() if values[metric]["mean"] is not None}

    paper = {controller: {key: scale * PAPER[controller][metric]
                          for metric, (key, scale) in _PLOT_KEYS.items()}
             for controller in controllers}
    return controller_table(folder, {c: cells(v) for c, v in controllers.items()}, paper=paper,
                            name=name)


def parents() -> list[argparse.ArgumentParser]:
    """The shared options Table I takes (`crocoddyl_cqdc.cli.options`)."""
    return [options.duration(), options.plants(("pybullet",)), options.contacts(),
            options.torque_limit(),
            options.pd_prediction(), options.design(), options.mpc_period(), options.workers(),
            options.ray_address(),
            options.out(Path("runs/table1"), "study folder (default %(default)s)")]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--system", default="rotz_sphere", choices=SYSTEM_NAMES, metavar="SYSTEM",
                        help="one of %(choices)s (default %(default)s, the paper's)")
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS,
                        metavar="NAME", help="the table's rows: some of %(choices)s (default all)")
    parser.add_argument("--seeds", type=options.positive_int, default=10,
                        help="seeds per cell (default 10: a 5-seed mean moves by about 0.05 rad/s "
                             "with rounding)")
    parser.add_argument("--first-seed", type=options.non_negative_int, default=0,
                        help="the first seed (default 0; seeds 100-109 are those nothing is "
                             "tuned on)")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=tuple(VARIANTS),
                        metavar="VARIANT",
                        help=f"physics variants (default all: {', '.join(VARIANTS)})")


def main(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    plants = tuple(dict.fromkeys(args.plants))
    todo = trials(args.system, tuple(args.controllers), args.seeds, args.duration,
                  tuple(args.variants), args.contacts, args.torque_limit, args.pd_prediction,
                  args.first_seed, plants, args.design, args.mpc_period)
    check_runs(trial.config for trial in todo)
    make_folder(args.out)
    with tqdm(total=len(todo), unit="run", desc="Table I") as bar:
        records = run_trials(todo, args.out, workers=args.workers, ray_address=args.ray_address,
                             summarize=summarize_run, on_record=lambda record: bar.update())
    # The trials' labels: records written before --plants have no plant.
    labels = {trial.key: trial.labels for trial in todo}
    records = [{**record, **labels[record["key"]]} for record in records]
    document: dict[str, Any] = {
        "system": args.system, "duration_s": args.duration, "seeds": args.seeds,
        "first_seed": args.first_seed, "pd_prediction": args.pd_prediction,
        "torque_limit": args.torque_limit, "contacts": args.contacts, "design": args.design,
        **({"mpc_period": args.mpc_period} if args.mpc_period != MPC_PERIOD else {}),
        "paper": PAPER}
    if plants == ("pybullet",):  # the table as it was before there were other plants
        document["table"] = table(records)
        charts = {f"table1_{variant}": cells for variant, cells in document["table"].items()}
    else:
        document.update(plants=list(plants), table=engines_table(records))
        charts = {f"table1_{variant}_{plant}": cells
                  for variant, rows in document["table"].items() for plant, cells in rows.items()}
    (args.out / "table1.json").write_text(json.dumps(document, indent=2))
    text = markdown(document)
    (args.out / "table1.md").write_text(text)
    print(text)
    for name, controllers in charts.items():
        paths = chart(controllers, args.out, name.replace(" ", "_"))
    print(f"wrote {args.out}/table1.json, table1.md, trials.jsonl and a chart per variant "
          f"(e.g. {paths[0]})")
    return 0

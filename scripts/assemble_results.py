#!/usr/bin/env python3
"""Assemble docs/results.md from result folders, so that no figure in it is typed by hand.

    python scripts/assemble_results.py RESULT_DIR... --out docs/results.md [--readme README.md]

A RESULT_DIR is either the ``--out`` folder of a `cqdc experiment` (which
writes its tables, ``table1.md``, ``kappa.md``, ``gaiting.md``,
``complex.md`` or ``robustness.md``, from its JSON) or a folder of `cqdc run`
folders, whose ``metrics.json`` files are tabled here, one row per setting
with the mean over its seeds. The prose and the full-scale commands are the
template's (``docs/results.template.md``): each ``<!-- results:KEY -->``
line in it is replaced by the tables of that section, or by a line saying
that it was not regenerated. ``--readme`` also rewrites the README's compact
Table I (between ``<!-- results:table1-compact -->`` and
``<!-- /results:table1-compact -->``) from the first Table I folder's
``table1.json``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
TEMPLATE = ROOT / "docs" / "results.template.md"

EXPERIMENT_FILES = ("table1.md", "kappa.md", "gaiting.md", "complex.md", "robustness.md")
"""The tables `cqdc experiment NAME` writes; the section of each is its stem."""
RUN_SECTIONS = {"pybullet": "runs-pybullet", "cqdc": "runs-cqdc"}
"""The section of a `cqdc run` folder, by its plant."""
SECTIONS = ("header", *(name.removesuffix(".md") for name in EXPERIMENT_FILES),
            *RUN_SECTIONS.values())
MARKER = re.compile(r"^<!-- results:([a-z0-9-]+) -->$", re.MULTILINE)
COMPACT = "table1-compact"
NOT_REGENERATED = ("*Not regenerated in this document: the command above writes these "
                   "tables into its `--out` folder.*\n")


def _number(value: float | None, scale: float = 1.0, digits: int = 2) -> str:
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def _mean(values: list[float], scale: float = 1.0, digits: int = 2) -> str:
    """``mean +- std`` (population) of the values, the value alone if one, ``n/a`` if none."""
    if not values:
        return "n/a"
    mean = sum(values) / len(values)
    if len(values) == 1:
        return _number(mean, scale, digits)
    std = (sum((v - mean) ** 2 for v in values) / len(values)) ** 0.5
    return f"{_number(mean, scale, digits)} +- {_number(std, scale, digits)}"


def _seeds(seeds: list[int]) -> str:
    """``0-3`` for a consecutive range, else the list."""
    seeds = sorted(seeds)
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ", ".join(map(str, seeds))


def run_command(config: dict[str, Any]) -> str:
    """The `cqdc run` command line of a run's ``config`` (``metrics.json``), seed left as N."""
    words = ["cqdc run", config["system"], f"--controller {config['controller']}",
             f"--plant {config['plant']}", f"--task {config['task']}",
             f"--duration {config['duration']:g}"]
    if config.get("task") == "yaw" and config.get("rate", 0.79) != 0.79:
        words.append(f"--rate {config['rate']:g}")
    from dataclasses import asdict

    from crocoddyl_cqdc.systems import scene_spec

    spec = scene_spec(config["system"])
    for option, given, base in (("--set", config.get("contact"), asdict(spec.contact)),
                                ("--mpc", config.get("mpc"), asdict(spec.mpc))):
        changed = {key: value for key, value in (given or {}).items()
                   if json.dumps(value) != json.dumps(base.get(key))}
        words += [f"{option} {key}={json.dumps(value)}" for key, value in sorted(changed.items())]
    if (config.get("pd") or {}).get("prediction", "free") != "free":
        words.append(f"--pd-prediction {config['pd']['prediction']}")
    if config.get("contacts", "fingertips") != "fingertips":
        words.append(f"--contacts {config['contacts']}")
    return " ".join(words) + " --seed N"


def runs_markdown(runs: list[dict[str, Any]], title: str) -> str:
    """A table of `cqdc run` metrics: one row per configuration but the seed, means (+- std)
    over its seeds."""
    groups: dict[str, list[dict[str, Any]]] = {}
    for metrics in runs:
        settings = {key: value for key, value in metrics["config"].items() if key != "seed"}
        groups.setdefault(json.dumps(settings, sort_keys=True), []).append(metrics)
    lines = [f"### {title}", "",
             "Mean +- standard deviation over the seeds of each command's runs that ended ok; "
             "slippage in 1e-3 m^2/s^2; the errors are the free object's, at the run's end.", "",
             "Plan against plant (each run's `agreement`): the median ratio of realized to "
             "planned rotation over the plans' first intervals, of measured to planned "
             "fingertip force in contact, and the bodies that gave the object most impulse "
             "(mean share over the seeds).", "",
             "| command | seeds | ok | rotation [rad] | rotation speed [rad/s] | slippage "
             "| orientation error [rad] | position error [mm] | plant/plan rotation "
             "| measured/planned force | most impulse |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for group in groups.values():
        ok = [m for m in group if m.get("status") == "ok"]

        def values(key: str, part: str | None = None) -> list[float]:
            found = [m.get(key) for m in ok]
            return [v if part is None else v[part] for v in found if v is not None]

        cells = [f"`{run_command(group[0]['config'])}`", _seeds([m["config"]["seed"] for m in group]),
                 f"{len(ok)}/{len(group)}", _mean(values("rotation_rad")),
                 _mean(values("rotation_speed_rad_s")), _mean(values("avg_slippage"), 1e3),
                 _mean(values("orientation_error_rad", "final")),
                 _mean(values("position_error_m", "final"), 1e3, 1),
                 *_agreement_cells(ok)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _agreement_cells(runs: list[dict[str, Any]]) -> list[str]:
    """The agreement columns of a group of runs: two means over the runs, two bodies."""
    from crocoddyl_cqdc.metrics import agreement_figures

    figures = [agreement_figures(m) for m in runs]
    shares: dict[str, float] = {}
    for m in runs:
        for body, values in ((m.get("agreement") or {}).get("bodies") or {}).items():
            shares[body] = shares.get(body, 0.0) + (values["impulse_share"] or 0.0) / len(runs)
    top = sorted(((share, body) for body, share in shares.items() if share > 0.0), reverse=True)
    return [_mean([f["rotation_agreement"] for f in figures if f["rotation_agreement"] is not None]),
            _mean([f["force_agreement"] for f in figures if f["force_agreement"] is not None]),
            ", ".join(f"{body} {100 * share:.0f}%" for share, body in top[:2]) or "n/a"]


def _run_metrics(folder: Path) -> list[dict[str, Any]]:
    """The ``metrics.json`` of a run folder, or of the run folders inside it."""
    paths = [folder / "metrics.json"] if (folder / "metrics.json").is_file() else \
        sorted(folder.glob("*/metrics.json"))
    return [json.loads(path.read_text()) for path in paths]


def collect(folders: list[Path]) -> dict[str, list[str]]:
    """Section -> its markdown blocks, in the order of the folders."""
    blocks: dict[str, list[str]] = {}
    for folder in folders:
        found = [name for name in EXPERIMENT_FILES if (folder / name).is_file()]
        for name in found:
            blocks.setdefault(name.removesuffix(".md"), []).append((folder / name).read_text())
        if found:
            continue
        runs = _run_metrics(folder)
        if not runs:
            raise SystemExit(f"assemble_results: no {', '.join(EXPERIMENT_FILES)} and no run "
                             f"folder (metrics.json) in {folder}")
        for plant, section in RUN_SECTIONS.items():
            chosen = [m for m in runs if m["config"]["plant"] == plant]
            if chosen:
                blocks.setdefault(section, []).append(runs_markdown(chosen, f"Runs of {folder.name}"))
    return blocks


def kernels(folders: list[Path]) -> list[str]:
    """The BLAS kernels recorded by the run folders found in the folders (``metrics.json``)."""
    return sorted({json.loads(path.read_text()).get("blas_kernel") or "unknown"
                   for folder in folders for path in folder.rglob("metrics.json")})


def header(folders: list[Path]) -> str:
    names = ", ".join(f"`{folder.name}`" for folder in folders)
    recorded = ", ".join(f"`{kernel}`" for kernel in kernels(folders)) or "none recorded"
    return (f"Assembled by `python scripts/assemble_results.py` from the result folders {names}. "
            f"BLAS kernel of their runs: {recorded}.\n")


def assemble(folders: list[Path], template: str) -> str:
    """The template with each ``<!-- results:KEY -->`` line replaced by its section's tables."""
    blocks = collect(folders)
    blocks["header"] = [header(folders)]
    unknown = sorted(set(MARKER.findall(template)) - set(SECTIONS))
    if unknown:
        raise SystemExit(f"assemble_results: unknown section {', '.join(unknown)} in the template; "
                         f"known: {', '.join(SECTIONS)}")
    text = MARKER.sub(lambda m: "\n".join(blocks.get(m.group(1), [NOT_REGENERATED])).rstrip("\n"),
                      template)
    return text.rstrip("\n") + "\n"


def compact_table1(folders: list[Path]) -> str | None:
    """The nominal variant of the first Table I folder's ``table1.json`` on the paper's system,
    with its scale, its command and the BLAS kernel of the folders' runs."""
    from crocoddyl_cqdc.experiments import table1

    for folder in folders:
        path = folder / "table1.json"
        document = json.loads(path.read_text()) if path.is_file() else None
        if (document and "nominal" in document["table"] and document["system"] == table1.PAPER_SYSTEM
                and document.get("pd_prediction", "free") == "free"):
            recorded = ", ".join(kernels(folders)) or "not recorded"
            return (f"`{table1.command(document)}`: {table1.scale(document)}, BLAS kernel "
                    f"{recorded}; mean +- std over the seeds, slippage in 1e-3 m^2/s^2, the "
                    "paper's value beside ours. Written by `scripts/assemble_results.py`.\n\n"
                    + table1.variant_table(document, "nominal"))
    return None


def replace_region(text: str, key: str, body: str) -> str:
    """``text`` with the lines between ``<!-- results:KEY -->`` and ``<!-- /results:KEY -->``
    replaced by ``body``."""
    pattern = re.compile(rf"(<!-- results:{key} -->\n).*?(<!-- /results:{key} -->)", re.DOTALL)
    if not pattern.search(text):
        raise SystemExit(f"assemble_results: no <!-- results:{key} --> ... "
                         f"<!-- /results:{key} --> region")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", nargs="+", type=Path, metavar="RESULT_DIR")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "results.md")
    parser.add_argument("--template", type=Path, default=TEMPLATE)
    parser.add_argument("--readme", type=Path, default=None,
                        help="also rewrite this README's compact Table I")
    args = parser.parse_args(argv)
    for folder in args.folders:
        if not folder.is_dir():
            parser.error(f"not a folder: {folder}")
    args.out.write_text(assemble(args.folders, args.template.read_text()))
    print(f"wrote {args.out}")
    if args.readme is not None:
        table = compact_table1(args.folders)
        if table is None:
            print("no table1.json with the nominal variant: the README is unchanged", file=sys.stderr)
            return 1
        args.readme.write_text(replace_region(args.readme.read_text(), COMPACT, table))
        print(f"wrote {args.readme}'s Table I")
    return 0


if __name__ == "__main__":
    sys.exit(main())

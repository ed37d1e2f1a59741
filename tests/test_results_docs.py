"""The results' markdown: each experiment's table writer on small synthetic data, the assembly
of docs/results.md from result folders, the README's length and the docs' relative links."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from conftest import load_script

from crocoddyl_cqdc.experiments import complex as cx
from crocoddyl_cqdc.experiments import gaiting, kappa, table1
from crocoddyl_cqdc.experiments import robustness as rb

ROOT = Path(__file__).resolve().parents[1]


def _rows(text: str) -> list[list[str]]:
    """The cells of every table row of a markdown text (separator rows left out)."""
    return [[cell.strip() for cell in line.strip().strip("|").split("|")]
            for line in text.splitlines()
            if line.startswith("|") and not set(line) <= set("|-")]


# ------------------------------------------------------------------ the experiments' tables
def _table1_document() -> dict:
    def cell(runs, failed, slippage, rotation, joints):
        return {"runs": runs, "failed": failed, "avg_slippage": slippage,
                "rotation_speed_rad_s": rotation, "avg_joint_speed_rad_s": joints}

    none = {"mean": None, "std": None}
    return {"system": "rotz_sphere", "duration_s": 4.0, "seeds": 2, "pd_prediction": "free",
            "torque_limit": None, "contacts": "fingertips", "paper": table1.PAPER,
            "table": {"nominal": {
                "contact": cell(2, 0, {"mean": 1.234e-4, "std": 2.6e-5},
                                {"mean": 0.3051, "std": 0.0449}, {"mean": 0.18, "std": 0.01}),
                "ff-pos": cell(2, 2, none, none, none)}}}


def test_table1_markdown_has_the_columns_the_numbers_and_missing_cells():
    text = table1.markdown(_table1_document())
    assert "### Table I: rotz_sphere, 4 s, seeds 0-1" in text
    assert ("`cqdc experiment table1 --system rotz_sphere --seeds 2 --duration 4 "
            "--variants nominal --controllers contact ff-pos`") in text
    header, contact, ff_pos = _rows(text)
    assert header == ["controller", "runs ok", "slippage (x1e-3)", "paper", "rotation (rad/s)",
                      "paper", "joint speed (rad/s)", "paper"]
    assert contact == ["contact", "2/2", "0.12 +- 0.03", "3.26", "0.31 +- 0.04", "0.30",
                       "0.18 +- 0.01", "0.93"]
    assert ff_pos == ["ff-pos", "0/2", "n/a", "8.80", "n/a", "0.85", "n/a", "1.18"]


def test_table1_markdown_has_no_paper_column_on_another_system():
    text = table1.markdown({**_table1_document(), "system": "rotz_cuboid"})
    assert "paper" not in text
    header, contact, _ = _rows(text)
    assert header == ["controller", "runs ok", "slippage (x1e-3)", "rotation (rad/s)",
                      "joint speed (rad/s)"]
    assert contact == ["contact", "2/2", "0.12 +- 0.03", "0.31 +- 0.04", "0.18 +- 0.01"]


def test_kappa_markdown_has_a_row_per_plant_and_kappa():
    run = {"kappa": 100.0, "plant_kappa": 1e4, "final_yaw_rad": 2.854, "rate_first_half_rad_s": 0.61,
           "rate_second_half_rad_s": None, "contact_makes": [1, 2, 0, 3]}
    document = {"system": "rotz_sphere", "rate_rad_s": 0.79, "steps": 20,
                "results": {"stiff plant": [run], "own model": [{**run, "plant_kappa": 100.0}]}}
    text = kappa.markdown(document)
    assert "`cqdc experiment kappa --steps 20`" in text
    header, stiff, own = _rows(text)
    assert header[:4] == ["plant", "plant kappa", "model kappa", "yaw [rad]"]
    assert stiff == ["stiff plant", "10000", "100", "2.85", "0.61", "n/a", "1 / 2 / 0 / 3"]
    assert own[:2] == ["own model", "100"]


def test_gaiting_markdown_has_the_rotation_and_the_events_per_finger():
    config = {"controller": "contact", "duration": 10.0, "seed": 1}
    report = {"rotz_sphere": {"status": "ok", "rotation_speed_rad_s": 0.2449, "avg_slippage": 4.1e-5,
                              "contact_events": {"index": {"makes": 3, "breaks": 2},
                                                 "middle": {"makes": 1, "breaks": 1}},
                              "config": config},
              "rotz_cuboid": {"status": "diverged", "rotation_speed_rad_s": None, "config": config}}
    text = gaiting.markdown(report)
    assert "seed 1" in text and "--systems rotz_sphere rotz_cuboid" in text
    header, sphere, cuboid, agreement_header, *agreement = _rows(text)
    assert agreement_header[1] == "plant/plan rotation" and len(agreement) == 2
    assert agreement[0][1:4] == ["n/a", "n/a", "n/a"]  # no agreement recorded in this report
    assert header == ["system", "status", "rotation [rad/s]", "slippage", "index", "middle", "ring",
                      "thumb"]
    assert sphere == ["rotz_sphere", "ok", "0.24", "0.04", "3/2", "1/1", "n/a", "n/a"]
    assert cuboid == ["rotz_cuboid", "diverged", "n/a", "n/a", "n/a", "n/a", "n/a", "n/a"]


def test_complex_markdown_has_a_table_per_task():
    valve = {"status": "ok", "turns": 1.126, "rotation_speed_rad_s": 0.354, "avg_slippage": 1.2e-3,
             "contact_events": {f: {"makes": 2, "breaks": 1} for f in ("index", "middle", "ring", "thumb")},
             "hinge_torque_nm": {"planned": {"net": 0.0123, "squeeze": 0.5, "net_share": 0.02}}}
    sphere = {"status": "ok", "orientation_error_rad": {"mean": 0.5, "final": 0.12, "max": 1.57},
              "orientation_error_window_rad": {"before_object_1s": 0.9, "before_ring_1s": None,
                                               "last_1s": 0.13},
              "position_error_m": {"mean": 0.01, "final": 0.0224, "max": 0.03}}
    report = {"seed": 0, "valve_duration_s": 20.0, "sphere_duration_s": 15.0,
              "disturbances": [{"target": "object", "start": 2.0, "end": 2.5}],
              "tasks": {"valve": {"contact": valve}, "sphere": {"contact": sphere}}}
    text = cx.markdown(report)
    assert ("`cqdc experiment complex --tasks valve sphere --controllers contact --valve-duration 20 "
            "--sphere-duration 15 --seed 0`") in text
    assert "pushes: object 2-2.5 s" in text
    valve_header, valve_row, sphere_header, sphere_row, agreement_header, *agreement = _rows(text)
    assert [row[0] for row in agreement] == ["valve/contact", "sphere/contact"]
    assert valve_header[:5] == ["controller", "status", "turns", "rate [rad/s]", "slippage"]
    assert valve_row == ["contact", "ok", "1.13", "0.35", "1.20", "2/1, 2/1, 2/1, 2/1",
                         "0.0123 / 0.5000", "n/a"]
    assert sphere_header[2] == "orientation error, mean / final / max [rad]"
    assert sphere_row == ["contact", "ok", "0.50 / 0.12 / 1.57", "0.90", "n/a", "0.13", "22.4"]


def _trial(controller, level, index, rotation, position):
    return {"key": rb.trial_key(controller, level, index), "controller": controller, "level": level,
            "trial": index, "seed": index, "status": "ok", "simulated_s": 0.2, "mpc_steps": 4,
            "orientation_error_rad": {"mean": rotation, "final": rotation, "max": rotation},
            "position_error_m": {"mean": position, "final": position, "max": position}}


@pytest.mark.filterwarnings("ignore:Mean of empty slice", "ignore:Degrees of freedom")
def test_robustness_markdown_from_the_summary_and_written_beside_it(tmp_path):
    records = [_trial("contact", 0.1, 0, 0.2, 0.001), _trial("contact", 0.1, 1, 0.4, 0.005),
               _trial("open-loop", 0.1, 0, 1.0, 0.05), _trial("open-loop", 0.1, 1, 1.2, 0.07),
               _trial("contact", 0.5, 0, 0.6, 0.002)]
    with (tmp_path / "trials.jsonl").open("w") as file:
        file.writelines(json.dumps(r) + "\n" for r in records)
    study = {"system": "free_sphere", "task": "goal", "steps": 4, "seed": 0, "perturbation": "both",
             "noise_unit": rb.NOISE_UNIT, "noise_target": rb.NOISE_TARGET,
             "drop_distance": rb.DROP_DISTANCE, "rate": 0.79, "goal_angle": 1.5707963267948966}
    summary = rb.write_summary(tmp_path, study)
    text = (tmp_path / rb.MARKDOWN_FILE).read_text()
    assert text == rb.markdown(summary)
    assert "goal task, 4 MPC steps (0.2 s), up to 2 trials a level (seeds 0-1)" in text
    assert ("`cqdc experiment robustness --task goal --levels 0.1 0.5 --trials 2 --steps 4 "
            "--controllers contact open-loop`") in text
    header, low, high = _rows(text)
    assert header == ["level [rad]", "contact: rotation error [rad]", "position error [mm]",
                      "dropped", "plant/plan rotation", "open-loop: rotation error [rad]",
                      "position error [mm]", "dropped", "plant/plan rotation"]
    assert low == ["0.1", "0.30 +- 0.10", "3 +- 2", "0/2", "n/a", "1.10 +- 0.10", "60 +- 10", "2/2",
                   "n/a"]
    assert high == ["0.5", "0.60 +- 0.00", "2 +- 0", "0/1", "n/a", "n/a", "n/a", "n/a", "n/a"]


# ------------------------------------------------------------------ docs/results.md
def _assembler():
    return load_script("assemble_results")


def _run_folder(folder: Path, seed: int, plant: str = "pybullet", final: float = 0.3) -> None:
    folder.mkdir(parents=True)
    config = {"system": "free_sphere", "controller": "contact", "plant": plant, "duration": 10.0,
              "seed": seed, "task": "goal", "rate": 0.79, "controller_params": {}, "mpc": {},
              "pd": {"prediction": "free"}, "contacts": "fingertips"}
    metrics = {"config": config, "status": "ok", "blas_kernel": "Haswell", "rotation_rad": 1.5,
               "orientation_error_rad": {"mean": 0.6, "final": final, "max": 1.6},
               "position_error_m": {"mean": 0.01, "final": 0.02, "max": 0.03}}
    (folder / "metrics.json").write_text(json.dumps(metrics))


def test_assemble_builds_the_document_from_two_result_folders(tmp_path):
    assemble = _assembler()
    experiment = tmp_path / "table1"
    experiment.mkdir()
    (experiment / "table1.json").write_text(json.dumps(_table1_document()))
    (experiment / "table1.md").write_text(table1.markdown(_table1_document()))
    runs = tmp_path / "free-sphere"
    _run_folder(runs / "goal-0", 0, final=0.2)
    _run_folder(runs / "goal-1", 1, final=0.4)
    template = ("# Results\n\n<!-- results:header -->\n\n## Table I\n\n<!-- results:table1 -->\n\n"
                "## Runs\n\n<!-- results:runs-pybullet -->\n\n## Kappa\n\n<!-- results:kappa -->\n")
    (tmp_path / "template.md").write_text(template)
    readme = tmp_path / "README.md"
    readme.write_text("# x\n<!-- results:table1-compact -->\nold\n<!-- /results:table1-compact -->\nend\n")
    out = tmp_path / "results.md"
    assert assemble.main([str(experiment), str(runs), "--out", str(out), "--template",
                          str(tmp_path / "template.md"), "--readme", str(readme)]) == 0
    text = out.read_text()
    assert "<!-- results:" not in text
    assert "`table1`, `free-sphere`" in text and "`Haswell`" in text
    assert table1.markdown(_table1_document()).strip() in text
    runs_row = next(row for row in _rows(text) if row[0].startswith("`cqdc run free_sphere"))
    assert runs_row[0] == ("`cqdc run free_sphere --controller contact --plant pybullet --task goal "
                           "--duration 10 --seed N`")
    assert runs_row[1:3] == ["0, 1", "2/2"] and runs_row[6] == "0.30 +- 0.10"
    assert text.split("## Kappa")[1].strip() == assemble.NOT_REGENERATED.strip()
    readme_text = readme.read_text()
    assert "old" not in readme_text and readme_text.endswith("<!-- /results:table1-compact -->\nend\n")
    assert table1.variant_table(_table1_document(), "nominal") in readme_text


def test_assemble_refuses_an_unknown_section_and_an_empty_folder(tmp_path):
    assemble = _assembler()
    _run_folder(tmp_path / "runs" / "a", 0)
    with pytest.raises(SystemExit, match="unknown section"):
        assemble.assemble([tmp_path / "runs"], "<!-- results:fig9 -->\n")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="no table1.md"):
        assemble.assemble([tmp_path / "empty"], "<!-- results:table1 -->\n")


def test_the_template_names_only_known_sections():
    assemble = _assembler()
    keys = set(assemble.MARKER.findall(assemble.TEMPLATE.read_text()))
    assert keys == set(assemble.SECTIONS)


def test_results_md_is_assembled_from_the_template():
    template = (ROOT / "docs" / "results.template.md").read_text()
    results = (ROOT / "docs" / "results.md").read_text()
    assert "<!-- results:" not in results
    headings = [line for line in template.splitlines() if line.startswith("## ")]
    assert headings == [line for line in results.splitlines() if line.startswith("## ")]


# ------------------------------------------------------------------ README and links
def test_readme_stays_short():
    assert len((ROOT / "README.md").read_text().splitlines()) <= 260


LINK = re.compile(r"\]\(([^)\s]+)\)")


def _anchors(text: str) -> set[str]:
    """GitHub's anchors of a markdown text's headings."""
    return {re.sub(r"[^a-z0-9 _-]", "", line.lstrip("#").strip().lower()).replace(" ", "-")
            for line in text.splitlines() if line.startswith("#")}


@pytest.mark.parametrize("path", [ROOT / "README.md", ROOT / "CHANGELOG.md",
                                  *sorted((ROOT / "docs").glob("*.md"))],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_point_to_existing_files(path):
    for target in LINK.findall(path.read_text()):
        if re.match(r"[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        linked = path.parent / file if file else path
        assert linked.exists(), f"{path.name}: {target}"
        if anchor and linked.suffix == ".md":
            assert anchor in _anchors(linked.read_text()), f"{path.name}: {target}"

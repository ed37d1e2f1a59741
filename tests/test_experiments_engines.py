"""The engines side by side: `cqdc experiment table1 --plants` and `cqdc experiment engines`
(a row per engine and controller), their trials, tables and one-line errors."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from crocoddyl_cqdc.cli.command import main
from crocoddyl_cqdc.control import JointPDParams
from crocoddyl_cqdc.experiments import engines, table1
from crocoddyl_cqdc.experiments.run import RUN_BULLET, RUN_MUJOCO, RunConfig
from crocoddyl_cqdc.experiments.trials import fingerprint, read_records
from crocoddyl_cqdc.sim import engines as sim_engines

pytest.importorskip("mujoco")


def _rows(text: str) -> list[list[str]]:
    """The cells of every table row of a markdown text (header included, separators not)."""
    return [[cell.strip() for cell in line.strip().strip("|").split("|")]
            for line in text.splitlines()
            if line.startswith("|") and not set(line) <= set("|-")]


def test_pybullet_trials_keep_their_keys_and_configurations():
    """A study folder written before --plants resumes: same keys, same fingerprints."""
    new = table1.trials("rotz_sphere", ("contact",), 2, 3.0, ("nominal", "mass x2"),
                        first_seed=100)
    old = {f"{v}/contact/{seed}": RunConfig(system="rotz_sphere", controller="contact",
                                            duration=3.0, seed=seed,
                                            bullet=replace(RUN_BULLET, **table1.VARIANTS[v]),
                                            contacts="fingertips", pd=JointPDParams())
           for v in ("nominal", "mass x2") for seed in (100, 101)}
    assert {t.key: fingerprint(t.config) for t in new} == \
        {key: fingerprint(config) for key, config in old.items()}


def test_a_variant_changes_the_settings_of_the_trials_own_plant():
    trial, = table1.trials("rotz_sphere", ("contact",), 1, 3.0, ("mass x2",), plants=("mujoco",))
    assert trial.key == "mujoco/mass x2/contact/0"
    assert trial.labels == {"plant": "mujoco", "variant": "mass x2", "controller": "contact"}
    assert trial.config.plant == "mujoco"
    assert trial.config.mujoco == replace(RUN_MUJOCO, object_mass_scale=2.0)
    assert trial.config.bullet == RUN_BULLET


def _record(plant: str, controller: str, status: str = "ok", rotation: float = 0.3,
            cpu_s: float = 4.0) -> dict:
    return {"plant": plant, "variant": "nominal", "controller": controller, "status": status,
            "avg_slippage": 1e-4, "rotation_speed_rad_s": rotation,
            "avg_joint_speed_rad_s": 0.2, "rotation_agreement": 0.5, "force_agreement": None,
            "planned_out_of_contact": 0.4, "realtime_factor": 2.0, "simulated_s": 10.0,
            "cpu_s": cpu_s}


def test_the_engines_table_has_a_row_per_engine_and_controller_with_its_speed():
    records = [_record("pybullet", "contact", rotation=0.2, cpu_s=2.0),
               _record("pybullet", "contact", rotation=0.4, cpu_s=8.0),
               _record("drake", "contact", cpu_s=20.0),
               _record("drake", "ff-pos", status="error")]
    document = {"system": "rotz_sphere", "duration_s": 10.0, "seeds": 2, "first_seed": 100,
                "plants": ["pybullet", "drake"], "paper": table1.PAPER,
                "table": table1.engines_table(records)}
    text = table1.markdown(document)
    assert ("`cqdc experiment table1 --system rotz_sphere --seeds 2 --duration 10 --plants "
            "pybullet drake --first-seed 100 --variants nominal --controllers contact ff-pos`"
            ) in text
    header, pybullet, drake, drake_ff = _rows(text)
    assert header[:5] == ["engine", "controller", "runs ok", "slippage (x1e-3)", "paper"]
    assert header[-2:] == ["real-time factor (wall)", "real-time factor (CPU)"]
    # the CPU real-time factor is each run's simulated over CPU seconds: 5 and 1.25
    assert pybullet == ["PyBullet", "contact", "2/2", "0.10 +- 0.00", "3.26", "0.30 +- 0.10",
                        "0.30", "0.20 +- 0.00", "0.93", "0.50 +- 0.00", "n/a", "0.40 +- 0.00",
                        "2.00 +- 0.00", "3.12 +- 1.88"]
    assert drake[:3] == ["Drake", "contact", "1/1"] and drake[-1] == "0.50 +- 0.00"
    assert drake_ff[:5] == ["Drake", "ff-pos", "0/1", "n/a", "8.80"]


@pytest.mark.parametrize("command", [
    ["experiment", "table1", "--plants", "pybullet", "drake", "--seeds", "1"],
    ["experiment", "engines", "--plants", "mujoco", "drake", "--seeds", "1"],
])
def test_a_missing_engine_is_one_line_before_anything_is_written(monkeypatch, tmp_path, capsys,
                                                                 command):
    real = sim_engines.importlib.util.find_spec
    monkeypatch.setattr(sim_engines.importlib.util, "find_spec",
                        lambda name, *a: None if name == "pydrake" else real(name, *a))
    out = tmp_path / "study"
    assert main([*command, "--out", str(out)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        'cqdc: error: the drake plant needs Drake, an optional extra: pip install ".[drake]"']
    assert not out.exists()


def test_table1_on_two_plants_writes_both_rows_and_pybullet_alone_the_table_it_had(tmp_path,
                                                                                   capsys):
    short = ["--variants", "nominal", "--controllers", "contact", "--seeds", "1",
             "--duration", "0.5", "--workers", "1"]
    both, alone = tmp_path / "both", tmp_path / "alone"
    assert main(["experiment", "table1", "--plants", "pybullet", "mujoco", *short,
                 "--out", str(both)]) == 0
    assert sorted(r["key"] for r in read_records(both)) == ["mujoco/nominal/contact/0",
                                                            "nominal/contact/0"]
    document = json.loads((both / "table1.json").read_text())
    assert document["plants"] == ["pybullet", "mujoco"]
    cells = document["table"]["nominal"]
    assert {plant: cells[plant]["contact"]["runs"] for plant in cells} == {"pybullet": 1,
                                                                          "mujoco": 1}
    assert cells["mujoco"]["contact"]["realtime_factor_cpu"]["mean"] > 0.0
    rows = _rows((both / "table1.md").read_text())
    assert [row[:3] for row in rows[1:]] == [["PyBullet", "contact", "1/1"],
                                             ["MuJoCo", "contact", "1/1"]]
    # The default (PyBullet only) is the table as it was: no engine column, no "plants".
    assert main(["experiment", "table1", *short, "--out", str(alone)]) == 0
    document = json.loads((alone / "table1.json").read_text())
    assert "plants" not in document and list(document["table"]["nominal"]) == ["contact"]
    assert _rows((alone / "table1.md").read_text())[0][:2] == ["controller", "runs ok"]
    capsys.readouterr()


def test_engines_writes_a_table_per_task_with_a_row_per_engine(tmp_path, capsys):
    out = tmp_path / "engines"
    assert main(["experiment", "engines", "--plants", "pybullet", "mujoco", "--tasks", "yaw",
                 "goal", "--controllers", "contact", "--seeds", "1", "--duration", "0.5",
                 "--workers", "1", "--out", str(out)]) == 0
    assert len(read_records(out)) == 4
    text = (out / "engines.md").read_text()
    assert "`cqdc experiment engines --plants pybullet mujoco --tasks yaw goal --controllers " \
           "contact --seeds 1 --first-seed 0 --duration 0.5`" in text
    yaw, goal = text.split("#### goal")
    yaw_rows, goal_rows = _rows(yaw), _rows(goal)
    assert yaw_rows[0][3] == "yaw rate (rad/s)"
    assert goal_rows[0][3:5] == ["orientation error, final (deg)",
                                 "goal reached (10 deg, 3 cm, 1 s)"]
    for rows in (yaw_rows, goal_rows):
        assert [row[:3] for row in rows[1:]] == [["PyBullet", "contact", "1/1"],
                                                 ["MuJoCo", "contact", "1/1"]]
        assert all(cell != "n/a" for cell in rows[1][3:6])
    document = json.loads((out / "engines.json").read_text())
    # the goal (90 degrees) is far after half a second; the yaw task's sphere starts on target
    assert document["table"]["goal"]["pybullet"]["contact"]["final_orientation_error_deg"][
        "mean"] > 45.0
    capsys.readouterr()


def test_engines_summary_reads_the_tasks_figures():
    metrics = {"rotation_speed_rad_s": 0.3, "position_error_m": {"final": 0.01, "max": 0.02},
               "orientation_error_rad": {"final": 3.141592653589793 / 2},
               "goal_reached": {"success": True, "time_s": 3.0}, "realtime_factor": 2.0,
               "simulated_s": 10.0}
    summary = engines.summarize_run(metrics)
    assert summary["final_distance_cm"] == pytest.approx(1.0)
    assert summary["max_distance_cm"] == pytest.approx(2.0)
    assert summary["final_orientation_error_deg"] == pytest.approx(90.0)
    assert summary["goal_reached"] == 1.0 and summary["rotation_agreement"] is None

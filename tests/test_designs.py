"""The issue-29 designs' runner: changes over a design recorded, interrupted runs resumed."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from crocoddyl_cqdc.experiments import designs
from crocoddyl_cqdc.experiments.run import RunConfig


def test_compare_sets_mpc_and_plant_fields_over_the_design_and_resumes(tmp_path: Path,
                                                                       monkeypatch) -> None:
    """``compare(..., mpc=...)`` runs the design with those `MPCConfig` fields over its own,
    records them as ``mpc_changes``, and skips a run already written with the same changes
    (other changes, or another replanning period, are other runs); ``plant=...`` sets the
    torque plant's settings and records them as ``plant_changes``."""
    ran = []

    def fake_execute(config: RunConfig) -> dict:
        ran.append(config)
        return {"status": "ok", "rotation_rad": 0.5}

    monkeypatch.setattr(designs, "execute", fake_execute)
    out = tmp_path / "runs.jsonl"
    config = RunConfig(system="free_sphere", task="yaw", duration=1.0, seed=3)
    designs.compare(["sharp_coulomb"], [config], out, {"force_weight": 0.01})
    (run,) = ran
    mpc = run.mpc_config()
    assert mpc.force_weight == 0.01 and mpc.kappa == 1e4 and mpc.coulomb_iterations == 3
    (line,) = out.read_text().splitlines()
    entry = json.loads(line)
    assert entry["mpc_changes"] == {"force_weight": 0.01} and entry["rotation"] == 0.5
    designs.compare(["sharp_coulomb"], [config], out, {"force_weight": 0.01})
    assert len(ran) == 1 and len(out.read_text().splitlines()) == 1
    designs.compare(["sharp_coulomb"], [config], out, {"force_weight": 0.1})
    designs.compare(["sharp_coulomb"], [replace(config, mpc_period=0.02)], out,
                    {"force_weight": 0.01})
    assert len(ran) == 3 and ran[1].mpc_config().force_weight == 0.1
    assert json.loads(out.read_text().splitlines()[2])["mpc_period"] == 0.02
    del ran[1:]
    designs.compare(["default"], [config], tmp_path / "plain.jsonl")
    assert ran[-1].mpc_config().force_weight == 0.0
    assert "mpc_changes" not in json.loads((tmp_path / "plain.jsonl").read_text())
    designs.compare(["default"], [config], tmp_path / "damped.jsonl",
                    plant={"free_object_damping": 100.0})
    assert ran[-1].bullet.free_object_damping == 100.0
    entry = json.loads((tmp_path / "damped.jsonl").read_text())
    assert entry["plant_changes"] == {"free_object_damping": 100.0}


def test_summarize_designs_means_the_runs_that_ended_ok(tmp_path: Path, capsys) -> None:
    """One row per system, task, design, changes and seed group; the means over the runs
    that ended ok, the yaw floor counted on them, only the columns asked for."""
    from conftest import load_script

    summarize = load_script("summarize_designs")
    runs = [{"system": "free_sphere", "task": "yaw", "design": "default", "seed": seed,
             "status": status, "rotation": rotation, "position_error_m": distance}
            for seed, status, rotation, distance in ((0, "ok", 5.0, 0.02), (1, "ok", 3.0, 0.01),
                                                     (2, "lost", 9.0, 0.2), (100, "ok", 4.8, 0.05))]
    out = tmp_path / "runs.jsonl"
    out.write_text("".join(json.dumps(r) + "\n" for r in runs))
    summarize.main([str(out)], ("rotation", "position_error_m"))
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].endswith("| 270deg_3cm | rotation | position_error_m |")
    assert lines[2] == "| free_sphere | yaw | default | - | 0-99 | 2/3 | 1 | 4 | 0.015 |"
    assert lines[3] == "| free_sphere | yaw | default | - | 100- | 1/1 | 0 | 4.8 | 0.05 |"

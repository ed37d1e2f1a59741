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

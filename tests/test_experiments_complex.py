"""`cqdc experiment complex` (Fig. 8): a short run of both tasks writes its metrics and plots."""

import argparse
import json

import pytest

pytest.importorskip("crocoddyl_cqdc.sim.bullet")

from crocoddyl_cqdc.experiments import complex as cx  # noqa: E402


def test_disturbances_hit_the_object_then_the_ring_finger():
    full = cx.disturbances(15.0)
    assert [(d.target, d.start, d.end) for d in full] == [("object", 2.0, 2.5), ("ring", 10.0, 10.5)]
    assert full[0].torque is not None
    assert [d.target for d in cx.disturbances(5.0)] == ["object"]


def test_short_run_writes_metrics_and_plots(tmp_path):
    parser = argparse.ArgumentParser()
    cx.add_arguments(parser)
    args = parser.parse_args(["--controllers", "contact", "--valve-duration", "0.2",
                              "--sphere-duration", "0.2", "--workers", "1", "--out", str(tmp_path)])
    assert cx.main(args) == 0
    report = json.loads((tmp_path / "complex.json").read_text())
    valve, sphere = report["tasks"]["valve"]["contact"], report["tasks"]["sphere"]["contact"]
    assert valve["status"] == "ok" and "turns" in valve
    assert sphere["status"] == "ok" and "orientation_error_rad" in sphere
    for task in ("valve", "sphere"):
        assert (tmp_path / task / "contact" / "metrics.json").is_file()
    assert (tmp_path / "tracking_contact.png").is_file() and (tmp_path / "valve_contact.png").is_file()

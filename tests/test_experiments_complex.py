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
    parser = argparse.ArgumentParser(parents=cx.parents())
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


def test_contact_paper_runs_the_valve_without_its_defaults():
    """``contact-paper`` is the contact controller with the paper's q_d on the valve only."""
    from crocoddyl_cqdc.control import ContactControllerParams, make_controller
    from crocoddyl_cqdc.systems import load_system

    todo = cx.configs(("valve", "sphere"), ("contact", "contact-paper"), 20.0, 15.0)
    assert set(todo) == {("valve", "contact"), ("valve", "contact-paper"), ("sphere", "contact")}
    paper = todo["valve", "contact-paper"]
    assert paper.controller == "contact"
    valve = load_system("rotz_valve")
    assert make_controller("contact", valve, paper.contact).params == ContactControllerParams()
    assert make_controller("contact", valve, todo["valve", "contact"].contact).params.qd_anchor


def test_hinge_torques_are_lever_times_force_and_a_squeeze_has_no_net():
    import numpy as np

    from crocoddyl_cqdc.control.contact_frames import ContactFrameComputer
    from crocoddyl_cqdc.systems import load_system
    from crocoddyl_cqdc.systems.scenes import SPECS

    system = load_system("rotz_valve")
    q = system.q0.copy()
    frames = ContactFrameComputer(system).compute(q)
    centre, axis = np.array(SPECS["rotz_valve"].position), np.array([1.0, 0.0, 0.0])  # RotZ: up = +x
    rng = np.random.default_rng(0)
    forces = rng.normal(size=(1, 4, 3))
    lever = frames.p_object - centre
    expected = np.cross(lever, forces[0]) @ axis
    torques = cx.hinge_torques(system, q[None], forces)
    np.testing.assert_allclose(torques[0], expected, atol=1e-12)
    assert np.abs(expected).min() > 1e-4  # every fingertip has a lever on the valve
    # Index and ring push with equal and opposite torques: all squeeze, no net.
    pair = np.zeros((1, 4, 3))
    pair[0, 0] = forces[0, 0]
    pair[0, 2] = forces[0, 2] * (-expected[0] / expected[2])
    balance = cx.torque_balance(cx.hinge_torques(system, q[None], pair))
    assert abs(balance["net"]) < 1e-12 and balance["squeeze"] == pytest.approx(2 * abs(expected[0]))
    assert balance["net_share"] == pytest.approx(0.0, abs=1e-9)

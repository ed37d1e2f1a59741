"""Plan against plant: the agreement metrics read 1 where the plant is the plan's own model,
and they see what the rigid PyBullet hand does differently."""

from __future__ import annotations

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc import metrics
from crocoddyl_cqdc.experiments import RunConfig, execute
from crocoddyl_cqdc.loop import run_loop
from crocoddyl_cqdc.recording import SeriesWriter
from crocoddyl_cqdc.sim import CQDCPlant
from crocoddyl_cqdc.systems.allegro import BODIES, FINGERS


class HalfHeartedPlant(CQDCPlant):
    """The model, taking half of every commanded displacement."""

    def step(self, command: np.ndarray):
        return super().step(0.5 * np.asarray(command))


def loop_on_the_model(name: str, plant_type: type = CQDCPlant, steps: int = 15
                      ) -> tuple[cq.System, cq.ContactImplicitMPC, CQDCPlant, SeriesWriter]:
    system = cq.load_system(name)
    mpc = cq.ContactImplicitMPC(system, cq.YawRate(system, 0.79))
    plant = plant_type(system, kappa=mpc.config.kappa)
    recorder = SeriesWriter(None)
    run_loop(mpc, plant, steps * plant.dt, recorder=recorder)
    return system, mpc, plant, recorder


def agreement_on_the_model(name: str, plant_type: type = CQDCPlant, steps: int = 15) -> dict:
    system, mpc, plant, recorder = loop_on_the_model(name, plant_type, steps)
    return metrics.motion_agreement(system, recorder.series.chunks(100),
                                    recorder.plans.chunks(100), mpc.config.h, plant.dt)


@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere"])
def test_motion_agreement_is_one_on_the_plans_own_model(name: str) -> None:
    """The plant is the planner's model at its kappa: each plan's first step is what happens."""
    motion = agreement_on_the_model(name)
    ratio = motion["rotation_ratio"]
    assert ratio["samples"] >= 10
    assert ratio["q25"] == pytest.approx(1.0, abs=1e-6) and ratio["q75"] == pytest.approx(1.0, abs=1e-6)
    assert motion["rotation_angle_rad"]["q75"] < 1e-4
    if name == "free_sphere" and motion["position_ratio"]["samples"]:
        assert motion["position_ratio"]["median"] == pytest.approx(1.0, abs=1e-6)


def test_motion_agreement_sees_a_plant_that_does_less() -> None:
    """A plant that moves the fingers half as far turns the sphere less than planned."""
    ratio = agreement_on_the_model("rotz_sphere", HalfHeartedPlant)["rotation_ratio"]
    assert ratio["median"] < 0.8


@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere"])
def test_moment_agreement_is_one_on_the_plans_own_model(name: str) -> None:
    """On the planner's model each plan's first step is the plant's step: every fingertip
    gives the object the moment the plan has it give, so the two agree fully; the other
    bodies have no pair in the model and none on this plant."""
    system, _, _, recorder = loop_on_the_model(name)
    moments = metrics.moment_agreement(system, recorder.series.chunks(100),
                                       recorder.plans.chunks(100))
    tips = [f"{finger} tip" for finger in FINGERS]
    assert moments["body_cosine"] == pytest.approx(1.0, abs=1e-9)
    assert moments["net_ratio"] == pytest.approx(1.0, abs=1e-9)
    assert moments["modelled_share"] == pytest.approx(1.0)
    for tip in tips:
        assert moments["plant_nm"][tip] == pytest.approx(moments["plan_nm"][tip], abs=1e-12)
    assert any(abs(moments["plant_nm"][tip]) > 1e-4 for tip in tips)
    assert all(moments["plan_nm"][body] is None and moments["plant_nm"][body] == 0.0
               for body in BODIES if body not in tips)
    np.testing.assert_allclose(moments["axis"], system.object_axis)


def test_plan_moments_leave_out_a_knot_the_model_cannot_evaluate() -> None:
    """A plan whose first knot is not a configuration (NaN) is left out, not fatal."""
    system, _, _, recorder = loop_on_the_model("rotz_sphere", steps=3)
    plans = np.concatenate(list(recorder.plans.chunks(100)))
    moments, count = metrics.plan_moments(system, [plans])
    broken = plans.copy()
    broken["xs"][0, 0, 0] = np.nan
    without, fewer = metrics.plan_moments(system, [broken])
    assert (count, fewer) == (3, 2)
    np.testing.assert_allclose(without, metrics.plan_moments(system, [plans[1:]])[0])


def test_moment_agreement_sees_a_plant_that_does_less() -> None:
    """Half of every displacement: the fingertips press otherwise than planned."""
    system, _, _, recorder = loop_on_the_model("rotz_sphere", HalfHeartedPlant)
    moments = metrics.moment_agreement(system, recorder.series.chunks(100),
                                       recorder.plans.chunks(100))
    assert moments["net_ratio"] < 0.9


def test_compare_moments_by_body() -> None:
    """The same moments agree fully; a body the plan lacks lowers the share it explains and
    the cosine; opposite moments give -1; no moment on a side gives None."""
    plan = {"index tip": 0.003, "thumb tip": -0.001}
    same = metrics.compare_moments({"index tip": 0.003, "thumb tip": -0.001}, plan)
    assert same == pytest.approx({"body_cosine": 1.0, "net_ratio": 1.0, "modelled_share": 1.0})
    extra = metrics.compare_moments({"index tip": 0.003, "thumb tip": -0.001,
                                     "middle distal": -0.004}, plan)
    assert extra["modelled_share"] == pytest.approx(0.5)
    assert extra["net_ratio"] == pytest.approx(-1.0)
    assert extra["body_cosine"] == pytest.approx(1e-5 / (np.sqrt(26e-6) * np.sqrt(1e-5)))
    opposite = metrics.compare_moments({"index tip": -0.003, "thumb tip": 0.001}, plan)
    assert opposite["body_cosine"] == pytest.approx(-1.0)
    assert metrics.compare_moments({}, plan)["body_cosine"] is None


def test_force_agreement_counts_contacts_above_the_noise() -> None:
    """Hand-made rows: a fingertip pressing with half its planned force, one planned but
    untouched, one touching below the noise."""
    dtype = np.dtype([("planned_forces", "<f8", (4, 3)), ("tactile", "<f8", (4, 3)),
                      ("normals", "<f8", (4, 3))])
    rows = np.zeros(10, dtype)
    n = np.array([0.0, 0.0, 1.0])  # object to fingertip: forces on the object along -n
    rows["normals"][:] = n
    rows["planned_forces"][:, 0] = -10.0 * n
    rows["tactile"][:, 0] = -5.0 * n
    rows["planned_forces"][:, 1] = -4.0 * n  # planned, not measured
    rows["tactile"][:, 2] = -0.1 * n  # below 3 sigma of 0.05 N
    force = metrics.force_agreement([rows], tactile_noise=0.05)
    assert force["in_contact_ratio"]["median"] == pytest.approx(0.5)
    assert force["in_contact_ratio"]["samples"] == 10
    assert force["planned_out_of_contact_share"] == pytest.approx(4.0 / 14.0)
    assert force["contact_threshold_n"] == pytest.approx(0.15)
    assert "in_contact_reference_ratio" not in force  # no references recorded
    assert force["in_contact_tangential_ratio"]["samples"] == 0  # nothing planned across n


def test_tangential_agreement_is_measured_along_the_planned_direction() -> None:
    """Planned 2 N along +x across the normal (+z) with 10 N pushing; measured 1 N along +x
    and 3 N along y: half of the planned tangential force, the y part not counted."""
    dtype = np.dtype([("planned_forces", "<f8", (4, 3)), ("tactile", "<f8", (4, 3)),
                      ("normals", "<f8", (4, 3))])
    rows = np.zeros(4, dtype)
    rows["normals"][:] = [0.0, 0.0, 1.0]
    rows["planned_forces"][:, 0] = [2.0, 0.0, -10.0]
    rows["tactile"][:, 0] = [1.0, 3.0, -5.0]
    force = metrics.force_agreement([rows], tactile_noise=0.05)
    assert force["in_contact_tangential_ratio"]["median"] == pytest.approx(0.5)
    assert force["in_contact_tangential_ratio"]["samples"] == 4
    rows["tactile"][:, 0] = [-1.0, 0.0, -5.0]  # opposing the plan
    assert metrics.force_agreement([rows], 0.05)["in_contact_tangential_ratio"]["median"] == \
        pytest.approx(-0.5)


def test_force_agreement_against_the_controllers_references() -> None:
    """A controller that asks for a fifth of the plan (4 of 20 N) and gets half of what it
    asks: 0.1 of the plan, 0.5 of its references."""
    dtype = np.dtype([("planned_forces", "<f8", (4, 3)), ("tactile", "<f8", (4, 3)),
                      ("normals", "<f8", (4, 3)), ("reference_forces", "<f8", (4, 3))])
    rows = np.zeros(6, dtype)
    n = np.array([0.0, 0.0, 1.0])
    rows["normals"][:] = n
    rows["planned_forces"][:, 3] = -20.0 * n
    rows["reference_forces"][:, 3] = -4.0 * n
    rows["tactile"][:, 3] = -2.0 * n
    force = metrics.force_agreement([rows], tactile_noise=0.05)
    assert force["in_contact_ratio"]["median"] == pytest.approx(0.1)
    assert force["in_contact_reference_ratio"]["median"] == pytest.approx(0.5)
    assert force["in_contact_reference_ratio"]["samples"] == 6


def test_a_pybullet_run_reports_agreement_for_every_body(tmp_path) -> None:
    result = execute(RunConfig(duration=1.0), tmp_path)
    agreement = result["agreement"]
    assert set(agreement["bodies"]) == set(BODIES)
    tips = [agreement["bodies"][f"{finger} tip"] for finger in ("index", "middle", "ring", "thumb")]
    assert all(tip["plan"] is not None for tip in tips)  # the model has the fingertips...
    assert agreement["bodies"]["palm"]["plan"] is None  # ...and not the palm
    shares = [b["impulse_share"] for b in agreement["bodies"].values() if b["impulse_share"]]
    assert sum(shares) == pytest.approx(1.0)
    assert agreement["motion"]["rotation_ratio"]["samples"] >= 15
    moments = agreement["moments"]
    assert set(moments["plant_nm"]) == set(BODIES)
    modelled = {f"{finger} tip" for finger in FINGERS}
    assert all((moments["plan_nm"][body] is None) == (body not in modelled) for body in BODIES)
    assert -1.0 <= moments["body_cosine"] <= 1.0 and 0.0 < moments["modelled_share"] <= 1.0
    # the contact controller's references are recorded, and their ratio reported
    assert agreement["force"]["in_contact_reference_ratio"]["samples"] > 0


def test_the_whole_hand_model_plans_with_the_palm_and_links() -> None:
    system = cq.load_system("rotz_sphere", "whole_hand")
    assert np.all(system.body_pairs >= 0) and len(system.pair_names) == len(BODIES)
    assert cq.load_system("rotz_sphere").body_pairs.tolist().count(-1) == len(BODIES) - 4


def test_goal_success_needs_the_tolerances_held_for_a_second() -> None:
    """The SO(3) goal benchmark's criterion on hand-made error trajectories: within 10 deg
    and 3 cm, held for 1 s; a dip out of tolerance restarts the hold."""
    from crocoddyl_cqdc.metrics.run import goal_reached

    t = np.arange(0.0, 5.0, 0.01)
    angle = np.where(t < 2.0, 1.0, 0.1)  # within 10 deg (0.17 rad) from 2 s on
    position = np.full_like(t, 0.01)
    assert goal_reached(t, angle, position) == {"success": True, "time_s": pytest.approx(2.0)}
    # out of tolerance again at 2.5 s for one sample: the hold restarts after it
    dip = angle.copy()
    dip[250] = 0.2
    assert goal_reached(t, dip, position)["time_s"] == pytest.approx(2.51)
    # within the angle but 4 cm off: no success
    assert goal_reached(t, angle, np.full_like(t, 0.04)) == {"success": False, "time_s": None}
    # within for only 0.9 s before the end: no success
    late = np.where(t < 4.1, 1.0, 0.1)
    assert goal_reached(t, late, position)["success"] is False

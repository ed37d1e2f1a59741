"""Calibration (`experiments.calibration`): the model's parameters from a plant's transitions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.cli.command import main
from crocoddyl_cqdc.experiments.calibration import (
    ModelParameters,
    Transitions,
    collect,
    fit,
    prediction_error,
)
from crocoddyl_cqdc.experiments.run import RunConfig
from crocoddyl_cqdc.planning import ContactImplicitMPC, YawRate, configure_model
from crocoddyl_cqdc.sim import CQDCPlant

H = 0.1


def model_transitions(system: cq.System, parameters: ModelParameters, count: int,
                      seed: int = 0) -> Transitions:
    """Steps of the model itself with ``parameters`` from perturbed starts, random inputs."""
    rng = np.random.default_rng(seed)
    saved = ModelParameters.of(system, parameters.kappa)
    parameters.apply(system)
    plant = CQDCPlant(system, kappa=parameters.kappa, h=H)
    q = np.tile(system.q0, (count, 1))
    q[:, system.hand_q] += rng.normal(0.0, 0.02, (count, system.nu))
    u = rng.uniform(-system.u_bound, system.u_bound, (count, system.nu))
    q_next = np.array([plant.transition(a, b) for a, b in zip(q, u)])
    saved.apply(system)
    return Transitions(q, u, q_next, np.zeros(count, dtype=int))


def test_fit_recovers_the_parameters_that_made_the_transitions() -> None:
    """Identifiability on the model's own steps: from 200 N m/rad, mu 1, kappa 100 the fit
    finds the parameters that generated them, and the error vanishes."""
    system = cq.load_system("rotz_sphere")
    truth = ModelParameters(stiffness=60.0, friction=0.5, kappa=300.0)
    train = model_transitions(system, truth, 120, seed=0)
    start = ModelParameters.of(system, 100.0)
    assert prediction_error(system, truth, train, H)["rotation_rms_rad"] < 1e-9
    assert prediction_error(system, start, train, H)["rotation_relative"] > 0.1
    found = fit(system, train, H, start)
    np.testing.assert_allclose(found.log(), truth.log(), atol=0.05)
    test = model_transitions(system, truth, 60, seed=1)
    assert prediction_error(system, found, test, H)["rotation_relative"] < 0.02
    np.testing.assert_array_equal(system.stiffness, np.full(system.nu, 200.0))  # restored


def test_calibration_lowers_the_held_out_prediction_error_on_pybullet(tmp_path: Path) -> None:
    """PyBullet transitions of the MPC's own steps (two fitted runs, one held out): the
    fitted model predicts the held-out object motion better than the default one."""
    system = cq.load_system("rotz_sphere")
    configure_model(system, RunConfig(system="rotz_sphere").mpc_config())
    runs = {seed: collect(RunConfig(system="rotz_sphere", seed=seed, duration=2.0),
                          tmp_path / f"seed{seed}.npz") for seed in (0, 1, 100)}
    assert (tmp_path / "seed100.npz").exists() and len(runs[100]) == 40
    again = collect(RunConfig(system="rotz_sphere", seed=100, duration=2.0),
                    tmp_path / "seed100.npz")  # read back, not rerun
    np.testing.assert_array_equal(again.q_next, runs[100].q_next)
    train = Transitions.concatenate([runs[0], runs[1]])
    before = ModelParameters.of(system, 100.0)
    after = fit(system, train, H, before)
    error_before = prediction_error(system, before, runs[100], H)
    error_after = prediction_error(system, after, runs[100], H)
    assert error_after["rotation_rms_rad"] < 0.8 * error_before["rotation_rms_rad"]
    assert error_after["refused"] == 0
    # The model under Coulomb's law (the report's `coulomb` row) predicts other steps.
    coulomb = prediction_error(system, before, runs[100], H, coulomb_iterations=3)
    assert coulomb["refused"] == 0
    assert coulomb["rotation_rms_rad"] != error_before["rotation_rms_rad"]


@pytest.mark.parametrize("name", ["rotz_sphere", "free_sphere"])
def test_the_predictions_model_is_the_mpcs(name: str) -> None:
    """`configure_model` gives a fresh system the model parameters the MPC sets on its own
    (the saturating springs among them), so calibration predicts with the MPC's model."""
    config = RunConfig(system=name).mpc_config()
    planner = cq.load_system(name)
    ContactImplicitMPC(planner, YawRate(planner, 0.1), config=config)
    fresh = cq.load_system(name)
    assert np.all(np.isinf(fresh.actuator_limit))
    configure_model(fresh, config)
    for field in ("actuator_limit", "stiffness", "friction", "friction_distance",
                  "environment_friction"):
        np.testing.assert_array_equal(getattr(fresh, field), getattr(planner, field))
    assert np.all(np.isfinite(fresh.actuator_limit))


def test_the_command_refuses_overlapping_seeds(tmp_path: Path, capsys) -> None:
    out = tmp_path / "cal"
    code = main(["experiment", "calibration", "rotz_sphere", "--fit-seeds", "0-3",
                 "--test-seeds", "3-4", "--out", str(out)])
    assert code == 2 and not out.exists()
    assert "overlap" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["3-1", "a", "-2"])
def test_seed_ranges_are_checked(text: str, capsys) -> None:
    assert main(["experiment", "calibration", "--fit-seeds", text]) == 2
    assert "seeds" in capsys.readouterr().err

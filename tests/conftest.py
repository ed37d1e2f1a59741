"""Shared fixtures: systems, action models with a simple cost, the scripts as modules."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import crocoddyl
import numpy as np
import pytest

import crocoddyl_cqdc as cq

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def load_script(name: str) -> ModuleType:
    """A script of ``scripts/`` imported as a module (its ``main`` not run)."""
    spec = importlib.util.spec_from_file_location(name, SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # where dataclasses look their module's names up
    spec.loader.exec_module(module)
    return module


def make_model(system: cq.System, kappa: float = 100.0, h: float = 0.1) -> cq.ActionModelCQDC:
    """An action model with a state-regularization and a control cost."""
    costs = crocoddyl.CostModelSum(system.state, system.nu)
    state_residual = cq.ResidualModelConfiguration(system.state, system.q0, system.nu)
    costs.addCost("state", crocoddyl.CostModelResidual(system.state, state_residual), 1.0)
    control_residual = crocoddyl.ResidualModelControl(system.state, system.nu)
    costs.addCost("control", crocoddyl.CostModelResidual(system.state, control_residual), 0.04)
    return cq.ActionModelCQDC(system, costs, h=h, kappa=kappa)


@pytest.fixture(scope="session", params=cq.SYSTEM_NAMES)
def system(request: pytest.FixtureRequest) -> cq.System:
    return cq.load_system(request.param)


@pytest.fixture(scope="session")
def rotz_sphere() -> cq.System:
    return cq.load_system("rotz_sphere")


@pytest.fixture(scope="session")
def free_sphere() -> cq.System:
    return cq.load_system("free_sphere")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)

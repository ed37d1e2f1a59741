"""crocoddyl-cqdc: contact-implicit MPC for dexterous in-hand manipulation.

The convex quasi-dynamic differentiable contact (CQDC) model is a C++
Crocoddyl action model (`ActionModelCQDC`), usable in `crocoddyl.ShootingProblem`
and `crocoddyl.SolverBoxDDP` with no Python in the loop.
"""

# pinocchio and crocoddyl register the Boost.Python types the extension uses.
import crocoddyl  # noqa: F401
import pinocchio  # noqa: F401

from ._core import (
    ActionDataCQDC,
    ActionModelCQDC,
    ContactPoint,
    QuasiDynamicSystem,
    ResidualModelConfiguration,
    StateConfiguration,
)
from .systems import SYSTEM_NAMES, System, load_system

__all__ = [
    "ActionDataCQDC",
    "ActionModelCQDC",
    "ContactPoint",
    "QuasiDynamicSystem",
    "ResidualModelConfiguration",
    "StateConfiguration",
    "SYSTEM_NAMES",
    "System",
    "load_system",
]

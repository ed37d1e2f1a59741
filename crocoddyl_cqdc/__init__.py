"""crocoddyl-cqdc: contact-implicit MPC for dexterous in-hand manipulation.

The convex quasi-dynamic differentiable contact (CQDC) model is a C++
Crocoddyl action model (`ActionModelCQDC`), usable in
`crocoddyl.ShootingProblem` and `crocoddyl.SolverBoxDDP` with no Python in the
loop; `ContactImplicitMPC` is the paper's reference generator built on it.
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
from .closed_loop import ClosedLoopLog, run_closed_loop
from .interpolation import ReferenceInterpolator
from .mpc import ContactImplicitMPC, MPCConfig, MPCResult, default_config
from .plant import CQDCPlant
from .references import GoalPose, YawRate, valve_reset_reference
from .systems import SYSTEM_NAMES, System, load_system

__all__ = [
    "ActionDataCQDC",
    "ActionModelCQDC",
    "CQDCPlant",
    "ClosedLoopLog",
    "ContactImplicitMPC",
    "ContactPoint",
    "GoalPose",
    "MPCConfig",
    "MPCResult",
    "QuasiDynamicSystem",
    "ReferenceInterpolator",
    "ResidualModelConfiguration",
    "StateConfiguration",
    "SYSTEM_NAMES",
    "System",
    "YawRate",
    "default_config",
    "load_system",
    "run_closed_loop",
    "valve_reset_reference",
]

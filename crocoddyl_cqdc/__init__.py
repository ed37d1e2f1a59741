"""crocoddyl-cqdc: contact-implicit MPC for dexterous in-hand manipulation.

The convex quasi-dynamic differentiable contact (CQDC) model is a C++
Crocoddyl action model (`ActionModelCQDC`), usable in
`crocoddyl.ShootingProblem` and `crocoddyl.SolverBoxDDP` with no Python in the
loop; `ContactImplicitMPC` is the paper's reference generator built on it.

Subpackages, in the order data flows: `systems` (the hand, the scenes),
`planning` (MPC, references, interpolation), `control` (the low-level
controllers), `sim` (plants), `loop` (closed loops), `metrics`, `viz`
(Meshcat), `experiments`, `cli`.
"""

# pinocchio and crocoddyl register the Boost.Python types the extension uses.
import crocoddyl  # noqa: F401
import pinocchio  # noqa: F401

from ._core import (
    ActionDataCQDC,
    ActionModelCQDC,
    ContactData,
    ContactPoint,
    QuasiDynamicSystem,
    ResidualModelConfiguration,
    SolverBoxDDPRecentStep,
    StateConfiguration,
)
from .loop import ClosedLoopLog, run_closed_loop
from .planning import (
    ContactImplicitMPC,
    GoalPose,
    MPCConfig,
    MPCResult,
    ReferenceInterpolator,
    YawRate,
    default_config,
)
from .sim import CQDCPlant, Observation
from .systems import SYSTEM_NAMES, System, load_system

__all__ = [
    "ActionDataCQDC",
    "ActionModelCQDC",
    "CQDCPlant",
    "ClosedLoopLog",
    "ContactData",
    "ContactImplicitMPC",
    "ContactPoint",
    "GoalPose",
    "MPCConfig",
    "MPCResult",
    "Observation",
    "QuasiDynamicSystem",
    "ReferenceInterpolator",
    "ResidualModelConfiguration",
    "SolverBoxDDPRecentStep",
    "StateConfiguration",
    "SYSTEM_NAMES",
    "System",
    "YawRate",
    "default_config",
    "load_system",
    "run_closed_loop",
]

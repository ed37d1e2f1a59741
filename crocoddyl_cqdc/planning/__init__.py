"""The contact-implicit reference generator: MPC, references, interpolation."""

from .config import MPCConfig, reset_weight_schedule
from .disturbance import ObjectWrenchObserver
from .interpolation import JointReference, ReferenceInterpolator
from .mpc import ContactImplicitMPC, configure_model, default_config
from .plan import MPCResult, held_plan, synthetic_plan
from .references import (
    ConstantPosture,
    GoalPose,
    ObjectFollowingPosture,
    Reference,
    SinusoidalPostures,
    YawRate,
    default_hand_reference,
)

__all__ = ["ConstantPosture", "ContactImplicitMPC", "GoalPose", "JointReference", "MPCConfig",
           "MPCResult", "ObjectFollowingPosture", "ObjectWrenchObserver", "Reference",
           "ReferenceInterpolator", "SinusoidalPostures", "YawRate", "configure_model",
           "default_config", "default_hand_reference", "held_plan", "reset_weight_schedule",
           "synthetic_plan"]

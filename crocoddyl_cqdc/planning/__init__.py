"""The contact-implicit reference generator: MPC, references, interpolation."""

from .interpolation import JointReference, ReferenceInterpolator
from .mpc import ContactImplicitMPC, MPCConfig, MPCResult, default_config, reset_weight_schedule
from .references import (
    ConstantPosture,
    GoalPose,
    Reference,
    SinusoidalPostures,
    YawRate,
    default_hand_reference,
)

__all__ = ["ConstantPosture", "ContactImplicitMPC", "GoalPose", "JointReference", "MPCConfig",
           "MPCResult", "Reference", "ReferenceInterpolator", "SinusoidalPostures", "YawRate",
           "default_config", "default_hand_reference", "reset_weight_schedule"]

"""Low-level control (100 Hz) and the joint PD (1 kHz): the paper's contact controller and its baselines.

- `ContactController` (`compliance`): eqs. 10-23, tactile feedback through a
  linear MPC on Crocoddyl LQR nodes;
- baselines (`baselines`): open loop on X* knots or on the set-point q + u,
  feed-forward torque, feed-forward position; `make_controller(name, system)`;
- `StablePD` (`pd`): eq. 24 in implicit form with the hand's mass matrix;
- `ContactFrameComputer` (`contact_frames`): phi, normals, J_i, G_i per fingertip.
"""

from .baselines import (CONTROLLERS, FeedForwardPosition, FeedForwardTorque, OpenLoopKnots,
                        OpenLoopSetpoint, controller_parameters, make_controller)
from .compliance import ContactController, ContactControllerParams, normal_force, normal_stiffness
from .contact_frames import ContactFrameComputer, ContactFrames
from .pd import JointPD, JointPDParams, PinocchioHandDynamics
from .interface import JointTarget, LowLevelController, PlanReference, held_plan, synthetic_plan

__all__ = [
    "CONTROLLERS",
    "FeedForwardPosition",
    "FeedForwardTorque",
    "OpenLoopKnots",
    "OpenLoopSetpoint",
    "controller_parameters",
    "make_controller",
    "ContactController",
    "ContactControllerParams",
    "ContactFrameComputer",
    "ContactFrames",
    "JointPD",
    "JointPDParams",
    "JointTarget",
    "PinocchioHandDynamics",
    "LowLevelController",
    "PlanReference",
    "held_plan",
    "normal_force",
    "normal_stiffness",
    "synthetic_plan",
]

"""Low-level control (100 Hz) and the joint PD (1 kHz): the paper's contact controller and its baselines.

- `ContactController` (`compliance`): eqs. 10-23, tactile feedback through a
  linear MPC on Crocoddyl LQR nodes;
- baselines (`baselines`): open loop on X* knots or on the set-point q + u,
  feed-forward torque, feed-forward position; `make_controller(name, system)`;
- `JointPD` (`pd`): eq. 24 in implicit form with the hand's mass matrix;
- `ContactFrameComputer` (`contact_frames`): phi, normals, J_i, G_i per fingertip.
"""

from .baselines import (CONTROLLERS, FeedForwardPosition, FeedForwardTorque, OpenLoopKnots,
                        OpenLoopSetpoint, make_controller)
from .compliance import ContactController, normal_force, normal_stiffness
from .contact_frames import ContactFrameComputer, ContactFrames
from .interface import JointTarget, LowLevelController
from .params import CONTROL_DT, ContactControllerParams
from .pd import JointPD, JointPDParams, PinocchioHandDynamics

__all__ = [
    "CONTROLLERS",
    "CONTROL_DT",
    "FeedForwardPosition",
    "FeedForwardTorque",
    "OpenLoopKnots",
    "OpenLoopSetpoint",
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
    "normal_force",
    "normal_stiffness",
]

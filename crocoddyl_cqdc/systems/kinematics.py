"""Small kinematic helpers shared by the controller and the plant."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def point_jacobian(world_jacobian: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3 x n) of the world point ``point`` fixed to a body, from
    the body's spatial Jacobian in Pinocchio's WORLD frame (6 x n, linear rows first):
    ``v_p = v_O + omega x p = v_O - [p]x omega``."""
    return world_jacobian[:3] - pin.skew(point) @ world_jacobian[3:]

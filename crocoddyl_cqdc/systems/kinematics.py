"""Small kinematic helpers shared by the controller and the plant."""

from __future__ import annotations

import numpy as np


def point_jacobian(world_jacobian: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3 x n) of the world point ``point`` fixed to a body, from
    the body's spatial Jacobian in Pinocchio's WORLD frame (6 x n, linear rows first).

    ``v_p = v_O + omega x p = v_O - [p]x omega`` (a hand-built skew matrix: ``np.cross``
    cost about 50 us a call)."""
    x, y, z = point
    skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return world_jacobian[:3] - skew @ world_jacobian[3:]

"""Small kinematic helpers shared by the controller and the plant."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def tangent_basis(directions: np.ndarray) -> np.ndarray:
    """(m, 2, 3): for each unit direction ``d`` (m x 3), unit ``t1 = d x e / |d x e|`` (``e``
    the x axis, or y where ``d`` is near x) and ``t2 = d x t1``, so ``(t1, t2, d)`` is
    right-handed and orthonormal."""
    d = np.asarray(directions, dtype=float)
    e = np.where((np.abs(d[:, 0]) < 0.9)[:, None], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    t1 = np.cross(d, e)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return np.stack([t1, np.cross(d, t1)], axis=1)


def point_jacobian(world_jacobian: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3 x n) of the world point ``point`` fixed to a body, from
    the body's spatial Jacobian in Pinocchio's WORLD frame (6 x n, linear rows first):
    ``v_p = v_O + omega x p = v_O - [p]x omega``."""
    return world_jacobian[:3] - pin.skew(point) @ world_jacobian[3:]

"""When a torque plant's simulation has left its valid range: one rule for every engine."""

from __future__ import annotations

from typing import Any

import numpy as np


def divergence_reason(system: Any, settings: Any, q: np.ndarray, v: np.ndarray, t: float,
                      object_start: np.ndarray | None) -> str | None:
    """A one-line reason if ``(q, v)`` at time ``t`` is out of range, else None.

    Non-finite state; a free object farther than ``settings.object_distance_bound``
    from ``object_start``; a hand joint ``settings.joint_limit_margin`` beyond its
    limits, or faster than ``settings.max_joint_speed``.
    """
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        return f"non-finite state at t = {t:.3f} s"
    if object_start is not None:
        distance = np.linalg.norm(q[system.object_q][:3] - object_start)
        if distance > settings.object_distance_bound:
            return (f"object {distance:.3f} m from its start (bound "
                    f"{settings.object_distance_bound} m) at t = {t:.3f} s")
    names = system.scene.hand_joint_names
    hand = q[system.hand_q]
    lower = system.model.lowerPositionLimit[system.hand_q]
    upper = system.model.upperPositionLimit[system.hand_q]
    outside = np.maximum(lower - hand, hand - upper)
    k = int(np.argmax(outside))
    if outside[k] > settings.joint_limit_margin:
        return (f"{names[k]} at {hand[k]:.3f} rad, {outside[k]:.3f} rad "
                f"outside its limits at t = {t:.3f} s")
    speed = np.abs(v[system.hand_v])
    k = int(np.argmax(speed))
    if speed[k] > settings.max_joint_speed:
        return (f"{names[k]} at {speed[k]:.1f} rad/s (bound "
                f"{settings.max_joint_speed}) at t = {t:.3f} s")
    return None

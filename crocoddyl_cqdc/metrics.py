"""Metrics of a closed-loop rotation run (the paper's Sec. IV figures).

`summary` gives the rotation, the contact events per pair (``phi < 3 mm``,
and force above 0.1 N: the model's relaxed friction cone lets a fingertip
sliding past the object push it from a few millimetres away), how much of the
rotation happened with no fingertip within 3 mm, and solve times; `drift`
how far a free object wandered.
"""

from __future__ import annotations

import numpy as np

from .closed_loop import CONTACT_THRESHOLD, ClosedLoopLog, contact_events, object_yaw, pair_labels
from .references import FINGERS, up_axis
from .systems import System

FORCE_THRESHOLD = 0.1
"""A second notion of contact: a pair pushing with more than this [N]."""


def summary(system: System, log: ClosedLoopLog) -> dict[str, object]:
    """Rotation, contact events per pair, and how much turning happened at a distance."""
    yaw = object_yaw(system, log.q)
    duration = log.times[-1] - log.times[0]
    contact = log.phi < CONTACT_THRESHOLD
    makes, breaks = contact_events(contact)
    by_force = contact_events(np.linalg.norm(log.forces, axis=2) > FORCE_THRESHOLD)
    labels = pair_labels(log.pair_names)
    fingertip = np.array([label in FINGERS for label in labels])
    # Steps with no fingertip within 3 mm at their start nor at their end.
    apart = ~(contact[:-1] | contact[1:])[:, fingertip].any(axis=1)
    return {
        "yaw_total_rad": float(yaw[-1] - yaw[0]),
        "mean_rate_rad_s": float((yaw[-1] - yaw[0]) / duration),
        "turns": float((yaw[-1] - yaw[0]) / (2 * np.pi)),
        "contact_makes_breaks": {label: (int(m), int(b))
                                 for label, m, b in zip(labels, makes, breaks, strict=True)},
        "fingers_gaiting": int(np.sum(fingertip & (makes >= 2) & (breaks >= 2))),
        f"force_above_{FORCE_THRESHOLD}_N_makes_breaks": {
            label: (int(m), int(b)) for label, m, b in zip(labels, *by_force, strict=True)},
        "yaw_in_steps_without_fingertip_within_3mm_rad": float(np.sum(np.diff(yaw)[:-1][apart])),
        "solve_time_ms": {"median": float(1e3 * np.median(log.solve_time)),
                          "p95": float(1e3 * np.percentile(log.solve_time, 95))},
    }


def drift(system: System, log: ClosedLoopLog) -> dict[str, float]:
    """How far the free object moved from its start: horizontally (y, z) and up (-x)."""
    offset = log.q[:, :3] - system.q0[:3]
    return {"max_horizontal_m": float(np.max(np.linalg.norm(offset[:, 1:], axis=1))),
            "max_up_m": float(np.max(offset @ up_axis(system))),
            "final_horizontal_m": float(np.linalg.norm(offset[-1, 1:]))}

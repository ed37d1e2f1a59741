"""Metrics of a closed-loop rotation run (the paper's Sec. IV figures).

The object's yaw about the vertical (`object_yaw`), contact events per
contact pair (`contact_events`; the paper's Fig. 6 calls ``phi < 3 mm``
contact, `CONTACT_THRESHOLD`).
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pinocchio as pin

from .systems import System
from .systems.allegro import FINGERS, FINGERTIP_GEOMETRIES

CONTACT_THRESHOLD = 3e-3
"""A pair is in contact when its signed distance is below this [m] (paper, Fig. 6)."""


def object_yaw(system: System, qs: np.ndarray) -> np.ndarray:
    """The object's accumulated rotation about the world's vertical [rad], per row of ``qs``.

    RotZ: the hinge angle. Free: the sum of the vertical components of the
    rotation vectors between successive orientations (unwrapped yaw).
    """
    qs = np.atleast_2d(qs)
    if not system.free_object:
        return qs[:, system.object_q[0]].copy()
    up = system.up
    rotations = [pin.Quaternion(q[system.object_q[3:]]).normalized().toRotationMatrix() for q in qs]
    increments = [pin.log3(r1 @ r0.T) @ up for r0, r1 in pairwise(rotations)]
    return np.concatenate([[0.0], np.cumsum(increments)])


def pair_labels(pair_names: tuple[str, ...] | list[str]) -> list[str]:
    """A short label per contact pair: the finger for a fingertip pair, else the
    other geometry (``"object/other"`` names, as in ``system.pair_names``)."""
    fingers = dict(zip(FINGERTIP_GEOMETRIES, FINGERS, strict=True))
    return [fingers.get(other, other) for other in (name.split("/")[-1] for name in pair_names)]


def contact_events(contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Makes and breaks of contact per pair over a run.

    ``contact`` is a boolean (steps, n_pairs) array, for example
    ``log.phi < CONTACT_THRESHOLD``. A make is a step from False to True, a
    break the converse. Returns (makes, breaks), one count per pair.
    """
    change = np.diff(np.asarray(contact, dtype=int), axis=0)
    return (change == 1).sum(axis=0), (change == -1).sum(axis=0)


SLIPPAGE_GAIN = -1000.0
"""``c`` of the slippage metric ``Sigmoid(c phi) ||J_t v||^2`` [1/m]: negative, so a
fingertip counts fully in contact and fades out over a few millimetres of gap."""
SLIPPAGE_DISTANCE = 1e-3
"""The slippage is averaged over the samples with ``phi`` below this [m] (the paper's 1 mm)."""


def slippage(phi: np.ndarray, sliding_speed: np.ndarray) -> float:
    """The paper's average slippage [m^2/s^2]: ``Sigmoid(c phi) ||J_t v||^2`` with
    ``c = SLIPPAGE_GAIN``, averaged over the (sample, fingertip) entries with
    ``phi < SLIPPAGE_DISTANCE``; 0 if there are none.

    ``phi`` (T, 4) are the fingertip-object signed distances [m] and
    ``sliding_speed`` (T, 4) the tangential speeds of the fingertips' contact
    points relative to the object [m/s], both from the simulator's state.
    """
    phi, speed = np.asarray(phi, dtype=float), np.asarray(sliding_speed, dtype=float)
    near = phi < SLIPPAGE_DISTANCE
    if not near.any():
        return 0.0
    weight = 1.0 / (1.0 + np.exp(-SLIPPAGE_GAIN * phi[near]))
    return float(np.mean(weight * speed[near] ** 2))


def finger_contact_events(phi: np.ndarray) -> dict[str, dict[str, int]]:
    """Makes and breaks of contact (``phi < CONTACT_THRESHOLD``) per finger; ``phi`` (T, 4)."""
    makes, breaks = contact_events(np.asarray(phi) < CONTACT_THRESHOLD)
    return {finger: {"makes": int(m), "breaks": int(b)}
            for finger, m, b in zip(FINGERS, makes, breaks, strict=True)}


def orientation_errors(system: System, qs: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Geodesic angle [rad] between the free object's orientation in each row of ``qs``
    and the target quaternions (xyzw) in the rows of ``targets``."""
    quaternions = np.asarray(qs)[:, system.object_q[3:]]
    return np.array([pin.Quaternion(q).normalized().angularDistance(pin.Quaternion(g).normalized())
                     for q, g in zip(quaternions, np.asarray(targets), strict=True)])


def percentiles_ms(seconds: np.ndarray) -> dict[str, float]:
    """Median and 95th percentile of wall times [ms] (NaN entries ignored)."""
    values = np.asarray(seconds, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {"p50": float("nan"), "p95": float("nan")}
    return {"p50": float(1e3 * np.median(values)), "p95": float(1e3 * np.percentile(values, 95))}

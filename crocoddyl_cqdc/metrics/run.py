"""Metrics of a closed-loop run (the paper's Sec. IV figures), from its recorded series.

`series_metrics` computes every metric of a run from what the loop
recorded (`recording.SeriesWriter`), chunk by chunk, so a long run's metrics
need no more memory than a short one's. The pieces: the object's yaw about
the vertical (`object_yaw`), contact events per contact pair
(`contact_events`; the paper's Fig. 6 calls ``phi < 3 mm`` contact,
`CONTACT_THRESHOLD`), the paper's slippage, the goal errors.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from itertools import pairwise

import numpy as np
import pinocchio as pin

from ..systems import CONTACT_DISTANCE, System
from ..systems.allegro import FINGERS, FINGERTIP_GEOMETRIES

CHUNK_ROWS = 2000
"""Rows of a series read at a time (20 s of a 100 Hz loop)."""

CONTACT_THRESHOLD = CONTACT_DISTANCE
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


def slippage_sum(phi: np.ndarray, sliding_speed: np.ndarray) -> tuple[float, int]:
    """The sum and the count of the paper's slippage terms ``Sigmoid(c phi) ||J_t v||^2``
    (``c = SLIPPAGE_GAIN``) over the (sample, fingertip) entries with ``phi <
    SLIPPAGE_DISTANCE``: their mean is the average slippage [m^2/s^2].

    ``phi`` (T, 4) are the fingertip-object signed distances [m] and
    ``sliding_speed`` (T, 4) the tangential speeds of the fingertips' contact
    points relative to the object [m/s], both from the simulator's state.
    """
    phi, speed = np.asarray(phi, dtype=float), np.asarray(sliding_speed, dtype=float)
    near = phi < SLIPPAGE_DISTANCE
    weight = 1.0 / (1.0 + np.exp(-SLIPPAGE_GAIN * phi[near]))
    return float((weight * speed[near] ** 2).sum()), int(near.sum())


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


Targets = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``times -> (quaternions (T, 4), positions (T, 3))``: a free object's target."""


def tracking_errors(system: System, qs: np.ndarray, times: np.ndarray, targets: Targets
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Orientation [rad] and position [m] errors of the free object against its target."""
    quaternions, positions = targets(np.asarray(times))
    return (orientation_errors(system, qs, quaternions),
            np.linalg.norm(np.asarray(qs)[:, system.object_q[:3]] - positions, axis=1))


def series_metrics(system: System, chunks: Iterable[np.ndarray], plans: Iterable[np.ndarray],
                   targets: Targets | None = None) -> dict[str, object]:
    """The metrics of a run from its recorded rows and plans (structured chunks of a
    `recording.SeriesWriter`): rotation, slippage, joint speed, contact events, fingertip
    forces, torques, the goal errors (``targets``, free object) and the MPC's solve times.
    """
    fingers = len(FINGERS)
    totals = {"planned": np.zeros(fingers), "measured": np.zeros(fingers), "speed": 0.0,
              "speed_count": 0, "torque_peak": 0.0, "torque_square": 0.0,
              "torque_samples": 0.0}
    slip_sum, slip_count = 0.0, 0
    makes, breaks = np.zeros(fingers, int), np.zeros(fingers, int)
    errors = {"orientation": [], "position": [], "t": []}
    rows, first_t, last_t, first_yaw, yaw_end = 0, None, None, 0.0, 0.0
    previous: np.ndarray | None = None  # the previous chunk's last row
    torque, slipping = False, False
    for chunk in chunks:
        if chunk.size == 0:
            continue
        fields = chunk.dtype.names
        qs = chunk["q"]
        if previous is None:
            first_t, first_yaw = float(chunk["t"][0]), float(object_yaw(system, qs[:1])[0])
            joined_phi = chunk["phi"]
            yaw = object_yaw(system, qs)
            yaw_end = float(yaw[-1]) if system.free_object else float(qs[-1, system.object_q[0]])
        else:
            joined_phi = np.concatenate([previous["phi"][None], chunk["phi"]])
            if system.free_object:
                increments = object_yaw(system, np.concatenate([previous["q"][None], qs]))
                yaw_end += float(increments[-1])
            else:
                yaw_end = float(qs[-1, system.object_q[0]])
        made, broken = contact_events(joined_phi < CONTACT_THRESHOLD)
        makes += made
        breaks += broken
        if "slip" in fields and np.all(np.isfinite(chunk["slip"])):
            total, count = slippage_sum(chunk["phi"], chunk["slip"])
            slip_sum += total
            slip_count += count
            slipping = True
            hand = np.abs(chunk["v"][:, system.hand_v])
            totals["speed"] += float(hand.sum())
            totals["speed_count"] += hand.size
        for i in range(fingers):
            totals["planned"][i] += np.linalg.norm(chunk["planned_forces"][:, i], axis=1).sum()
            totals["measured"][i] += np.linalg.norm(chunk["tactile"][:, i], axis=1).sum()
        if "torque_peak" in fields:
            torque = True
            totals["torque_peak"] = max(totals["torque_peak"], float(chunk["torque_peak"].max()))
            totals["torque_square"] += float(chunk["torque_square"].sum())
            totals["torque_samples"] += float(chunk["torque_samples"].sum())
        if targets is not None:
            orientation, position = tracking_errors(system, qs, chunk["t"], targets)
            errors["orientation"].append(orientation)
            errors["position"].append(position)
            errors["t"].append(np.array(chunk["t"], dtype=float))
        rows += chunk.size
        last_t = float(chunk["t"][-1])
        previous = chunk[-1]
    result: dict[str, object] = {}
    solve = [plan["solve_time"].copy() for plan in plans]  # copies: views keep their chunks
    solve_times = np.concatenate(solve) if solve else np.zeros(0)
    result["mpc_solve_ms"] = percentiles_ms(solve_times)
    if torque:
        result["peak_torque_nm"] = totals["torque_peak"]
        result["rms_torque_nm"] = float(np.sqrt(totals["torque_square"] / totals["torque_samples"]))
    if rows < 2:
        return result
    result["rotation_rad"] = yaw_end - first_yaw
    result["rotation_speed_rad_s"] = (yaw_end - first_yaw) / (last_t - first_t)
    result["contact_events"] = {finger: {"makes": int(m), "breaks": int(b)}
                                for finger, m, b in zip(FINGERS, makes, breaks, strict=True)}
    if slipping:
        result["avg_slippage"] = slip_sum / slip_count if slip_count else 0.0
        result["avg_joint_speed_rad_s"] = totals["speed"] / totals["speed_count"]
    result["fingertip_force_n"] = {
        finger: {"planned_mean": float(totals["planned"][i] / rows),
                 "measured_mean": float(totals["measured"][i] / rows)}
        for i, finger in enumerate(FINGERS)}
    if targets is not None:
        for name, unit in (("orientation", "rad"), ("position", "m")):
            values = np.concatenate(errors[name])
            result[f"{name}_error_{unit}"] = {"mean": float(values.mean()),
                                              "final": float(values[-1]),
                                              "max": float(values.max())}
        result["goal_reached"] = goal_reached(np.concatenate(errors["t"]),
                                              np.concatenate(errors["orientation"]),
                                              np.concatenate(errors["position"]))
    return result


GOAL_ANGLE_TOLERANCE = np.deg2rad(10.0)
"""A free object reaches its goal within 10 degrees ..."""
GOAL_POSITION_TOLERANCE = 0.03
"""... and 3 cm [m] ..."""
GOAL_HOLD = 1.0
"""... held for 1 s (the authors' benchmark's success criterion)."""


def goal_reached(times: np.ndarray, orientation: np.ndarray, position: np.ndarray,
                 angle_tolerance: float = GOAL_ANGLE_TOLERANCE,
                 position_tolerance: float = GOAL_POSITION_TOLERANCE,
                 hold: float = GOAL_HOLD) -> dict[str, object]:
    """Whether the errors (per row at ``times``) come within the tolerances and stay there
    for ``hold`` seconds; ``time_s`` is when that first hold starts (None if never)."""
    times = np.asarray(times, dtype=float)
    within = (np.asarray(orientation) <= angle_tolerance) & (np.asarray(position) <= position_tolerance)
    start = None
    for k in range(times.size):
        if not within[k]:
            start = None
            continue
        if start is None:
            start = k
        if times[k] - times[start] >= hold - 1e-9:
            return {"success": True, "time_s": float(times[start])}
    return {"success": False, "time_s": None}


def iteration_counts(plans: Iterable[np.ndarray]) -> dict[str, float]:
    """The solver iterations of the MPC's steps: mean, largest, share of steps with more than one."""
    chunks = [plan["iterations"].copy() for plan in plans]  # copies: views keep their chunks
    counts = np.concatenate(chunks) if chunks else np.zeros(0)
    if counts.size == 0:
        return {"mean": float("nan"), "max": float("nan"), "share_above_one": float("nan")}
    return {"mean": float(counts.mean()), "max": float(counts.max()),
            "share_above_one": float(np.mean(counts > 1))}

"""How far the plan and the plant agree, from a run's recorded series and plans.

Three views, each computed chunk by chunk like the run's other metrics:

- motion (`motion_agreement`): for each plan, the object motion its first
  interval predicts (``xs[0] -> xs[1]``, ``h`` seconds) against what the
  plant realized over the same interval: the ratio of realized to planned
  rotation and position, and the angle between the two rotation vectors;
- force (`force_agreement`): for fingertips in contact (a measured normal
  force above 3 sigma of the tactile noise), the ratio of measured to
  planned normal force, and the planned force on fingertips the plant has
  out of contact;
- contact per body of the hand (`body_agreement`): the share of time each
  body is in contact in the plan (``phi < CONTACT_DISTANCE`` at the plan's
  first knot; none for a body the model does not have) and in the plant,
  and the impulse it gave the object;
- moments (`moment_agreement`): each body's mean moment on the object about
  its task axis (`System.object_axis`), in the plant and in the plans'
  first steps: whether the bodies that turn the object and those that resist
  it are the plan's, in the plan's proportions (`compare_moments`).
"""

from __future__ import annotations

from collections.abc import Iterable

import crocoddyl
import numpy as np
import pinocchio as pin

from .._core import ActionModelCQDC
from ..systems import CONTACT_DISTANCE, System
from ..systems.allegro import BODIES, FINGERS

ROTATION_FLOOR = 1e-3
"""A plan interval that turns the object less than this [rad] has no rotation ratio."""
POSITION_FLOOR = 1e-4
"""A plan interval that moves the object less than this [m] has no position ratio."""
QUIET_FORCE = 1e-3
"""The contact threshold [N] of a plant without tactile noise."""


def _summary(values: list[float] | np.ndarray) -> dict[str, float | int | None]:
    """Mean and quartiles of samples (None without samples)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"mean": None, "q25": None, "median": None, "q75": None, "samples": 0}
    q25, median, q75 = np.percentile(values, [25, 50, 75])
    return {"mean": float(values.mean()), "q25": float(q25), "median": float(median),
            "q75": float(q75), "samples": int(values.size)}


def _object_motion(system: System, o0: np.ndarray, o1: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray | None]:
    """The object's rotation vector (world) and displacement between object coordinates."""
    if not system.free_object:
        return (o1[0] - o0[0]) * system.up, None
    r0 = pin.Quaternion(o0[3:]).normalized().toRotationMatrix()
    r1 = pin.Quaternion(o1[3:]).normalized().toRotationMatrix()
    return pin.log3(r1 @ r0.T), o1[:3] - o0[:3]


def motion_agreement(system: System, chunks: Iterable[np.ndarray], plans: Iterable[np.ndarray],
                     h: float, tick: float) -> dict[str, object]:
    """Realized against planned object motion over each plan's first interval (``h``
    seconds); the series has a row every ``tick`` seconds, the first at ``tick``."""
    o = system.object_q
    times, starts, ends = [], [], []
    for chunk in plans:
        # Copies: a field of a chunk is a view that would keep the whole chunk alive.
        times.append(chunk["t"].copy())
        starts.append(chunk["xs"][:, 0, o].copy())
        ends.append(chunk["xs"][:, 1, o].copy())
    if not times:
        return {}
    t_plan = np.concatenate(times)
    planned0, planned1 = np.concatenate(starts), np.concatenate(ends)
    # Row k of the series is at (k + 1) tick: the plan's start and end rows.
    first = np.rint(t_plan / tick).astype(int) - 1
    last = np.rint((t_plan + h) / tick).astype(int) - 1
    wanted = np.union1d(first, last)
    realized = np.full((wanted.size, o.size), np.nan)
    offset = 0
    for chunk in chunks:
        rows = np.arange(offset, offset + chunk.size)
        hit = np.isin(rows, wanted)
        realized[np.searchsorted(wanted, rows[hit])] = chunk["q"][hit][:, o]
        offset += chunk.size
    rotation, position, angle = [], [], []
    for k in range(t_plan.size):
        if first[k] < 0:
            continue  # the first plan starts before the first row
        start, end = (realized[np.searchsorted(wanted, r)] for r in (first[k], last[k]))
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(end))):
            continue  # the last plans end after the run
        planned_rotation, planned_position = _object_motion(system, planned0[k], planned1[k])
        realized_rotation, realized_position = _object_motion(system, start, end)
        planned = np.linalg.norm(planned_rotation)
        if planned > ROTATION_FLOOR:
            turned = np.linalg.norm(realized_rotation)
            rotation.append(turned / planned)
            cosine = planned_rotation @ realized_rotation / (planned * turned) if turned else 1.0
            angle.append(float(np.arccos(np.clip(cosine, -1.0, 1.0))))
        if planned_position is not None and np.linalg.norm(planned_position) > POSITION_FLOOR:
            position.append(np.linalg.norm(realized_position) / np.linalg.norm(planned_position))
    result = {"rotation_ratio": _summary(rotation), "rotation_angle_rad": _summary(angle)}
    if system.free_object:
        result["position_ratio"] = _summary(position)
    return result


def force_agreement(chunks: Iterable[np.ndarray], tactile_noise: float) -> dict[str, object]:
    """Measured against planned fingertip normal forces, in and out of contact; the
    tangential force measured along the planned one's direction over its size, where both
    fingertip and plan push and the plan's tangential force exceeds the threshold
    (``in_contact_tangential_ratio``: on a sphere only the tangential force turns it); and,
    where the run recorded them (``reference_forces``), measured against the forces the
    low-level controller asked for (``in_contact_reference_ratio``)."""
    threshold = 3.0 * tactile_noise if tactile_noise > 0.0 else QUIET_FORCE
    ratios: list[list[np.ndarray]] = [[] for _ in FINGERS]
    asked: list[np.ndarray] = []
    tangential: list[np.ndarray] = []
    out_sum, total_sum, out_count, count = 0.0, 0.0, 0, 0
    for chunk in chunks:
        normal = chunk["normals"]
        known = np.all(np.isfinite(normal), axis=2)
        unit = np.where(known[..., None], normal, 0.0)

        def pushing(force: np.ndarray) -> np.ndarray:
            """Normal force on the object [N]: along -n (n: object to fingertip); the
            size where the plant gives no normal."""
            return np.where(known, -np.einsum("tfi,tfi->tf", force, unit),
                            np.linalg.norm(force, axis=2))

        planned = pushing(chunk["planned_forces"])
        measured = np.where(known, -np.einsum("tfi,tfi->tf", chunk["tactile"], unit), 0.0)
        touching = measured > threshold
        for i in range(len(FINGERS)):
            pushed = touching[:, i] & (planned[:, i] > threshold)
            ratios[i].append(measured[pushed, i] / planned[pushed, i])
        across = chunk["planned_forces"] + planned[..., None] * unit  # the part across n
        size = np.linalg.norm(across, axis=2)
        pushed = known & touching & (planned > threshold) & (size > threshold)
        measured_across = np.einsum("tfi,tfi->tf", chunk["tactile"], across)
        tangential.append(measured_across[pushed] / size[pushed] ** 2)
        if "reference_forces" in chunk.dtype.names:
            reference = pushing(chunk["reference_forces"])
            pushed = touching & (reference > threshold)
            asked.append(measured[pushed] / reference[pushed])
        positive = np.maximum(planned, 0.0)
        out_sum += float(positive[~touching].sum())
        total_sum += float(positive.sum())
        out_count += int((~touching).sum())
        count += touching.size
    per_finger = {finger: _summary(np.concatenate(r) if r else []) for finger, r in
                  zip(FINGERS, ratios, strict=True)}
    every = np.concatenate([np.concatenate(r) for r in ratios if r]) if count else np.zeros(0)
    return {"contact_threshold_n": threshold,
            "in_contact_ratio": _summary(every),
            "in_contact_ratio_per_finger": {f: s["median"] for f, s in per_finger.items()},
            "in_contact_tangential_ratio": _summary(np.concatenate(tangential) if tangential
                                                    else []),
            **({"in_contact_reference_ratio": _summary(np.concatenate(asked))} if asked else {}),
            "planned_out_of_contact_mean_n": out_sum / out_count if out_count else None,
            "planned_out_of_contact_share": out_sum / total_sum if total_sum > 0.0 else None}


def planned_force_across_gap(system: System, plans: Iterable[np.ndarray], gap: float = 1e-3
                             ) -> dict[str, float | None]:
    """How much of the plans' first-step fingertip force the model puts on fingertips more
    than ``gap`` from the object at the knot the force belongs to (``xs[1]``): force the
    smoothed contact transmits across a gap, which no rigid contact gives."""
    fingertips = np.asarray(system.fingertip_pairs)
    across, total, count = 0.0, 0.0, 0
    for chunk in plans:
        size = np.linalg.norm(chunk["forces"][:, 0, fingertips], axis=2)
        far = chunk["phi1"][:, fingertips] > gap
        across += float(size[far].sum())
        total += float(size.sum())
        count += size.size
    return {"gap_m": gap, "share": across / total if total > 0.0 else None,
            "mean_n": across / count if count else None}


def body_agreement(system: System, chunks: Iterable[np.ndarray], plans: Iterable[np.ndarray]
                   ) -> dict[str, dict[str, float | None]]:
    """Per body of the hand: share of time in contact in the plan and in the plant, and the
    impulse it gave the object [N s] (and its share of all the hand's impulse)."""
    rows = system.body_pairs
    planned = np.zeros(len(BODIES))
    plan_count = 0
    for chunk in plans:
        paired = rows >= 0
        planned[paired] += (chunk["phi0"][:, rows[paired]] < CONTACT_DISTANCE).sum(axis=0)
        plan_count += chunk.size
    near = np.zeros(len(BODIES))
    impulse = np.zeros(len(BODIES))
    ticks, dt = 0, None
    for chunk in chunks:
        times = chunk["t"]
        if dt is None and times.size > 1:
            dt = float(times[1] - times[0])
        near += chunk["body_near"].sum(axis=0)
        impulse += np.linalg.norm(chunk["body_force"], axis=2).sum(axis=0)
        ticks += times.size
    impulse *= dt if dt is not None else 0.0
    total = impulse.sum()
    return {body: {"plan": float(planned[k] / plan_count) if rows[k] >= 0 and plan_count else None,
                   "plant": float(near[k] / ticks) if ticks else None,
                   "impulse_ns": float(impulse[k]),
                   "impulse_share": float(impulse[k] / total) if total > 0.0 else None}
            for k, body in enumerate(BODIES)}


def compare_moments(plant: dict[str, float], plan: dict[str, float]
                    ) -> dict[str, float | None]:
    """Plant against plan, by body (any label; a body one side lacks counts as zero
    there): the cosine of the two moment vectors (1: the same bodies turn and resist
    the object in the same proportions), the plant's net moment over the plan's, and the
    share of the plant's moment (in size) given by bodies the plan has. None where a side
    has no moment."""
    bodies = sorted(set(plant) | set(plan))
    a = np.array([plant.get(body, 0.0) for body in bodies])
    b = np.array([plan.get(body, 0.0) for body in bodies])
    size = float(np.abs(a).sum())
    if size == 0.0 or not b.any():
        return {"body_cosine": None, "net_ratio": None, "modelled_share": None}
    return {"body_cosine": float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))),
            "net_ratio": float(a.sum() / b.sum()) if b.sum() != 0.0 else None,
            "modelled_share": sum(abs(plant.get(body, 0.0)) for body in plan) / size}


def plan_moments(system: System, plans: Iterable[np.ndarray]) -> tuple[np.ndarray, int]:
    """(pairs,): each pair's moment about the object's task axis of the plans' first-step
    forces, at the witness points of the plans' first knots (the model's contacts there),
    averaged over the plans; and how many plans that is (a knot the model cannot
    evaluate, as a diverged run's last, is left out: the run keeps its metrics)."""
    model = ActionModelCQDC(system, crocoddyl.CostModelSum(system.state, system.nu), 0.1, 100.0)
    data = model.createData()
    axis, total, count = system.object_axis, np.zeros(len(system.pair_names)), 0
    for chunk in plans:
        for xs, forces in zip(chunk["xs"], chunk["forces"]):
            try:
                model.calc(data, xs[0], np.zeros(system.nu))
            except ValueError:
                continue
            points = np.array([c.point_object for c in data.contacts])
            total += np.cross(points - system.object_origin(xs[0]), forces[0]) @ axis
            count += 1
    return (total / count if count else total), count


def moment_agreement(system: System, chunks: Iterable[np.ndarray], plans: Iterable[np.ndarray]
                     ) -> dict[str, object]:
    """Each hand body's mean moment on the object about its task axis [N m]: in the plant
    (``body_moment`` of every tick; absent in series recorded before it was) and in the
    plans' first steps (`plan_moments`; None for a body the model does not have), with
    `compare_moments`' figures."""
    moment, ticks = np.zeros(len(BODIES)), 0
    for chunk in chunks:
        if "body_moment" not in chunk.dtype.names:
            return {}
        moment += chunk["body_moment"].sum(axis=0)
        ticks += chunk.size
    planned, count = plan_moments(system, plans)
    if ticks == 0 or count == 0:
        return {}
    rows = system.body_pairs
    plant = {body: float(moment[k] / ticks) for k, body in enumerate(BODIES)}
    plan = {body: float(planned[rows[k]]) for k, body in enumerate(BODIES) if rows[k] >= 0}
    return {"axis": system.object_axis.tolist(), "plant_nm": plant,
            "plan_nm": {body: plan.get(body) for body in BODIES},
            **compare_moments(plant, plan)}


def agreement_figures(metrics: dict[str, object]) -> dict[str, object]:
    """A run's agreement in a few numbers (None where it has none): the median ratios of
    realized to planned rotation and of measured to planned force in contact, the share of
    the planned force out of contact, and the two bodies that gave the object most impulse."""
    agreement = metrics.get("agreement")
    if not agreement:
        return {"rotation_agreement": None, "force_agreement": None,
                "planned_out_of_contact": None, "top_bodies": []}
    bodies = sorted(((values["impulse_share"] or 0.0, body)
                     for body, values in agreement["bodies"].items()), reverse=True)
    return {"rotation_agreement": agreement["motion"]["rotation_ratio"]["median"],
            "force_agreement": agreement["force"]["in_contact_ratio"]["median"],
            "planned_out_of_contact": agreement["force"]["planned_out_of_contact_share"],
            "top_bodies": [(body, share) for share, body in bodies[:2] if share > 0.0]}


def agreement_table(rows: dict[str, dict[str, object]]) -> list[str]:
    """Markdown lines: a row of `agreement_figures` per label."""
    def number(value: object) -> str:
        return "n/a" if value is None else f"{value:.2f}"

    lines = ["| run | plant/plan rotation | measured/planned force | planned force out of "
             "contact | most impulse |", "|---|---|---|---|---|"]
    for label, metrics in rows.items():
        figures = agreement_figures(metrics)
        bodies = ", ".join(f"{body} {100 * share:.0f}%" for body, share in figures["top_bodies"])
        lines.append(f"| {label} | {number(figures['rotation_agreement'])} | "
                     f"{number(figures['force_agreement'])} | "
                     f"{number(figures['planned_out_of_contact'])} | {bodies or 'n/a'} |")
    return lines

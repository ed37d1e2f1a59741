"""A run's metrics as the lines `cqdc run` and `cqdc demo` print."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..control import ContactControllerParams, JointPDParams


def metric_rows(metrics: dict[str, Any]) -> list[tuple[str, str]]:
    """(name, value) of what a run's metrics say, for its task: the rotation speed on the
    yaw task, the goal's orientation and position errors on the goal task."""
    rows = [("status", metrics["status"] + (f": {metrics['reason']}" if metrics["reason"] else ""))]
    if "controller_params" in metrics:
        defaults = asdict(ContactControllerParams())
        changed = {k: v for k, v in metrics["controller_params"].items() if defaults.get(k, v) != v}
        if changed:
            rows.append(("controller settings", ", ".join(f"{k}={v}" for k, v in changed.items())
                         + " (over ContactControllerParams' defaults)"))
    pd = metrics.get("config", {}).get("pd")
    if pd:
        defaults = asdict(JointPDParams())
        changed = {k: v for k, v in pd.items() if defaults.get(k, v) != v}
        if changed:
            rows.append(("joint PD settings", ", ".join(f"{k}={v}" for k, v in changed.items())
                         + " (over JointPDParams' defaults)"))
    if "rotation_speed_rad_s" in metrics and metrics["config"]["task"] == "yaw":
        rows.append(("rotation speed", f"{metrics['rotation_speed_rad_s']:.3f} rad/s "
                                       f"({metrics['rotation_rad']:.2f} rad)"))
    if "avg_slippage" in metrics:
        rows.append(("average slippage", f"{metrics['avg_slippage']:.2e} m^2/s^2"))
        rows.append(("average joint speed", f"{metrics['avg_joint_speed_rad_s']:.3f} rad/s"))
    if "orientation_error_rad" in metrics:
        rows.append(("orientation error", "mean {mean:.3f}, final {final:.3f} rad".format(
            **metrics["orientation_error_rad"])))
        rows.append(("position error", "mean {mean:.4f}, final {final:.4f} m".format(
            **metrics["position_error_m"])))
    if "contact_events" in metrics:
        rows.append(("contact makes/breaks", ", ".join(
            f"{finger} {e['makes']}/{e['breaks']}" for finger, e in metrics["contact_events"].items())))
    if "fingertip_force_n" in metrics:
        rows.append(("fingertip force, planned/measured", ", ".join(
            f"{finger} {f['planned_mean']:.1f}/{f['measured_mean']:.1f} N"
            for finger, f in metrics["fingertip_force_n"].items())))
    rows += agreement_rows(metrics.get("agreement"))
    solve = metrics["mpc_solve_ms"]
    rows.append(("MPC solve", f"p50 {solve['p50']:.2f} ms, p95 {solve['p95']:.2f} ms"))
    if np.isfinite(metrics.get("peak_torque_nm", float("nan"))):
        rows.append(("torque", f"peak {metrics['peak_torque_nm']:.2f} N m, "
                               f"RMS {metrics['rms_torque_nm']:.3f} N m"))
    rows.append(("real-time factor", f"{metrics['realtime_factor']:.2f} (simulated / wall time)"))
    if metrics.get("blas_kernel"):
        rows.append(("BLAS kernel", f"{metrics['blas_kernel']} (runs repeat on the same kernel)"))
    return rows


def _percent(share: float | None) -> str:
    return "-" if share is None else f"{100 * share:.0f}%"


def _quartiles(summary: dict[str, Any], unit: str = "") -> str:
    if not summary.get("samples"):
        return "no samples"
    return (f"median {summary['median']:.2f}{unit} (quartiles {summary['q25']:.2f}-"
            f"{summary['q75']:.2f}, {summary['samples']} samples)")


def agreement_rows(agreement: dict[str, Any] | None) -> list[tuple[str, str]]:
    """Plan against plant: motion and force ratios, and the bodies that gave the object most
    of its impulse with their share of time in contact in the plan and the plant."""
    if not agreement:
        return []
    motion, force = agreement["motion"], agreement["force"]
    rows = [("plant/plan rotation", _quartiles(motion["rotation_ratio"]))]
    if "position_ratio" in motion:
        rows.append(("plant/plan translation", _quartiles(motion["position_ratio"])))
    rows.append(("rotation direction error", _quartiles(motion["rotation_angle_rad"], " rad")))
    rows.append(("measured/planned force", _quartiles(force["in_contact_ratio"])
                 + " in contact"))
    if "in_contact_reference_ratio" in force:
        rows.append(("measured/asked force", _quartiles(force["in_contact_reference_ratio"])
                     + " in contact (the controller's references)"))
    if force["planned_out_of_contact_share"] is not None:
        rows.append(("planned force out of contact",
                     f"{100 * force['planned_out_of_contact_share']:.0f}% of the planned "
                     f"(measured below {force['contact_threshold_n']:.2f} N)"))
    gap = force.get("planned_across_gap", {})
    if gap.get("share") is not None:
        rows.append(("planned force across a gap",
                     f"{100 * gap['share']:.0f}% of the plans' first-step force at "
                     f"phi > {1e3 * gap['gap_m']:.0f} mm in the model"))
    bodies = sorted(((v["impulse_share"] or 0.0, name, v) for name, v in agreement["bodies"].items()),
                    reverse=True)
    top = [f"{name} {100 * share:.0f}% (in contact: plan {_percent(v['plan'])}, "
           f"plant {_percent(v['plant'])})" for share, name, v in bodies[:4] if share > 0.0]
    if top:
        rows.append(("impulse on the object", ", ".join(top)))
    moments = agreement.get("moments") or {}
    if moments.get("body_cosine") is not None:
        plant, plan = moments["plant_nm"], moments["plan_nm"]
        unmodelled = sorted(((abs(m), body) for body, m in plant.items()
                             if plan.get(body) is None and m != 0.0), reverse=True)
        rest = ", ".join(f"{body} {1e3 * plant[body]:+.2f}" for _, body in unmodelled[:2])
        rows.append(("moments about the object's axis",
                     f"net plant {1e3 * sum(plant.values()):+.2f} / plan "
                     f"{1e3 * sum(m for m in plan.values() if m is not None):+.2f} mN m, "
                     f"cosine by body {moments['body_cosine']:.2f}, the model's bodies "
                     f"{100 * moments['modelled_share']:.0f}% of the plant's"
                     + (f" (others: {rest} mN m)" if rest else "")))
    return rows


def print_metrics(metrics: dict[str, Any], out: Path) -> None:
    """The metrics, one aligned row each, and what was written."""
    rows = metric_rows(metrics)
    width = max(len(name) for name, _ in rows)
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")
    print(f"wrote {out}/ (metrics.json, timeseries.npy, plans.npy)")

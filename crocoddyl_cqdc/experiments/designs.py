"""The plan-plant designs compared for issue 29, by name: what each changes of a run.

A design is a set of changes to a `RunConfig` (the MPC's settings, the
contact controller's, the joint PD's), the same for every system: a design
that needs a per-object setting is not one. `configure(design, config)`
applies it; `compare` runs designs over systems, tasks and seeds and writes
one JSON line per run as it goes (see ``scripts/compare_designs.py``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..control.params import PRINTED_FORM, ContactControllerParams
from ..control.pd import JointPDParams
from ..loop import MPC_PERIOD
from ..sim.engines import ENGINES
from ..systems import SPECS
from ..systems.allegro import TORQUE_LIMIT
from .run import RunConfig, execute, with_fields


@dataclass(frozen=True)
class Design:
    """Changes to a run: ``mpc`` fields of the system's `MPCConfig`, the contact
    controller's settings (None: the system's) and ``contact_changes`` fields over them,
    the joint PD's, the hand bodies the model pairs with the object (None: the run's)."""

    summary: str
    mpc: dict[str, Any] = field(default_factory=dict)
    contact: Any = None
    contact_changes: dict[str, Any] = field(default_factory=dict)
    pd: JointPDParams = JointPDParams()
    contacts: str | None = None


TACTILE_PD = JointPDParams(prediction="tactile", dynamics="model")
STICKING_PD = JointPDParams(prediction="tactile", dynamics="model", stick=True)
"""The tactile PD with felt fingertips held across their force too (they stick)."""
COULOMB_PD = JointPDParams(prediction="tactile", dynamics="model", stick="coulomb")
"""The tactile PD with felt fingertips held inside their friction cones (they slide beyond)."""
NO_SATURATION = {"actuator_limit": float("inf")}
"""The designs measured before `MPCConfig.actuator_limit` became the default (the joint
springs saturating at the hand's torque limit) keep their runs reproducible by name: they
pin it off."""
NO_LIMITS = {"joint_limits": False, **NO_SATURATION}
"""The designs measured before `MPCConfig.joint_limits` became the default pin it off too."""
SATURATED = {"actuator_limit": TORQUE_LIMIT}
"""The saturated springs (the default since), pinned so that those designs keep their runs
if the default changes."""
VALVE_CONTACT = SPECS["rotz_valve"].contact
"""The valve's own contact-controller settings (its scene's ``[contact]``: the q_d set-point
anchored to the plan, no feed-forward, 0.05 rad offsets)."""

SHARP_COULOMB = {"coulomb_iterations": 3, "kappa": 1e4, "derivative_kappa": 100.0}
"""The step at kappa 1e4 under Coulomb's law (3 iterations), the derivatives the smoothed
convex step's at kappa 100."""
VALVE_CONTACT_003 = replace(VALVE_CONTACT, max_offset=0.03)
"""The valve's contact-controller settings with q_d within 0.03 rad of q."""

DESIGNS: dict[str, Design] = {
    "default": Design("the package's defaults (joint limits in every step's input bounds, "
                      "the joint springs saturating at the hand's torque limit)"),
    "shared_contact": Design("the defaults before the springs saturated, and the contact "
                             "controller's default settings on every system (the valve's own "
                             "left out)",
                             mpc=dict(NO_SATURATION), contact=ContactControllerParams()),
    "valve_contact": Design("the defaults before the springs saturated, and the valve's "
                            "contact-controller settings on every system",
                            mpc=dict(NO_SATURATION), contact=VALVE_CONTACT),
    **{f"valve_contact_{offset:g}": Design(
        f"valve_contact with q_d within {offset:g} rad of q ({offset * 200:g} N m of spring)",
        mpc=dict(NO_SATURATION), contact=replace(VALVE_CONTACT, max_offset=offset))
       for offset in (0.01, 0.02)},
    "today": Design("the defaults before issue 29 (no joint limits)", mpc=dict(NO_LIMITS)),
    "torque_plan": Design("MPC penalizes planned joint torques beyond the hand's limit",
                          mpc={**NO_LIMITS, "torque_weight": 10.0}),
    "printed": Design("contact controller as eq. 23 is printed", mpc=dict(NO_LIMITS),
                      contact=PRINTED_FORM),
    "tactile_pd": Design("joint PD blocks sensed fingertips; hand model dynamics",
                         mpc=dict(NO_LIMITS), pd=TACTILE_PD),
    "torque_plan+tactile_pd": Design("torque_plan and tactile_pd",
                                     mpc={**NO_LIMITS, "torque_weight": 10.0}, pd=TACTILE_PD),
    "torque_plan+printed+tactile_pd": Design("torque_plan, printed and tactile_pd",
                                             mpc={**NO_LIMITS, "torque_weight": 10.0},
                                             contact=PRINTED_FORM, pd=TACTILE_PD),
    "no_gap_friction": Design("the model has no friction at pairs more than 1 mm apart",
                              mpc={**NO_LIMITS, "friction_distance": 1e-3}),
    "no_gap_friction+tactile_pd": Design("no_gap_friction and tactile_pd",
                                         mpc={**NO_LIMITS, "friction_distance": 1e-3},
                                         pd=TACTILE_PD),
    "no_gap_friction+torque_plan+tactile_pd": Design(
        "no_gap_friction, torque_plan and tactile_pd",
        mpc={**NO_LIMITS, "friction_distance": 1e-3, "torque_weight": 10.0}, pd=TACTILE_PD),
    "sharp_rollout": Design("plan steps at kappa 1e4 without friction beyond 1 mm; derivatives "
                            "of the smoothed model (kappa 100, friction everywhere)",
                            mpc={**NO_LIMITS, "kappa": 1e4, "friction_distance": 1e-3,
                                 "derivative_kappa": 100.0}),
    "sharp_rollout+tactile_pd": Design("sharp_rollout and tactile_pd",
                                       mpc={**NO_LIMITS, "kappa": 1e4, "friction_distance": 1e-3,
                                            "derivative_kappa": 100.0}, pd=TACTILE_PD),
    "joint_limits": Design("each step's inputs keep q + u within the hand's joint limits "
                           "(a default since issue 29's measurements; springs unsaturated)",
                           mpc={"joint_limits": True, **NO_SATURATION}),
    "joint_limits+tactile_pd": Design("joint_limits and tactile_pd",
                                      mpc={"joint_limits": True, **NO_SATURATION},
                                      pd=TACTILE_PD),
    "joint_limits+sharp_rollout": Design("joint_limits and sharp_rollout",
                                         mpc={"joint_limits": True, **NO_SATURATION,
                                              "kappa": 1e4,
                                              "friction_distance": 1e-3,
                                              "derivative_kappa": 100.0}),
    "joint_limit_cost": Design("joint_limits, and every node's hand joints beyond their limits "
                               "penalized (weight 1e3)", mpc={"joint_limit_weight": 1e3, **NO_SATURATION}),
    "calibrated_rotz_sphere": Design(
        "the model's K_r, mu and kappa fitted to rotz_sphere's PyBullet steps (docs/data/"
        "calibration_rotz_sphere_unsaturated.json, springs unsaturated; a per-system fit, measured "
        "on rotz_sphere only)",
        mpc={"stiffness": 61.12, "friction": 0.0513, "kappa": 49.39, **NO_SATURATION}),
    "th_stop2000": Design("the defaults with a free object's second BoxDDP iteration skipped "
                          "below a stopping criterion of 2000 (the scene's 500)",
                          mpc={"th_stop": 2000.0, **NO_SATURATION}),
    "saturated": Design("the model's joint springs saturate at the hand's torque limit "
                        "(`MPCConfig.actuator_limit` 0.7 N m): plans ask no joint for more",
                        mpc=dict(SATURATED)),
    "saturated+tactile_pd": Design("saturated and tactile_pd",
                                   mpc=dict(SATURATED), pd=TACTILE_PD),
    "saturated+shared_contact": Design("saturated, and the contact controller's default "
                                       "settings on every system (the valve's own left out)",
                                       mpc=dict(SATURATED),
                                       contact=ContactControllerParams()),
    "saturated+valve_contact": Design("saturated, and the valve's contact-controller settings "
                                      "on every system",
                                      mpc=dict(SATURATED), contact=VALVE_CONTACT),
    **{f"saturated+valve_contact_{offset:g}": Design(
        f"saturated+valve_contact with q_d within {offset:g} rad of q",
        mpc=dict(SATURATED), contact=replace(VALVE_CONTACT, max_offset=offset))
       for offset in (0.01, 0.015, 0.02)},
    "saturated+valve_contact_free": Design(
        "saturated+valve_contact without the anchor (q_d starts from the previous one)",
        mpc=dict(SATURATED), contact=replace(VALVE_CONTACT, qd_anchor=False)),
    "saturated+setpoint": Design("saturated, q_d's reference the planned set-point, no "
                                 "feed-forward, the default offsets (torque_limit / kp)",
                                 mpc=dict(SATURATED),
                                 contact=ContactControllerParams(qd_reference="setpoint",
                                                                 feedforward=False)),
    "saturated+setpoint_anchor": Design("saturated+setpoint with q_d anchored to the plan",
                                        mpc=dict(SATURATED),
                                        contact=replace(VALVE_CONTACT, max_offset=None)),
    "saturated+anchor": Design("saturated, q_d anchored to each new plan (the default "
                               "reference and feed-forward)", mpc=dict(SATURATED),
                               contact=ContactControllerParams(qd_anchor=True)),
    "saturated+w_F1e-2": Design("saturated, the contact controller's w_F at 1e-2",
                                mpc=dict(SATURATED), contact=ContactControllerParams(w_F=1e-2)),
    "saturated+sharp_rollout": Design("saturated and sharp_rollout",
                                      mpc={**SATURATED, "kappa": 1e4, "friction_distance": 1e-3,
                                           "derivative_kappa": 100.0}),
    "saturated+no_gap_friction": Design("saturated and no_gap_friction",
                                        mpc={**SATURATED, "friction_distance": 1e-3}),
    "saturated+th_stop2000": Design("saturated, and a free object's second BoxDDP iteration "
                                    "skipped below a stopping criterion of 2000 (the scene's "
                                    "500): the speed floor's trade",
                                    mpc={**SATURATED, "th_stop": 2000.0}),
    "touch": Design("the controllers' knots with every force-carrying fingertip moved onto the "
                    "object by the distance the relaxed step leaves it at",
                    mpc={"touch_references": True}),
    "whole_hand": Design("the whole-hand model (palm and every link paired with the object)",
                         contacts="whole_hand"),
    "whole_hand+touch": Design("whole_hand and touch", mpc={"touch_references": True},
                               contacts="whole_hand"),
    "whole_hand+touch+valve_contact": Design("whole_hand+touch, and the valve's contact-"
                                             "controller settings on every system",
                                             mpc={"touch_references": True},
                                             contacts="whole_hand", contact=VALVE_CONTACT),
    "whole_hand+touch+tactile_pd": Design("whole_hand+touch, and the joint PD's tactile "
                                          "prediction with the hand's own model",
                                          mpc={"touch_references": True},
                                          contacts="whole_hand", pd=TACTILE_PD),
    "coulomb": Design("every step re-solved 3 times with each sliding pair's gap shifted by "
                      "its boundary layer mu h |v_t| (Coulomb's law: sliding pairs touch)",
                      mpc={"coulomb_iterations": 3}),
    "whole_hand+coulomb": Design("whole_hand and coulomb", mpc={"coulomb_iterations": 3},
                                 contacts="whole_hand"),
    "coulomb+valve_contact": Design("coulomb, and the valve's contact-controller settings on "
                                    "every system", mpc={"coulomb_iterations": 3},
                                    contact=VALVE_CONTACT),
    **{f"coulomb+valve_contact_{offset:g}": Design(
        f"coulomb+valve_contact with q_d within {offset:g} rad of q ({offset * 200:g} N m of "
        "spring)", mpc={"coulomb_iterations": 3},
        contact=replace(VALVE_CONTACT, max_offset=offset))
       for offset in (0.01, 0.02, 0.03)},
    "sharp_coulomb": Design("coulomb with the step at kappa 1e4 and the derivatives of the "
                            "smoothed convex step at kappa 100", mpc=SHARP_COULOMB),
    "sharp_coulomb+valve_contact_0.03": Design(
        "sharp_coulomb, and coulomb+valve_contact_0.03's contact-controller settings",
        mpc=SHARP_COULOMB, contact=VALVE_CONTACT_003),
    "whole_hand+sharp_coulomb+valve_contact_0.03": Design(
        "sharp_coulomb+valve_contact_0.03 with the whole hand in the model",
        mpc=SHARP_COULOMB, contact=VALVE_CONTACT_003, contacts="whole_hand"),
    "whole_hand+sharp_coulomb+valve_contact_0.03+tactile_pd": Design(
        "whole_hand+sharp_coulomb+valve_contact_0.03 with the joint PD keeping fingertips the "
        "tactile sensors feel on the object (the hand's own model for its dynamics)",
        mpc=SHARP_COULOMB, contact=VALVE_CONTACT_003, contacts="whole_hand", pd=TACTILE_PD),
    "whole_hand+coulomb+valve_contact": Design("whole_hand+coulomb, and the valve's contact-"
                                               "controller settings on every system",
                                               mpc={"coulomb_iterations": 3},
                                               contacts="whole_hand", contact=VALVE_CONTACT),
    "net_wrench": Design("the contact controller's force references the least forces in "
                         "friction cones with the plan's net generalized force on the object "
                         "(its internal squeeze dropped), over each system's settings",
                         contact_changes={"force_reference": "net_wrench"}),
    "net_wrench+tactile_pd": Design("net_wrench, and the joint PD's tactile prediction with "
                                    "the hand's own model (the references delivered)",
                                    contact_changes={"force_reference": "net_wrench"},
                                    pd=TACTILE_PD),
    "touch+net_wrench": Design("touch and net_wrench: the controllers' knots on the object, "
                               "the force references without the plan's squeeze",
                               mpc={"touch_references": True},
                               contact_changes={"force_reference": "net_wrench"}),
    "saturated+sticking_pd": Design("saturated, and the tactile PD holding felt fingertips "
                                    "across their force too: the tangential force asked of "
                                    "them delivered", mpc=dict(SATURATED), pd=STICKING_PD),
    "saturated+coulomb_pd": Design("saturated, and the tactile PD holding felt fingertips "
                                   "inside their friction cones: the tangential force asked "
                                   "of them delivered up to mu times the normal",
                                   mpc=dict(SATURATED), pd=COULOMB_PD),
    "saturated+coulomb_pd+shared_contact": Design(
        "saturated+coulomb_pd, and the contact controller's default settings on every system "
        "(the valve's own left out)", mpc=dict(SATURATED), pd=COULOMB_PD,
        contact=ContactControllerParams()),
    "whole_hand+saturated+coulomb_pd+shared_contact": Design(
        "saturated+coulomb_pd+shared_contact with the whole hand in the model: the links the "
        "plant's object meets are planned with", mpc=dict(SATURATED), pd=COULOMB_PD,
        contact=ContactControllerParams(), contacts="whole_hand"),
    "saturated+coulomb_pd+valve_contact": Design(
        "saturated+coulomb_pd, and the valve's contact-controller settings on every system",
        mpc=dict(SATURATED), pd=COULOMB_PD, contact=VALVE_CONTACT),
    "saturated+coulomb_pd+net_wrench": Design(
        "saturated+coulomb_pd, and the contact controller's force references the least forces "
        "in the friction cones with the plan's net wrench", mpc=dict(SATURATED), pd=COULOMB_PD,
        contact_changes={"force_reference": "net_wrench"}),
    "saturated+frictionless_table": Design(
        "saturated, and the model's table frictionless: no plan balances the fingertips' "
        "forces by the table's friction, which the hand neither controls nor senses",
        mpc={**SATURATED, "environment_friction": False}),
    "saturated+coulomb_pd+frictionless_table": Design(
        "saturated+coulomb_pd and saturated+frictionless_table",
        mpc={**SATURATED, "environment_friction": False}, pd=COULOMB_PD),
    "saturated+printed": Design("saturated, and the contact controller as eq. 23 is printed",
                                mpc=dict(SATURATED), contact=PRINTED_FORM),
    "kappa1e4": Design("the MPC at kappa 1e4", mpc={**NO_LIMITS, "kappa": 1e4}),
    "short_steps": Design("MPC steps of h = 0.05 s (the relaxation's boundary layer mu h |v_t| "
                          "halved), horizon 0.5 s", mpc={**NO_LIMITS, "h": 0.05}),
    "short_steps+sharp_rollout": Design("short_steps and sharp_rollout",
                                        mpc={**NO_LIMITS, "h": 0.05, "kappa": 1e4,
                                             "friction_distance": 1e-3,
                                             "derivative_kappa": 100.0}),
}


def configure(design: Design, config: RunConfig) -> RunConfig:
    """``config`` with ``design``'s changes (on the contact controller only where it runs; the
    joint PD's only where the design has its own)."""
    mpc = replace(config.mpc_config(), **design.mpc) if design.mpc else config.mpc
    contact = design.contact if config.controller == "contact" else None
    if design.contact_changes and config.controller == "contact":
        base = contact if contact is not None else config.contact_params()
        contact = with_fields(base, design.contact_changes)
    return replace(config, mpc=mpc, contact=contact if contact is not None else config.contact,
                   pd=design.pd if design.pd != JointPDParams() else config.pd,
                   contacts=design.contacts or config.contacts)


def summary(metrics: dict[str, Any]) -> dict[str, Any]:
    """The numbers a design is judged by, from one run's metrics."""
    agreement = metrics.get("agreement", {})
    motion, force = agreement.get("motion", {}), agreement.get("force", {})
    forces = metrics.get("fingertip_force_n", {})
    row = {"status": metrics["status"], "rotation_speed": metrics.get("rotation_speed_rad_s"),
           "rotation": metrics.get("rotation_rad"), "slippage": metrics.get("avg_slippage"),
           "joint_speed": metrics.get("avg_joint_speed_rad_s"),
           "rotation_ratio": motion.get("rotation_ratio", {}).get("median"),
           "position_ratio": motion.get("position_ratio", {}).get("median"),
           "direction_error": motion.get("rotation_angle_rad", {}).get("median"),
           "force_ratio": force.get("in_contact_ratio", {}).get("median"),
           "reference_force_ratio": force.get("in_contact_reference_ratio", {}).get("median"),
           "tangential_force_ratio": force.get("in_contact_tangential_ratio", {}).get("median"),
           "planned_out_of_contact_share": force.get("planned_out_of_contact_share"),
           "planned_across_gap_share": force.get("planned_across_gap", {}).get("share"),
           "planned_force": sum(v["planned_mean"] for v in forces.values()),
           "measured_force": sum(v["measured_mean"] for v in forces.values()),
           "moment_cosine": agreement.get("moments", {}).get("body_cosine"),
           "net_moment_ratio": agreement.get("moments", {}).get("net_ratio")}
    for name in ("orientation_error_rad", "position_error_m"):
        if name in metrics:
            row[name] = metrics[name]["final"]
    return row


def _run_key(entry: dict[str, Any]) -> str:
    """What makes a line of `compare` the same run: design, system, task, seed and the
    changes over the design (a run with other changes is another run)."""
    return json.dumps({name: entry.get(name) for name in
                       ("design", "system", "task", "seed", "mpc_period", "mpc_changes",
                        "plant_changes")}, sort_keys=True)


def compare(designs: Iterable[str], configs: Iterable[RunConfig], out: Path,
            mpc: dict[str, Any] | None = None, plant: dict[str, Any] | None = None) -> None:
    """Run every design on every config; append one JSON line per run to ``out`` as it goes
    (a run already in ``out`` with the same changes is skipped, so an interrupted
    comparison resumes). ``mpc``:
    `MPCConfig` fields set over each design's; ``plant``: fields of the run's torque plant's
    settings (each recorded in every line, as ``mpc_changes`` and ``plant_changes``; a
    config's replanning period other than 20 Hz as ``mpc_period``)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out.exists():
        done = {_run_key(json.loads(line)) for line in out.read_text().splitlines()}
    for name in designs:
        for config in configs:
            changes = {**({"mpc_period": config.mpc_period}
                          if config.mpc_period != MPC_PERIOD else {}),
                       **({"mpc_changes": mpc} if mpc else {}),
                       **({"plant_changes": plant} if plant else {})}
            key = _run_key({"design": name, "system": config.system, "task": config.task,
                            "seed": config.seed, **json.loads(json.dumps(changes))})
            if key in done:
                continue
            run = configure(DESIGNS[name], config)
            if mpc:
                run = replace(run, mpc=replace(run.mpc_config(), **mpc))
            if plant:
                run = replace(run, **{ENGINES[run.plant].settings:
                                      replace(run.plant_settings(), **plant)})
            metrics = execute(run)
            entry = {"design": name, "system": config.system, "task": config.task,
                     "seed": config.seed, "duration": config.duration, **changes,
                     **summary(metrics)}
            with out.open("a") as stream:
                stream.write(json.dumps(entry) + "\n")

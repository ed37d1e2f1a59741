"""`ContactControllerParams`: the contact controller's parameters, as one typed value.

A leaf module, so that a scene specification can hold its system's
controller settings (`SceneSpec.contact`). docs/results.md and docs/plan-plant.md
give the measurements behind the defaults that differ from the authors'.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from ..systems.allegro import CONTACT_DISTANCE, JOINT_DAMPING, JOINT_STIFFNESS, TORQUE_LIMIT

CONTROL_DT = 0.01
"""The low-level controllers' step [s]: the paper's 100 Hz."""


@dataclass(frozen=True)
class ContactControllerParams:
    """Parameters of `ContactController` (eqs. 10-24); the authors' values where
    they give one, else the hand's (`allegro`) or a measured choice."""

    sigma: float = 1e-3
    """Smoothing length of the compliant contact model, eq. 10 [m]."""
    k: float = 1e6
    """Stiffness of the compliant model, eq. 10 [N/m]: PyBullet's contact is rigid next to
    the joint spring (the authors' 500 is for Drake's soft contact)."""
    v_d: float = 0.1
    """Dissipation velocity of d_n, eq. 10 [m/s]."""
    kp: float = JOINT_STIFFNESS
    """Joint stiffness K_r = kp I of eqs. 15-22 [N m/rad]: the model's, so a set-point offset
    gives the torque the MPC planned with."""
    kd: float = JOINT_DAMPING
    """Joint damping D_r = kd I of eqs. 15-22 [N m s/rad]; the joint PD uses the same."""
    dt: float = CONTROL_DT
    """Controller step [s]."""
    horizon: int = 5
    """Steps of the linear MPC, eq. 23."""
    w_q: float = 1e-3
    """Weight on q - qbar [1/rad^2]."""
    w_qd: float = 0.5
    """Weight on q_d - qbar_d [1/rad^2]."""
    w_F: float = 1e-4
    """Weight on F - Fbar per fingertip in contact [1/N^2]: with a rigid contact, 1 N of
    force error costs as much as 0.014 rad of set-point error (the authors' 1.0 suits k = 500)."""
    w_u: float = 0.5
    """Weight on u~ - ubar [s^2/rad^2]; positive, as the LQ problem needs."""
    terminal_scale: float = 1.0
    """Terminal weights = this times the running ones."""
    contact_distance: float = CONTACT_DISTANCE
    """A fingertip is in contact when phi < this [m]."""
    rcond: float = 1e-9
    """Relative eigenvalue cutoff of the pseudo-inverse of K_o (eq. 13)."""
    discretization: Literal["exact", "euler"] = "exact"
    """Discretization of the q row (eq. 21): zero-order hold, or explicit Euler."""
    qd_reference: Literal["setpoint", "planned"] = "planned"
    """Reference of q_d: the planned joints X*, or the planned set-point X* + spring offset
    (which holds the planned squeeze itself, so use it without the feed-forward)."""
    qd_anchor: bool = False
    """Start q_d on each new plan's reference (within ``max_offset`` of q): q_d then follows
    the set-point's steps between plans instead of lagging them."""
    feedforward: bool = True
    """Add eq. 24's feed-forward tau_ff = Jc' Fbar to the PD, and model it in the q row."""
    max_rate: float = 10.0
    """Clamp on |qdot_d| per joint [rad/s], a safety net."""
    max_offset: float | None = None
    """Anti-windup: q_d stays within q +- this [rad]; None: ``torque_limit / kp``, the largest
    offset whose torque the actuator delivers (0.05 without a torque limit)."""
    torque_limit: float | None = TORQUE_LIMIT
    """The actuators' limit per joint [N m] that the force references are scaled to (None:
    no limit); set it to the plant's."""
    u_reference: Literal["plan_rate", "input"] = "plan_rate"
    """Reference of u~ = qdot_d: the rate of ``qbar_d`` (default), or the plan's input U*/h
    (eq. 23 as printed)."""
    windup: Literal["offset", "torque"] = "offset"
    """Anti-windup: q_d within ``max_offset`` of q (default), or the commanded torque
    ``kp (q_d - q) + tau_ff`` within the torque limit (q_d otherwise free)."""
    force_scaling: Literal["per_finger", "common"] = "per_finger"
    """How planned forces beyond the torque limit are scaled: each finger on its own
    (default), or one factor for all fingers, which keeps the plan's net wrench direction."""
    force_reference: Literal["plan", "net_wrench"] = "plan"
    """Fbar: the plan's fingertip forces (default), or the least forces in friction cones
    that give the object the same generalized force from the same fingertips
    (`net_wrench.net_wrench_forces`: the plan's internal squeeze dropped)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _CHOICES:
                valid = _CHOICES[f.name]
                if value not in valid:
                    raise ValueError(f"ContactControllerParams.{f.name} must be one of "
                                     f"{', '.join(valid)}, got {value!r}")
            elif f.name in ("qd_anchor", "feedforward"):
                if not isinstance(value, (bool, np.bool_)):
                    raise ValueError(f"ContactControllerParams.{f.name} must be true or false, "
                                     f"got {value!r}")
            elif f.name == "horizon":
                if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                    raise ValueError(f"ContactControllerParams.horizon must be an integer >= 1, "
                                     f"got {value!r}")
            elif not (value is None and f.name in ("max_offset", "torque_limit")):
                _check_number(f.name, value, positive=f.name not in _NON_NEGATIVE)


_NON_NEGATIVE = ("w_q", "w_qd", "w_F", "terminal_scale")
_CHOICES = {"discretization": ("exact", "euler"), "qd_reference": ("setpoint", "planned"),
            "u_reference": ("plan_rate", "input"), "windup": ("offset", "torque"),
            "force_scaling": ("per_finger", "common"), "force_reference": ("plan", "net_wrench")}

def _check_number(name: str, value: object, positive: bool) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"ContactControllerParams.{name} must be a number, got {value!r}")
    if not (np.isfinite(value) and (value > 0.0 if positive else value >= 0.0)):
        need = "positive" if positive else ">= 0"
        raise ValueError(f"ContactControllerParams.{name} must be {need} and finite, got {value!r}")


PRINTED_FORM = ContactControllerParams(w_qd=0.0, u_reference="input", windup="torque",
                                       force_scaling="common", w_F=1e-2)
"""Eq. 23 as the paper prints it: W_x on q only (``w_qd`` 0), u~'s reference from U*
(``u_reference="input"``), no clamp of q_d to q (the anti-windup bounds the torque
instead), the feed-forward modelled in the q row, force references scaled by one common
factor; ``w_F`` 1e-2 against ``w_u`` 0.5 (measured in docs/plan-plant.md)."""

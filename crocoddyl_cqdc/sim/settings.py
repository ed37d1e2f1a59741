"""`PyBulletSettings`: every physical and solver setting of the PyBullet plant.

Apart from `crocoddyl_cqdc.sim.bullet` so that a run's settings can be checked
without importing pybullet (which prints its build time on import).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..systems.allegro import TORQUE_LIMIT


@dataclass(frozen=True)
class PyBulletSettings:
    """Every physical and solver setting of the PyBullet plant, in one place.

    Time stepping and solver
        ``time_step`` 1e-3 s (the paper's simulation step), no substeps
        (contact forces stay per-step and exact); ``solver_iterations`` 100
        (PyBullet's default is 50: more iterations make the per-contact
        forces of a multi-finger grasp converge);
        ``erp``/``contact_erp``/``friction_erp`` PyBullet's defaults (0.2),
        set explicitly; ``deterministic_pairs`` sorts overlapping pairs so a
        run is reproducible.
    Contact
        ``friction`` mu of every contact with the object (None: the model's,
        ``system.friction``; the object carries mu, the hand and the table 1:
        PyBullet multiplies them); no rolling/spinning friction (the model has none);
        ``cone_friction`` True: PyBullet's cone friction matches the model's
        Lorentz cone ||f_t|| <= mu f_n (the pyramid approximation would
        allow up to sqrt(2) mu diagonally); ``restitution`` 0 (the model is
        inelastic); ``self_collision`` fingers against each other (never the
        palm against the fingers, which overlap at q = 0).
    Object
        ``hinge_damping`` None: the scene's (`JointSpec.damping`; the paper's
        objects' 0.01 N m s/rad = M_o / h with M_o = 1e-3 kg m^2 and h = 0.1 s,
        the viscous resistance of the model's quasi-dynamic object,
        (M_o / h) v = tau), and for a scene that gives none M_o from the
        system and h from its MPC (``system.spec.mpc.h``); a number overrides
        the scene's. The object's mass and inertia are the model's, times
        ``object_mass_scale`` (1; robustness runs halve and double it).
        ``free_object_damping`` for the free sphere: PyBullet's link damping
        (force -m d v (1 + |v|), torque -I d w (1 + |w|)) with d = 10 1/s =
        1 / h, the same quasi-dynamic resistance as the model's M_o / h; the
        paper's authors also damped the free object. Set 0 for an undamped
        object.
    Hand
        ``torque_limit`` per joint: the real Allegro's (`allegro.TORQUE_LIMIT`);
        ``joint_damping`` 0 (the controller provides damping; the URDF's
        damping chatters at 1 kHz).
    Sensing and safety
        ``tactile_noise`` 0 N (ideal sensors by default; a Gaussian sigma per
        component, seeded); ``object_distance_bound`` 0.1 m from the
        object's start, ``joint_limit_margin`` 0.2 rad beyond a joint's
        limits and ``max_joint_speed`` 100 rad/s: beyond them
        `divergence` reports.
    """

    time_step: float = 1e-3
    solver_iterations: int = 100
    erp: float = 0.2
    contact_erp: float = 0.2
    friction_erp: float = 0.2
    deterministic_pairs: bool = True
    friction: float | None = None
    cone_friction: bool = True
    restitution: float = 0.0
    self_collision: bool = True
    hinge_damping: float | None = None
    free_object_damping: float = 10.0
    object_mass_scale: float = 1.0
    torque_limit: float = TORQUE_LIMIT
    joint_damping: float = 0.0
    tactile_noise: float = 0.0
    object_distance_bound: float = 0.1
    joint_limit_margin: float = 0.2
    max_joint_speed: float = 100.0

    def __post_init__(self) -> None:
        positive = ("time_step", "object_mass_scale", "torque_limit",
                    "object_distance_bound", "max_joint_speed")
        non_negative = ("erp", "contact_erp", "friction_erp", "restitution",
                        "free_object_damping", "joint_damping", "tactile_noise",
                        "joint_limit_margin")
        optional = tuple(name for name in ("hinge_damping", "friction")
                         if getattr(self, name) is not None)
        for name in positive + non_negative + optional:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ValueError(f"PyBulletSettings.{name} must be a number, got {value!r}")
            low_ok = value > 0.0 if name in positive + ("friction",) else value >= 0.0
            if not (np.isfinite(value) and low_ok):
                need = "positive" if name in positive + ("friction",) else ">= 0"
                raise ValueError(f"PyBulletSettings.{name} must be {need} and finite, got {value}")
        if not isinstance(self.solver_iterations, (int, np.integer)) or self.solver_iterations < 1:
            raise ValueError("PyBulletSettings.solver_iterations must be an integer >= 1, "
                             f"got {self.solver_iterations}")

"""The settings of the torque plants: `PyBulletSettings`, `MuJoCoSettings` and `DrakeSettings`.

Apart from the engines' modules so that a run's settings can be checked
without importing the engine (pybullet prints its build time on import;
MuJoCo and Drake are optional extras).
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
        ``friction`` mu of every contact with the object (None: the scene's,
        ``SceneSpec.friction``; the object carries mu, the hand and the table 1:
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


def _check_numbers(owner: str, settings: object, positive: tuple[str, ...],
                   non_negative: tuple[str, ...]) -> None:
    """A ValueError naming the first field that is no finite number of the required sign."""
    for name in positive + non_negative:
        value = getattr(settings, name)
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"{owner}.{name} must be a number, got {value!r}")
        if not (np.isfinite(value) and (value > 0.0 if name in positive else value >= 0.0)):
            need = "positive" if name in positive else ">= 0"
            raise ValueError(f"{owner}.{name} must be {need} and finite, got {value}")


@dataclass(frozen=True)
class MuJoCoSettings:
    """Every physical and solver setting of the MuJoCo plant, in one place.

    Time stepping and solver
        ``time_step`` 1e-3 s (the paper's simulation step, as PyBullet's);
        ``integrator`` "implicitfast" (joint and object damping integrated
        implicitly: stable at any damping); ``solver`` "Newton" with
        ``solver_iterations`` 100 and ``solver_tolerance`` 1e-10, so the
        per-contact forces of a multi-finger grasp converge (MuJoCo's
        defaults stop at 1e-8).
    Contact (MuJoCo's own soft contact)
        ``friction`` mu of every contact with the object (None: the scene's,
        ``SceneSpec.friction``); the object's geometry has the higher priority,
        so its mu and condim 3 (no torsional or rolling friction, as in the
        model) decide each of its contacts; ``cone`` "elliptic", MuJoCo's
        exact cone ||f_t|| <= mu f_n (the model's Lorentz cone; "pyramidal"
        allows up to sqrt(2) mu diagonally); ``impratio`` 1 (MuJoCo's
        default: friction as soft as the normal); ``solref`` (time constant
        5 ms, damping ratio 1): 16 times MuJoCo's default stiffness (20 ms),
        so a squeezed sphere sinks 16 times less into a fingertip (MuJoCo's
        floor is 2 time steps: validated);
        ``solimp`` MuJoCo's defaults (0.9, 0.95, 0.001 m, 0.5, 2);
        ``self_collision`` fingers against each other (never a body against
        its ancestors, so not the palm against the fingers, as in PyBullet).
    Object
        ``hinge_damping`` None: the scene's (`System.hinge_damping`), as
        `PyBulletSettings.hinge_damping`;
        ``free_object_damping`` d = 10 1/s: the free object's damping is
        m d on its translation and I d on its rotation, PyBullet's linear
        damping term (PyBullet adds a quadratic one, 10 % at 0.1 m/s);
        ``object_mass_scale`` 1 (robustness runs halve and double it).
    Hand
        ``torque_limit`` per joint: the real Allegro's (`allegro.TORQUE_LIMIT`),
        also the motors' ``ctrlrange``; ``joint_damping`` 0 and no joint
        friction loss (the URDF's 3 N m s/rad and 10 N m are no motor's: the
        controller provides damping, as on PyBullet).
    Sensing and safety
        ``tactile_noise``, ``object_distance_bound``, ``joint_limit_margin``
        and ``max_joint_speed`` as `PyBulletSettings`' (the same divergence
        reasons).
    """

    time_step: float = 1e-3
    integrator: str = "implicitfast"
    solver: str = "Newton"
    solver_iterations: int = 100
    solver_tolerance: float = 1e-10
    friction: float | None = None
    cone: str = "elliptic"
    impratio: float = 1.0
    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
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

    INTEGRATORS = ("Euler", "implicitfast", "implicit", "RK4")
    SOLVERS = ("Newton", "CG", "PGS")
    CONES = ("elliptic", "pyramidal")

    def __post_init__(self) -> None:
        _check_numbers("MuJoCoSettings", self,
                       ("time_step", "solver_tolerance", "impratio", "object_mass_scale",
                        "torque_limit", "object_distance_bound", "max_joint_speed")
                       + (("friction",) if self.friction is not None else ()),
                       ("free_object_damping", "joint_damping", "tactile_noise",
                        "joint_limit_margin")
                       + (("hinge_damping",) if self.hinge_damping is not None else ()))
        for name, valid in (("integrator", self.INTEGRATORS), ("solver", self.SOLVERS),
                            ("cone", self.CONES)):
            if getattr(self, name) not in valid:
                raise ValueError(f"MuJoCoSettings.{name} must be one of {', '.join(valid)}, "
                                 f"got {getattr(self, name)!r}")
        if isinstance(self.solver_iterations, bool) or not isinstance(
                self.solver_iterations, (int, np.integer)) or self.solver_iterations < 1:
            raise ValueError("MuJoCoSettings.solver_iterations must be an integer >= 1, "
                             f"got {self.solver_iterations!r}")
        for name, size in (("solref", 2), ("solimp", 5)):
            value = np.asarray(getattr(self, name), dtype=float) if _numbers(
                getattr(self, name)) else None
            if value is None or value.shape != (size,) or not np.all(np.isfinite(value)):
                raise ValueError(f"MuJoCoSettings.{name} must be {size} finite numbers, "
                                 f"got {getattr(self, name)!r}")
        timeconst, dampratio = self.solref
        if timeconst < 2 * self.time_step or dampratio <= 0.0:
            raise ValueError("MuJoCoSettings.solref must be (time constant >= 2 time steps, "
                             f"damping ratio > 0), got {self.solref!r}")
        low, high, width = self.solimp[:3]
        if not (0.0 < low <= high < 1.0 and width > 0.0):
            raise ValueError("MuJoCoSettings.solimp must have 0 < dmin <= dmax < 1 and a "
                             f"positive width, got {self.solimp!r}")


def _numbers(value: object) -> bool:
    """Whether ``value`` is a sequence of plain numbers (a solref or solimp)."""
    return isinstance(value, (tuple, list)) and all(
        isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
        for x in value)


DRAKE_CONTACT_MODELS = ("hydroelastic_with_fallback", "hydroelastic", "point")
"""Drake's contact models (`MultibodyPlantConfig.contact_model`) the Drake plant runs."""
DRAKE_APPROXIMATIONS = ("lagged", "similar", "sap")
"""Drake's discrete contact approximations (`MultibodyPlantConfig.discrete_contact_approximation`;
"tamsi" is deprecated in Drake 1.51)."""


@dataclass(frozen=True)
class DrakeSettings:
    """Every physical and solver setting of the Drake plant (`sim.drake_env`), in one place.

    Time stepping and solver
        ``time_step`` 1e-3 s (the paper's simulation step, and that of the
        authors' Drake code base, Kurtz et al.'s ``idto``, whose Allegro
        example simulates at ``sim_time_step: 1e-3``);
        ``discrete_contact_approximation`` "lagged", Drake's default: the
        convex SAP solver with Hunt-Crossley dissipation ("sap" would
        replace it by a relaxation time and ignore
        ``hunt_crossley_dissipation``).
    Contact
        ``contact_model`` "hydroelastic_with_fallback" (the paper's
        hydroelastic contact; Drake's default): the object is compliant
        hydroelastic, the hand and the table rigid hydroelastic, and
        hand-hand contacts, rigid against rigid, fall back to point contact.
        ``hydroelastic_modulus`` 5e5 Pa, ``hunt_crossley_dissipation`` 3 s/m
        and ``resolution_hint`` 0.01 m of the object's tetrahedral mesh:
        the values of the ball in the Allegro example of ``idto``
        (``AddContactMaterial(3.0, ...)``,
        ``AddCompliantHydroelasticProperties(0.01, 5e5, ...)``): much softer
        than PyBullet's contacts (how much: docs/engines.md).
        ``hand_resolution_hint`` 3 mm, the surface mesh of the fingertips'
        12 mm rigid spheres (boxes need none). ``friction`` mu of every
        contact (None: the scene's, ``SceneSpec.friction``); every geometry
        carries it, so Drake's combination 2 mu1 mu2 / (mu1 + mu2) is mu.
        ``self_collision`` fingers against each other (never a link
        against its own finger or the palm, as in PyBullet).
    Object
        ``hinge_damping`` None: the scene's (`System.hinge_damping`), as
        `PyBulletSettings.hinge_damping`: Drake's joint damping of the hinge;
        ``free_object_damping`` d = 10 1/s = 1 / h on the free object:
        force -m d v (1 + |v|) and torque -I d w (1 + |w|) each step,
        PyBullet's link damping; ``object_mass_scale`` as in
        `PyBulletSettings`.
    Hand
        ``torque_limit`` per joint (`allegro.TORQUE_LIMIT`);
        ``joint_damping`` 0 (the URDF's 3-10 N m s/rad is replaced: the
        controller provides the damping).
    Sensing and safety
        ``tactile_noise``, ``object_distance_bound``,
        ``joint_limit_margin`` and ``max_joint_speed`` as in
        `PyBulletSettings`.
    """

    time_step: float = 1e-3
    contact_model: str = "hydroelastic_with_fallback"
    discrete_contact_approximation: str = "lagged"
    hydroelastic_modulus: float = 5e5
    hunt_crossley_dissipation: float = 3.0
    resolution_hint: float = 0.01
    hand_resolution_hint: float = 3e-3
    friction: float | None = None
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
        _check_numbers("DrakeSettings", self,
                       ("time_step", "hydroelastic_modulus", "resolution_hint",
                        "hand_resolution_hint", "object_mass_scale", "torque_limit",
                        "object_distance_bound", "max_joint_speed")
                       + (("friction",) if self.friction is not None else ()),
                       ("hunt_crossley_dissipation", "free_object_damping", "joint_damping",
                        "tactile_noise", "joint_limit_margin")
                       + (("hinge_damping",) if self.hinge_damping is not None else ()))
        for name, valid in (("contact_model", DRAKE_CONTACT_MODELS),
                            ("discrete_contact_approximation", DRAKE_APPROXIMATIONS)):
            if getattr(self, name) not in valid:
                raise ValueError(f"DrakeSettings.{name} {getattr(self, name)!r} is not one of "
                                 f"{', '.join(valid)}")
        if not isinstance(self.self_collision, bool):
            raise ValueError(f"DrakeSettings.self_collision must be a bool, got "
                             f"{self.self_collision!r}")

"""`cqdc systems`: every packaged system (the paper's and the demos' objects) with its object, sizes, contact parameters and MPC configuration."""

from __future__ import annotations

import argparse
from dataclasses import fields

import coal
import numpy as np

from ..control import ContactControllerParams
from ..planning import MPCConfig, default_config
from ..systems import SCENE_NAMES, System, load_system

MAIN_MPC_FIELDS = ("horizon", "h", "kappa", "iterations")
"""The MPC fields printed for every system, whether or not they are `MPCConfig`'s defaults."""


def shape(geometry: coal.CollisionGeometry) -> str:
    """A collision shape and its size, e.g. ``sphere, radius 0.06 m``."""
    if isinstance(geometry, coal.Sphere):
        return f"sphere, radius {geometry.radius:g} m"
    if isinstance(geometry, coal.Box):
        return "box, half-sizes " + " x ".join(f"{s:g}" for s in geometry.halfSide) + " m"
    if isinstance(geometry, coal.Capsule):
        return (f"capsule, radius {geometry.radius:g} m, length "
                f"{2 * (geometry.halfLength + geometry.radius):g} m "
                f"(cylinder {2 * geometry.halfLength:g} m)")
    if isinstance(geometry, coal.Cylinder):
        return f"cylinder, radius {geometry.radius:g} m, length {2 * geometry.halfLength:g} m"
    if isinstance(geometry, coal.ConvexBase):
        extent = np.ptp(np.asarray(geometry.points()), axis=0)
        return (f"convex mesh, {geometry.num_points} vertices, "
                + " x ".join(f"{e:.3g}" for e in extent) + " m")
    return type(geometry).__name__.lower()


def object_line(system: System) -> str:
    """The object: its shape and size (collision geometry) and its mass."""
    collision = system.scene.collision_model
    geometry = collision.geometryObjects[collision.getGeometryId(system.scene.object_geometry)]
    mass = system.model.inertias[system.object_joint_id].mass
    return f"object: {shape(geometry.geometry)}, mass {mass:g} kg"


def mpc_lines(system: System) -> list[str]:
    """The system's MPC configuration: the main fields, then the others that differ from
    `MPCConfig`'s defaults."""
    config, defaults = default_config(system), MPCConfig()
    main = ", ".join(f"{name}={getattr(config, name)}" for name in MAIN_MPC_FIELDS)
    changed = [f"{f.name}={getattr(config, f.name)}" for f in fields(MPCConfig)
               if f.name not in MAIN_MPC_FIELDS
               and getattr(config, f.name) != getattr(defaults, f.name)]
    lines = [f"MPC: {main}"]
    if changed:
        lines.append("MPC over MPCConfig's defaults: " + ", ".join(changed))
    return lines


def cmd_systems(args: argparse.Namespace) -> int:
    """Print every system of `SCENE_NAMES`."""
    for name in SCENE_NAMES:
        system = load_system(name)
        spec = system.spec
        print(f"{name}: {spec.kind}, nq = {system.nq}, nv = {system.nv}, nu = {system.nu}, "
              f"{'free object' if spec.free_object else 'hinge'}{', table' if spec.table else ''}")
        lines = [object_line(system),
                 f"contact pairs: {', '.join(system.pair_names)}",
                 f"stiffness {system.stiffness[0]:g} N m/rad, friction {system.friction:g}, "
                 f"detection distance {system.detection_distance:g} m, input bound "
                 f"{system.u_bound:g} rad/step",
                 *mpc_lines(system)]
        contact = [f"{f.name}={getattr(spec.contact, f.name)}" for f in fields(spec.contact)
                   if getattr(spec.contact, f.name) != getattr(ContactControllerParams(), f.name)]
        if contact:
            lines.append("contact controller over ContactControllerParams' defaults: "
                         + ", ".join(contact))
        for line in lines:
            print(f"  {line}")
    return 0

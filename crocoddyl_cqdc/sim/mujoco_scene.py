"""A system's scene as a MuJoCo model specification: the hand, the object and the table.

`scene_spec(system, settings)` builds, from the same models as the planner's:

- the hand from example-robot-data's ``allegro_right_hand`` URDF (the copy of
  `hand_urdf`: the system's joint limits), through MuJoCo's URDF compiler
  with visuals discarded and fixed links kept as bodies (``fusestatic``
  off, so the fingertip frames are bodies; ``balanceinertia``, since some of
  the URDF's link inertias break the triangle inequality MuJoCo checks), fixed
  at the world origin (the
  frame of ``palm_link``, as in the Pinocchio scene); the URDF's joint
  damping and friction loss replaced by the settings'; one motor per hand
  joint, named after it, its control range the torque limit;
- the object from the geometry of ``system.scene.collision_model`` (same
  shape, dimensions and placement) and the inertia of ``system.model``, on a
  hinge damped by ``hinge_damping`` or a free joint damped as PyBullet's
  link damping; the body is named `OBJECT`, its geometry too;
- the table boxes of the scene's environment geometries, under their names;
- gravity ``system.model.gravity``, the settings' time step, integrator,
  solver, cone and soft-contact parameters.

Every hand body collides with the object (and the table); the fingers with
each other when ``self_collision``; never a body with its ancestors.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from typing import Any

import coal
import mujoco
import numpy as np
import pinocchio as pin

from .hand_urdf import hand_urdf
from .settings import MuJoCoSettings

OBJECT = "object"
"""The MuJoCo name of the object's body and of its geometry."""

_HAND, _OBJECT = 1, 2  # contype / conaffinity bits: the hand, and what the hand touches


def wxyz(quaternion_xyzw: np.ndarray) -> np.ndarray:
    """A Pinocchio (x, y, z, w) quaternion in MuJoCo's (w, x, y, z) order."""
    x, y, z, w = quaternion_xyzw
    return np.array([w, x, y, z])


def _quaternion(rotation: np.ndarray) -> np.ndarray:
    return wxyz(pin.Quaternion(rotation).coeffs())


def _shape(geometry: pin.GeometryObject) -> tuple[Any, list[float]]:
    """MuJoCo's type and size of a coal shape (capsules and cylinders along z in both)."""
    shape = geometry.geometry
    if isinstance(shape, coal.Sphere):
        return mujoco.mjtGeom.mjGEOM_SPHERE, [shape.radius, 0.0, 0.0]
    if isinstance(shape, coal.Box):
        return mujoco.mjtGeom.mjGEOM_BOX, list(shape.halfSide)
    if isinstance(shape, coal.Capsule):
        return mujoco.mjtGeom.mjGEOM_CAPSULE, [shape.radius, shape.halfLength, 0.0]
    if isinstance(shape, coal.Cylinder):
        return mujoco.mjtGeom.mjGEOM_CYLINDER, [shape.radius, shape.halfLength, 0.0]
    if isinstance(shape, coal.ConvexBase):  # the points; scene_spec adds the mesh asset
        return mujoco.mjtGeom.mjGEOM_MESH, [0.0, 0.0, 0.0]
    raise NotImplementedError(f"no MuJoCo shape for {type(shape).__name__} "
                              f"(geometry {geometry.name!r})")


def _contact(geom: Any, settings: MuJoCoSettings, friction: float) -> None:
    geom.solref = list(settings.solref)
    geom.solimp = list(settings.solimp)
    geom.friction = [friction, 0.0, 0.0]
    geom.condim = 3


def scene_spec(system: Any, settings: MuJoCoSettings = MuJoCoSettings()) -> mujoco.MjSpec:
    """The MuJoCo specification of `system`'s scene (see the module's docstring)."""
    compiler = ET.Element("mujoco")
    ET.SubElement(compiler, "compiler", discardvisual="true", fusestatic="false",
                  angle="radian", balanceinertia="true")
    with tempfile.TemporaryDirectory() as directory:
        spec = mujoco.MjSpec.from_file(hand_urdf(system.model, directory, compiler))
    option = spec.option
    option.timestep = settings.time_step
    option.gravity = np.asarray(system.model.gravity.linear, dtype=float)
    option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{settings.integrator.upper()}")
    option.solver = getattr(mujoco.mjtSolver, f"mjSOL_{settings.solver.upper()}")
    option.cone = getattr(mujoco.mjtCone, f"mjCONE_{settings.cone.upper()}")
    option.iterations = settings.solver_iterations
    option.tolerance = settings.solver_tolerance
    option.impratio = settings.impratio
    friction = system.spec.friction if settings.friction is None else settings.friction

    hand_bodies = [body for body in spec.bodies if body.name != "world"]
    for body in hand_bodies:
        for geom in body.geoms:
            # The hand's geometries touch the object and the table; each other only
            # with self-collision (their own bit).
            geom.contype = _HAND
            geom.conaffinity = _OBJECT | (_HAND if settings.self_collision else 0)
            _contact(geom, settings, 1.0)
        ancestor = body.parent
        while ancestor.name != "world":
            spec.add_exclude(bodyname1=ancestor.name, bodyname2=body.name)
            ancestor = ancestor.parent
    for joint in spec.joints:
        joint.damping = [settings.joint_damping, 0.0, 0.0]  # MuJoCo 4: linear, then higher terms
        joint.frictionloss = 0.0
        joint.armature = 0.0
    for name in system.scene.hand_joint_names:
        motor = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        motor.set_to_motor()
        motor.ctrlrange = [-settings.torque_limit, settings.torque_limit]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE

    _add_object(spec, system, settings, friction)
    collision = system.scene.collision_model
    for name in system.scene.environment_geometries:
        table = collision.geometryObjects[collision.getGeometryId(name)]
        if table.parentJoint != 0 or not isinstance(table.geometry, coal.Box):
            raise NotImplementedError(f"environment geometry {name!r}: a fixed box only")
        geom = spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_BOX,
                                       size=list(table.geometry.halfSide),
                                       pos=table.placement.translation,
                                       quat=_quaternion(table.placement.rotation),
                                       contype=_OBJECT, conaffinity=_HAND | _OBJECT)
        _contact(geom, settings, 1.0)
    return spec


def _add_object(spec: mujoco.MjSpec, system: Any, settings: MuJoCoSettings,
                friction: float) -> None:
    model, collision = system.model, system.scene.collision_model
    geometry = collision.geometryObjects[collision.getGeometryId(system.scene.object_geometry)]
    jid = system.object_joint_id
    inertia = model.inertias[jid]
    mass = settings.object_mass_scale * inertia.mass
    rotational = settings.object_mass_scale * np.asarray(inertia.inertia)
    if system.free_object:
        start = pin.XYZQUATToSE3(system.q0[system.object_q])
        body = spec.worldbody.add_body(name=OBJECT, pos=start.translation,
                                       quat=_quaternion(start.rotation))
        body.add_freejoint(name=system.scene.object_joint)
    else:
        hinge = model.jointPlacements[jid]
        body = spec.worldbody.add_body(name=OBJECT, pos=hinge.translation,
                                       quat=_quaternion(hinge.rotation))
        damping = (settings.hinge_damping if settings.hinge_damping is not None
                   else system.hinge_damping)
        body.add_joint(name=system.scene.object_joint, type=mujoco.mjtJoint.mjJNT_HINGE,
                       axis=[0.0, 0.0, 1.0], damping=[damping, 0.0, 0.0])
    body.explicitinertial = True
    body.mass = mass
    body.ipos = np.asarray(inertia.lever)
    body.fullinertia = [rotational[0, 0], rotational[1, 1], rotational[2, 2],
                        rotational[0, 1], rotational[0, 2], rotational[1, 2]]
    kind, size = _shape(geometry)
    mesh = {}
    if kind == mujoco.mjtGeom.mjGEOM_MESH:  # MuJoCo collides a mesh by its convex hull
        spec.add_mesh(name=OBJECT, uservert=np.asarray(geometry.geometry.points(), float).ravel())
        mesh = {"meshname": OBJECT}
    geom = body.add_geom(name=OBJECT, type=kind, size=size, **mesh,
                         pos=geometry.placement.translation,
                         quat=_quaternion(geometry.placement.rotation),
                         contype=_OBJECT, conaffinity=_HAND | _OBJECT,
                         priority=1)  # its friction and condim decide its contacts
    _contact(geom, settings, friction)


def compile_scene(system: Any, settings: MuJoCoSettings = MuJoCoSettings()) -> mujoco.MjModel:
    """The compiled MuJoCo model of `system`'s scene (`compile_spec` of `scene_spec`)."""
    return compile_spec(scene_spec(system, settings), system, settings)


def compile_spec(spec: mujoco.MjSpec, system: Any,
                 settings: MuJoCoSettings = MuJoCoSettings()) -> mujoco.MjModel:
    """`spec`, a `scene_spec` of `system` (a benchmark may edit its actuators or
    collisions), compiled, with the free object's damping and every body's
    translational inverse weight at least that of its farthest surface point.

    MuJoCo damps a joint's dofs one by one: the free object's translation by
    ``m d`` and its rotation (local axes) by ``I d``, PyBullet's linear term.

    MuJoCo softens a contact by its approximate inverse inertia, the bodies'
    translational ``body_invweight0`` at their centres of mass. A body whose
    centre lies on its only joint's axis (the object on a hinge through it, each
    finger's first two links) has 0 there, so a contact between two such
    bodies (the sphere against a proximal link) had no regularization at all:
    a hard constraint, whose force jumped to 2e4 N in one step. The weight of
    the farthest point of the body's geometry turning, ``rot * reach^2``, is
    the inverse inertia its contacts meet.
    """
    mjmodel = spec.compile()
    for body in range(1, mjmodel.nbody):
        geoms = np.flatnonzero(mjmodel.geom_bodyid == body)
        if geoms.size == 0:
            continue
        reach = max(np.linalg.norm(mjmodel.geom_pos[g] - mjmodel.body_ipos[body])
                    + mjmodel.geom_rbound[g] for g in geoms)
        weights = mjmodel.body_invweight0[body]
        weights[0] = max(weights[0], weights[1] * reach ** 2)
    if system.free_object:
        body = mjmodel.body(OBJECT)
        dof = mjmodel.jnt_dofadr[mjmodel.joint(system.scene.object_joint).id]
        d = settings.free_object_damping
        mjmodel.dof_damping[dof:dof + 3] = d * body.mass[0]
        mjmodel.dof_damping[dof + 3:dof + 6] = d * body.inertia
    return mjmodel

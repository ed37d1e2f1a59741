"""Drake with hydroelastic contact as the "real" physics of a closed loop, at 1 kHz.

`DrakeEnv(system)` builds the system's scene in a Drake `MultibodyPlant` from
the same models as the planner's and as `sim.bullet.PyBulletEnv`: the hand
from example-robot-data's ``allegro_right_hand`` URDF (parsed from a copy in
memory with the system's joint limits, no visuals, and the settings' joint
damping in place of the URDF's damping and unsupported joint friction),
welded at the Pinocchio scene's ``palm_link`` placement; the object and the
table from the geometry of ``system.scene.collision_model`` and the object's
inertia from ``system.model``. The object is compliant hydroelastic, the hand
and the table rigid hydroelastic (`DrakeSettings`). It meets the
`TorquePlant` protocol.

Conventions are those of `crocoddyl_cqdc.sim.plant` (and of PyBulletEnv):
world = the hand's base frame, ``q``/``v`` in the system's (Pinocchio's)
order, mapped to Drake's by joint name; a free object's ``q`` is position +
quaternion (xyzw), its ``v`` the twist in its local frame; ``tactile[i]`` is
the force fingertip ``i`` exerts ON the object, world frame [N].

Drake facts this module relies on (drake 1.51, checked by
``tests/test_sim_drake.py``):

- the URDF has no transmissions, so the hand has no actuators: the clamped
  torques, the free object's damping and `apply_force`'s wrenches go through
  the applied generalized force input port;
- with sampled output ports (Drake's default for a discrete plant) the
  contact results are those of the step that led to the current state;
- `HydroelasticContactInfo.F_Ac_W` acts on the body of geometry M at the
  surface's centroid; `PointPairContactInfo.contact_force` acts on body B;
- a free body's generalized velocities are ``[w_WB, v_WBo]`` (world frame),
  so its generalized forces are the torque about its origin and the force.
"""

from __future__ import annotations

import logging
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

try:
    from pydrake.common import MemoryFile
    from pydrake.geometry import (AddCompliantHydroelasticProperties, AddContactMaterial,
                                  AddRigidHydroelasticProperties, Box, Capsule,
                                  CollisionFilterDeclaration, Convex, Cylinder, GeometrySet,
                                  InMemoryMesh, MeshSource, ProximityProperties, RoleAssign,
                                  Sphere)
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlantConfig
    from pydrake.multibody.tree import (FixedOffsetFrame, JacobianWrtVariable, RevoluteJoint,
                                        RotationalInertia, SpatialInertia, UnitInertia)
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
except ImportError as error:
    raise ImportError('the drake plant needs Drake, an optional extra: pip install ".[drake]"'
                      ) from error

from ..systems.allegro import (BODIES, CONTACT_DISTANCE, DISTAL_LINKS, FINGERS, FINGERTIP_FRAMES,
                               N_FINGERS)
from .divergence import divergence_reason
from .hand_urdf import allegro_urdf_path
from .plant import (BodyContacts, FingertipContacts, Observation, PlantInput, axial_moments,
                    blocked_rows, clamped_torque, sensed)
from .settings import DrakeSettings

_MOMENTS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
"""The entries ixx, iyy, izz, ixy, ixz, iyz of a rotational inertia."""
_HINGE_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
               "JointModelRZ": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class Contact:
    """One contact of the last step on the object, from Drake's contact results.

    ``force`` and ``torque`` (about ``point``) are what the other body applies
    ON the object, world frame; ``point`` is a hydroelastic surface's
    centroid or a point contact's point.
    """

    other: str  # "hand" or "table"
    link: str  # the hand's link, or "" for the table
    point: np.ndarray
    force: np.ndarray
    torque: np.ndarray


@contextmanager
def _drake_warnings_off() -> Iterator[None]:
    """Drake's parse-time warnings off: four of the URDF's link inertias fail Drake's
    triangle-inequality check (Drake then replaces them; `DrakeEnv` puts them back)."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        logger.setLevel(level)


def _hand_urdf(model: pin.Model, joint_damping: float
               ) -> tuple[str, dict[str, tuple[float, tuple[float, ...]]]]:
    """The Allegro URDF with `model`'s joint limits, `joint_damping`, no joint friction
    (Drake has none) and no visuals (nothing is drawn); and the mass and rotational
    inertia (ixx, iyy, izz, ixy, ixz, iyz) of each link whose inertial frame is its
    own, as written (the fingers' links; the palm, welded, is not among them)."""
    root = ET.parse(allegro_urdf_path()).getroot()
    inertias = {}
    for link in root.iter("link"):
        for visual in link.findall("visual"):
            link.remove(visual)
        inertial = link.find("inertial")
        origin = inertial.find("origin")
        if origin is not None and any(float(x) != 0.0 for key in ("xyz", "rpy")
                                      for x in origin.get(key, "0 0 0").split()):
            continue
        tensor = inertial.find("inertia")
        inertias[link.get("name")] = (float(inertial.find("mass").get("value")), tuple(
            float(tensor.get(key)) for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")))
    for joint in root.iter("joint"):
        if joint.get("type") != "revolute":
            continue
        iq = model.idx_qs[model.getJointId(joint.get("name"))]
        limit = joint.find("limit")
        limit.set("lower", repr(float(model.lowerPositionLimit[iq])))
        limit.set("upper", repr(float(model.upperPositionLimit[iq])))
        dynamics = joint.find("dynamics")
        if dynamics is not None:
            joint.remove(dynamics)
        ET.SubElement(joint, "dynamics", damping=repr(float(joint_damping)))
    return ET.tostring(root, encoding="unicode"), inertias


def _shape(geometry: coal.ShapeBase) -> Any:
    """Drake's shape of a coal shape (capsules and cylinders along z in both)."""
    if isinstance(geometry, coal.Sphere):
        return Sphere(geometry.radius)
    if isinstance(geometry, coal.Box):
        return Box(*(2.0 * np.asarray(geometry.halfSide)))
    if isinstance(geometry, coal.Capsule):
        return Capsule(geometry.radius, 2.0 * geometry.halfLength)
    if isinstance(geometry, coal.Cylinder):
        return Cylinder(geometry.radius, 2.0 * geometry.halfLength)
    if isinstance(geometry, coal.ConvexBase):  # Drake takes the hull of the points
        points = np.asarray(geometry.points(), dtype=float)
        text = "".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in points)
        return Convex(MeshSource(InMemoryMesh(mesh_file=MemoryFile(text, ".obj", "object.obj"))))
    raise NotImplementedError(f"no Drake shape for {type(geometry).__name__}")


def _transform(placement: pin.SE3) -> RigidTransform:
    return RigidTransform(np.asarray(placement.homogeneous))


class DrakeEnv:
    """The system's hand and object in a Drake `MultibodyPlant`, stepped by joint torques."""

    input = PlantInput.TORQUE

    def __init__(self, system: Any, settings: DrakeSettings = DrakeSettings(),
                 seed: int = 0) -> None:
        if not isinstance(settings, DrakeSettings):
            raise ValueError(f"settings must be DrakeSettings, got {type(settings).__name__}")
        self.system = system
        self.settings = settings
        self.dt = float(settings.time_step)
        self.friction = system.spec.friction if settings.friction is None else settings.friction
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._pending: list[tuple[Any, np.ndarray, np.ndarray]] = []
        self._steps = 0
        self.t = 0.0
        self.last_torque = np.zeros(len(system.hand_q))  # the clamped torques of the last step
        self._build()
        self.reset(system.q0)

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        s, system, model = self.settings, self.system, self.system.model
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(
            time_step=s.time_step, contact_model=s.contact_model,
            discrete_contact_approximation=s.discrete_contact_approximation), builder)
        self.plant, self.scene_graph = plant, scene_graph
        plant.mutable_gravity_field().set_gravity_vector(np.asarray(model.gravity.linear))
        text, self._link_inertias = _hand_urdf(model, s.joint_damping)
        with _drake_warnings_off():
            (hand,) = Parser(plant).AddModelsFromString(text, "urdf")
        data = model.createData()
        pin.framesForwardKinematics(model, data, system.q0)
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("palm_link", hand),
                         _transform(data.oMf[model.getFrameId("palm_link")]))
        names_by_q = {model.idx_qs[j]: model.names[j] for j in range(1, model.njoints)}
        self.hand_joint_names = tuple(names_by_q[int(iq)] for iq in system.hand_q)
        self._hand_bodies = {name: plant.GetBodyByName(name, hand) for name in BODIES.values()}
        self._tip_joint = {name: model.frames[model.getFrameId(name)].parentJoint
                           for name in FINGERTIP_FRAMES}

        hand_properties = self._properties(rigid=True)
        self._link_of: dict[Any, str] = {}  # hand geometry id -> its link
        for name, body in self._hand_bodies.items():
            for geometry in plant.GetCollisionGeometriesForBody(body):
                scene_graph.AssignRole(plant.get_source_id(), geometry, hand_properties,
                                       RoleAssign.kReplace)
                self._link_of[geometry] = name
        self._filter_self_collisions(plant, scene_graph)
        self._build_object(plant)
        self._build_table(plant)
        plant.Finalize()

        self._diagram = builder.Build()
        self._simulator = Simulator(self._diagram)
        context = self._simulator.get_mutable_context()
        self._context = plant.GetMyMutableContextFromRoot(context)
        self._scene_context = scene_graph.GetMyContextFromRoot(context)
        self._force_port = plant.get_applied_generalized_force_input_port()
        # The URDF's inertias, as Pinocchio has them, where Drake replaced them.
        for name, (mass, moments) in self._link_inertias.items():
            body = plant.GetBodyByName(name, hand)
            parsed = body.default_rotational_inertia()
            if np.allclose([parsed[i, j] for i, j in _MOMENTS], moments, rtol=1e-12, atol=0.0):
                continue
            body.SetSpatialInertiaInBodyFrame(
                self._context, SpatialInertia(mass, np.zeros(3), UnitInertia(
                    *(np.asarray(moments) / mass)), skip_validity_check=True))
        self._hand_qi = np.array([plant.GetJointByName(n, hand).position_start()
                                  for n in self.hand_joint_names])
        self._hand_vi = np.array([plant.GetJointByName(n, hand).velocity_start()
                                  for n in self.hand_joint_names])
        if self.free_object:
            self._object_qi = self._object.floating_positions_start()
            self._object_vi = self._object.floating_velocities_start_in_v()
        else:
            self._object_qi = self._hinge.position_start()
            self._object_vi = self._hinge.velocity_start()
        self._tip_bodies = [self._hand_bodies[name] for name in FINGERTIP_FRAMES]
        self._tip_geometries = [plant.GetCollisionGeometriesForBody(b)[0]
                                for b in self._tip_bodies]
        self._body_geometries = [plant.GetCollisionGeometriesForBody(self._hand_bodies[link])[0]
                                 for link in BODIES.values()]
        self._body_slot = {link: k for k, link in enumerate(BODIES.values())}
        self._tip_slot = {link: k for k, link in enumerate(FINGERTIP_FRAMES)}
        self._distal = {finger: self._hand_bodies[name]
                        for finger, name in zip(FINGERS, DISTAL_LINKS)}
        self._kinematics = model.createData()

    def _properties(self, rigid: bool) -> ProximityProperties:
        """Contact properties of the hand and the table (rigid) or of the object (compliant)."""
        s = self.settings
        properties = ProximityProperties()
        AddContactMaterial(s.hunt_crossley_dissipation, None,
                           CoulombFriction(self.friction, self.friction), properties)
        if rigid:
            AddRigidHydroelasticProperties(s.hand_resolution_hint, properties)
        else:
            AddCompliantHydroelasticProperties(s.resolution_hint, s.hydroelastic_modulus,
                                               properties)
        return properties

    def _filter_self_collisions(self, plant: Any, scene_graph: Any) -> None:
        """No contact between a finger's links, nor between them and the palm (which
        overlap at q = 0); fingers against each other only with ``self_collision``."""
        def geometries(links: list[str]) -> GeometrySet:
            return GeometrySet([g for link in links for g in
                                plant.GetCollisionGeometriesForBody(self._hand_bodies[link])])

        manager = scene_graph.collision_filter_manager()
        if not self.settings.self_collision:
            manager.Apply(CollisionFilterDeclaration().ExcludeWithin(
                geometries(list(self._hand_bodies))))
            return
        for k in range(N_FINGERS):
            links = ["palm_link", *(f"link_{4 * k + i}.0" for i in range(4)), FINGERTIP_FRAMES[k]]
            manager.Apply(CollisionFilterDeclaration().ExcludeWithin(geometries(links)))

    def _build_object(self, plant: Any) -> None:
        s, system, model = self.settings, self.system, self.system.model
        collision = system.scene.collision_model
        geometry = collision.geometryObjects[collision.getGeometryId(system.scene.object_geometry)]
        jid = system.object_joint_id
        inertia = model.inertias[jid]
        instance = plant.AddModelInstance("object")
        self._object_mass = s.object_mass_scale * inertia.mass
        self._object_inertia = s.object_mass_scale * np.asarray(inertia.inertia)  # about the COM
        self._object_com = np.asarray(inertia.lever)
        I = self._object_inertia
        central = RotationalInertia(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
        self._object = plant.AddRigidBody("object", instance, SpatialInertia.MakeFromCentralInertia(
            self._object_mass, self._object_com, central))
        self._object_geometry = plant.RegisterCollisionGeometry(
            self._object, _transform(geometry.placement), _shape(geometry.geometry), "object",
            self._properties(rigid=False))
        self.free_object = system.free_object
        if self.free_object:
            if not model.jointPlacements[jid].isIdentity():
                raise NotImplementedError("a free object's joint must be placed at the origin")
            return
        kind = model.joints[jid].shortname()
        if kind == "JointModelRevoluteUnaligned":
            axis = np.asarray(model.joints[jid].axis)
        elif kind in _HINGE_AXES:
            axis = np.array(_HINGE_AXES[kind])
        else:
            raise NotImplementedError(f"object joint {kind}: a free flyer or a revolute joint only")
        damping = s.hinge_damping if s.hinge_damping is not None else system.hinge_damping
        self.hinge_damping = damping
        base = plant.AddFrame(FixedOffsetFrame("hinge_base", plant.world_frame(),
                                               _transform(model.jointPlacements[jid])))
        self._hinge = plant.AddJoint(RevoluteJoint("hinge", base, self._object.body_frame(),
                                                   axis, damping))

    def _build_table(self, plant: Any) -> None:
        scene = self.system.scene
        self._table_geometries = set()
        for name in scene.environment_geometries:
            g = scene.collision_model.geometryObjects[scene.collision_model.getGeometryId(name)]
            if g.parentJoint != 0 or not isinstance(g.geometry, coal.Box):
                raise NotImplementedError(f"environment geometry {name!r}: a fixed box only")
            self._table_geometries.add(plant.RegisterCollisionGeometry(
                plant.world_body(), _transform(g.placement), _shape(g.geometry), name,
                self._properties(rigid=True)))

    # -------------------------------------------------------------- the plant
    def reset(self, q: np.ndarray) -> Observation:
        """Object and hand at `q` (the system's order), at rest, time 0; reseed the noise."""
        q = np.asarray(q, dtype=float)
        system, plant, context = self.system, self.plant, self._context
        if q.shape != (system.nq,):
            raise ValueError(f"q has shape {q.shape}, expected ({system.nq},)")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"q must be finite, got {q}")  # Drake aborts on it
        positions = np.zeros(plant.num_positions())
        positions[self._hand_qi] = q[system.hand_q]
        q_object = q[system.object_q]
        if self.free_object:
            x, y, z, w = q_object[3:] / np.linalg.norm(q_object[3:])
            positions[self._object_qi:self._object_qi + 7] = (w, x, y, z, *q_object[:3])
            self._object_start = q_object[:3].copy()
        else:
            positions[self._object_qi] = q_object[0]
            self._object_start = None
        root = self._simulator.get_mutable_context()
        root.SetTime(0.0)
        plant.SetPositions(context, positions)
        plant.SetVelocities(context, np.zeros(plant.num_velocities()))
        self._force_port.FixValue(context, np.zeros(plant.num_velocities()))
        self._simulator.Initialize()  # the sampled contact results of the new state
        self._pending.clear()
        self._steps = 0
        self.t = 0.0
        self._rng = np.random.default_rng(self.seed)
        return self.observe()

    def step(self, tau: np.ndarray) -> Observation:
        """One discrete step of the plant under the 16 hand torques (system order), clamped."""
        tau = clamped_torque(tau, self.settings.torque_limit, len(self._hand_vi))
        self.last_torque = tau
        forces = np.zeros(self.plant.num_velocities())
        forces[self._hand_vi] = tau
        if self.free_object:
            forces[self._object_vi:self._object_vi + 6] += self._free_object_damping()
        for body, force, torque in self._pending:
            jacobian = self.plant.CalcJacobianSpatialVelocity(
                self._context, JacobianWrtVariable.kV, body.body_frame(),
                body.default_com(), self.plant.world_frame(), self.plant.world_frame())
            forces += jacobian.T @ np.concatenate([torque, force])
        self._pending.clear()
        self._force_port.FixValue(self._context, forces)
        self._steps += 1
        self._simulator.AdvanceTo(self._steps * self.dt)
        self.t = self._steps * self.dt
        return self.observe()

    def _free_object_damping(self) -> np.ndarray:
        """``[torque, force]`` of PyBullet's link damping on the free object, world frame:
        -I d w (1 + |w|) and -m d v (1 + |v|) with d = ``free_object_damping``."""
        d = self.settings.free_object_damping
        velocity = self.plant.EvalBodySpatialVelocityInWorld(self._context, self._object)
        w, v = velocity.rotational(), velocity.translational()
        rotation = self.plant.EvalBodyPoseInWorld(self._context, self._object).rotation().matrix()
        inertia = rotation @ self._object_inertia @ rotation.T
        return np.concatenate([-d * (1.0 + np.linalg.norm(w)) * (inertia @ w),
                               -d * (1.0 + np.linalg.norm(v)) * self._object_mass * v])

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` in the system's order, noise-free."""
        system, plant, context = self.system, self.plant, self._context
        positions, velocities = plant.GetPositions(context), plant.GetVelocities(context)
        q = np.empty(system.nq)
        v = np.empty(system.nv)
        q[system.hand_q] = positions[self._hand_qi]
        v[system.hand_v] = velocities[self._hand_vi]
        if self.free_object:
            quaternion = positions[self._object_qi:self._object_qi + 4]
            # Drake's step lets |quaternion| drift from 1; Pinocchio refuses such a q.
            w, x, y, z = quaternion / np.linalg.norm(quaternion)
            position = positions[self._object_qi + 4:self._object_qi + 7]
            q[system.object_q] = (*position, x, y, z, w)
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            angular = velocities[self._object_vi:self._object_vi + 3]
            linear = velocities[self._object_vi + 3:self._object_vi + 6]
            v[system.object_v] = np.concatenate([rotation.T @ linear, rotation.T @ angular])
        else:
            q[system.object_q] = positions[self._object_qi]
            v[system.object_v] = velocities[self._object_vi]
        return q, v

    def contacts(self) -> list[Contact]:
        """Every contact on the object at the last step (hand links and table), from Drake's
        contact results."""
        results = self.plant.get_contact_results_output_port().Eval(self._context)
        out = []
        for i in range(results.num_hydroelastic_contacts()):
            info = results.hydroelastic_contact_info(i)
            surface = info.contact_surface()
            on_m = info.F_Ac_W()  # on the body of geometry M, at the centroid
            sign = 1.0 if surface.id_M() == self._object_geometry else -1.0
            other = surface.id_N() if sign > 0 else surface.id_M()
            if sign < 0 and surface.id_N() != self._object_geometry:
                continue  # hand against hand
            out.append(self._contact(other, np.asarray(surface.centroid()),
                                     sign * np.asarray(on_m.translational()),
                                     sign * np.asarray(on_m.rotational())))
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            if self._object_geometry not in (pair.id_A, pair.id_B):
                continue
            sign = 1.0 if pair.id_B == self._object_geometry else -1.0  # the force is on B
            other = pair.id_A if sign > 0 else pair.id_B
            out.append(self._contact(other, np.asarray(info.contact_point()),
                                     sign * np.asarray(info.contact_force()), np.zeros(3)))
        return out

    def _contact(self, other: Any, point: np.ndarray, force: np.ndarray, torque: np.ndarray
                 ) -> Contact:
        link = self._link_of.get(other)
        return Contact("table" if link is None else "hand", link or "", point, force, torque)

    def tactile(self) -> np.ndarray:
        """(4, 3): the force of each fingertip on the object, world frame, noise-free [N]."""
        forces = np.zeros((N_FINGERS, 3))
        self._last_contacts = self.contacts()
        for contact in self._last_contacts:
            slot = self._tip_slot.get(contact.link)
            if slot is not None:
                forces[slot] += contact.force
        return forces

    def observe(self) -> Observation:
        """The current state, and the tactile forces with their noise (if any)."""
        q, v = self.state()
        return sensed(self.t, q, v, self.tactile(), self.settings.tactile_noise, self._rng)

    def divergence(self) -> str | None:
        """A one-line reason if the simulation has left its valid range, else None."""
        q, v = self.state()
        return divergence_reason(self.system, self.settings, q, v, self.t,
                                 self._object_start if self.free_object else None)

    # ---------------------------------------------------- dynamics and sensing
    def hand_mass_matrix(self) -> np.ndarray:
        """(16, 16) joint-space inertia of the hand at its current posture, system order."""
        return self.plant.CalcMassMatrix(self._context)[np.ix_(self._hand_vi, self._hand_vi)]

    def hand_gravity(self) -> np.ndarray:
        """(16,) joint torques that hold the hand against gravity at rest, system order."""
        return -self.plant.CalcGravityGeneralizedForces(self._context)[self._hand_vi]

    def _query(self) -> Any:
        return self.scene_graph.get_query_output_port().Eval(self._scene_context)

    def _nearest(self, query: Any, geometry: Any) -> tuple[float, np.ndarray, np.ndarray,
                                                           np.ndarray]:
        """Signed distance of a hand geometry to the object, its witness points on the hand
        and on the object (world) and the normal from the object towards the hand."""
        pair = query.ComputeSignedDistancePairClosestPoints(geometry, self._object_geometry)
        on_hand = query.GetPoseInWorld(geometry) @ pair.p_ACa
        on_object = query.GetPoseInWorld(self._object_geometry) @ pair.p_BCb
        return pair.distance, on_hand, on_object, np.asarray(pair.nhat_BA_W)

    def blocked_directions(self, q: np.ndarray) -> np.ndarray:
        """(m, 16): one row ``g = J(p)' n`` per fingertip touching the object.

        ``p`` is the centroid of the fingertip's contacts of the last step
        weighted by their normal forces, ``n`` the normal from the object
        towards the fingertip (nearest points); ``J(p)`` is Pinocchio's at
        ``q``, as in `PyBulletEnv.blocked_directions`.
        """
        touching: dict[int, list] = {}
        query = None
        for contact in self._last_contacts:  # those of the last observation
            slot = self._tip_slot.get(contact.link)
            if slot is None:
                continue
            if slot not in touching:
                query = query or self._query()
                normal = self._nearest(query, self._tip_geometries[slot])[3]
                touching[slot] = [0.0, np.zeros(3), normal]
            force = -contact.force @ touching[slot][2]  # pushes the object against the normal
            if force > 0.0:
                touching[slot][0] += force
                touching[slot][1] += force * contact.point
        return blocked_rows(self.system, self._kinematics, q,
                            {self._tip_joint[FINGERTIP_FRAMES[slot]]: sums
                             for slot, sums in touching.items() if sums[0] > 0.0})

    def fingertip_contacts(self, threshold: float | None = None) -> FingertipContacts:
        """Signed distance, nearest points and contact-point velocities of the four fingertips.

        From Drake's signed-distance query between each fingertip and the
        object, within `threshold` [m] (phi = inf beyond it; None: the model's
        detection distance), and the bodies' velocities in the plant's state.
        """
        if threshold is None:
            threshold = self.system.detection_distance
        query = self._query()
        plant, context = self.plant, self._context
        object_velocity = plant.EvalBodySpatialVelocityInWorld(context, self._object)
        object_origin = plant.EvalBodyPoseInWorld(context, self._object).translation()
        found = {}
        for k, geometry in enumerate(self._tip_geometries):
            distance, p_finger, p_object, n = self._nearest(query, geometry)
            if distance >= threshold:
                continue
            body = self._tip_bodies[k]
            tip = plant.EvalBodySpatialVelocityInWorld(context, body)
            origin = plant.EvalBodyPoseInWorld(context, body).translation()
            v_finger = tip.translational() + np.cross(tip.rotational(), p_finger - origin)
            v_object = (object_velocity.translational()
                        + np.cross(object_velocity.rotational(), p_object - object_origin))
            found[k] = (distance, p_finger, p_object, n, v_finger - v_object)
        return FingertipContacts.found(found)

    def body_contacts(self) -> BodyContacts:
        """Per body of `allegro.BODIES`: within ``CONTACT_DISTANCE`` of the object (nearest
        points), and its contact force on the object at the last step (world) [N]."""
        query = self._query()
        near = np.array([self._nearest(query, g)[0] < CONTACT_DISTANCE
                         for g in self._body_geometries])
        force = np.zeros((len(self._body_slot), 3))
        hand = [c for c in self._last_contacts if c.link in self._body_slot]
        for contact in hand:
            force[self._body_slot[contact.link]] += contact.force
        moment = axial_moments(self.system, self.state()[0],
                               [self._body_slot[c.link] for c in hand],
                               [c.point for c in hand], [c.force for c in hand],
                               len(force), [c.torque for c in hand])
        return BodyContacts(near, force, moment)

    def fingertip_positions(self) -> np.ndarray:
        """(4, 3) positions of the fingertip frames (index, middle, ring, thumb), world frame."""
        return np.array([self.plant.EvalBodyPoseInWorld(self._context, body).translation()
                         for body in self._tip_bodies])

    def apply_force(self, target: str, force: np.ndarray, torque: np.ndarray | None = None
                    ) -> None:
        """A world-frame force (and torque) for the next step, at the target's COM.

        `target` is ``"object"``, a finger (``"index"``, ``"middle"``,
        ``"ring"``, ``"thumb"``: its distal link) or a hand link's name.
        """
        if target == "object":
            body = self._object
        elif target in self._distal:
            body = self._distal[target]
        elif target in self._hand_bodies:
            body = self._hand_bodies[target]
        else:
            raise ValueError(f"unknown target {target!r}: 'object', a finger of {FINGERS} "
                             "or a hand link")
        self._pending.append((body, np.asarray(force, dtype=float),
                              np.zeros(3) if torque is None else np.asarray(torque, dtype=float)))

    def close(self) -> None:
        """Nothing to release (the plant lives in this process); for `with` blocks."""
        self._pending.clear()

    def __enter__(self) -> DrakeEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

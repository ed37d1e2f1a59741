"""PyBullet as the "real" physics of a closed loop: the hand and the object at 1 kHz.

`PyBulletEnv(system)` builds the system's scene in PyBullet from the same
models as the planner's: the hand from example-robot-data's
``allegro_right_hand`` URDF (a temporary copy with absolute mesh paths and the
system's joint limits), the object and the table from the geometry of
``system.scene.collision_model`` (same shapes, dimensions and placements as
the model; the valve is a true capsule, a mesh the convex hull of the same
vertices) and the object's inertia from ``system.model``. It meets the `Plant` protocol with ``input = TORQUE``.

Conventions (those of `crocoddyl_cqdc.sim.plant`):

- world frame = the hand's base frame (``palm_link`` at the origin, identity
  orientation); gravity = ``system.model.gravity``;
- ``q``/``v`` in the system's (Pinocchio's) order: object first, then the
  16 hand joints in Pinocchio's order (index 0..3, thumb 12..15, middle
  4..7, ring 8..11): every mapping to PyBullet is by joint name;
- a free object's ``q`` is position + quaternion (xyzw), its ``v`` the
  twist in the body's local frame (Pinocchio's free-flyer convention);
- ``tactile[i]`` is the force fingertip ``i`` (index, middle, ring, thumb)
  exerts ON the object, normal plus friction, world frame [N].

PyBullet facts this module relies on (pybullet 3.2.7, checked by
``tests/test_sim_bullet.py``):

- every joint starts with a locking velocity motor: disabled here
  (``VELOCITY_CONTROL`` with force 0); ``TORQUE_CONTROL`` lasts one
  ``stepSimulation``;
- the URDF's joint damping (3..10 N m s/rad) is applied explicitly and makes
  the light fingers chatter at 1 kHz: zeroed, as are the default link
  damping (0.04) and the default friction 0.5 (PyBullet multiplies the two
  bodies' coefficients);
- URDF effort limits are not enforced: torques are clamped here;
- ``getContactPoints`` forces are impulses over the step divided by the step:
  no substeps. ``contactNormalOnB`` points from B to A; the friction
  ``lateralFriction1 * dir1 + lateralFriction2 * dir2`` acts on the body
  that comes first in Bullet's contact manifold, whatever the query order:
  the one created first, unless exactly one of the two has a compound shape
  (a collision shape whose frame is not its link's inertial frame, as
  PyBullet makes them), which then comes first. The object is built
  without one (a hinge object's link frame is the hinge's, turned by the
  geometry's rotation; its inertial and collision frames both sit at the
  centre of mass, off the hinge's axis if the hinge point is), so the
  friction acts on the hand, created first, and on the object against the
  table (signs checked by a static test, by the hinges' torque balance, on
  an off-axis hinge too, and by a probe of the rule itself);
- link inertias: ``URDF_USE_INERTIA_FROM_FILE`` gives zero inertia tensors in
  this PyBullet, so PyBullet computes them from the collision boxes and the
  URDF masses; the joint-space inertia is 10-20 % below Pinocchio's, which
  is why `hand_mass_matrix` exposes the plant's own.

Every hand link collides with the object here, while the model has the
fingertip pairs only.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..systems.allegro import BODIES, CONTACT_DISTANCE, DISTAL_LINKS, FINGERS, FINGERTIP_FRAMES, N_FINGERS
from ._pybullet import pybullet as pb
from .divergence import divergence_reason
from .hand_urdf import hand_urdf
from .plant import (BodyContacts, FingertipContacts, Observation, PlantInput, axial_moments,
                    blocked_rows, clamped_torque, sensed)
from .settings import PyBulletSettings

FINGERTIP_LINKS = FINGERTIP_FRAMES
"""Fingertip links (12 mm spheres) of the index, middle, ring and thumb."""


@dataclass(frozen=True)
class Contact:
    """One PyBullet contact point on the object, from the last step.

    ``normal`` points from the object towards the other body; ``force`` is
    the force on the object, ``-normal_force * normal + friction`` [N].
    """

    other: str  # "hand" or "table"
    link: str  # the hand's link name, or "" for the table
    position_on_object: np.ndarray
    position_on_other: np.ndarray
    normal: np.ndarray
    distance: float
    normal_force: float
    friction: np.ndarray  # friction force on the object, world frame
    force: np.ndarray


def _quat_xyzw(rotation: np.ndarray) -> list[float]:
    return list(pin.Quaternion(rotation).coeffs())  # x, y, z, w


class PyBulletEnv:
    """The system's hand and object in PyBullet, stepped by joint torques."""

    input = PlantInput.TORQUE

    def __init__(self, system: Any, settings: PyBulletSettings = PyBulletSettings(),
                 gui: bool = False, seed: int = 0) -> None:
        self.system = system
        self.settings = settings
        self.dt = float(settings.time_step)
        self.friction = system.spec.friction if settings.friction is None else settings.friction
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self._client = pb.connect(pb.GUI if gui else pb.DIRECT)
        self._pending: list[tuple[int, int, np.ndarray, np.ndarray | None]] = []
        self.t = 0.0
        self.last_torque = np.zeros(len(system.hand_q))  # the clamped torques of the last step
        self._hand_points: tuple = ()  # hand-object contact points of the last `tactile`
        self._observed_q = np.array(system.q0, dtype=float)  # of the last `observe`
        try:
            self._build()
        except Exception:
            pb.disconnect(self._client)
            raise
        self.reset(system.q0)

    # ------------------------------------------------------------------ build
    def _build(self) -> None:
        s, c, model = self.settings, self._client, self.system.model
        pb.resetSimulation(physicsClientId=c)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=s.time_step, numSubSteps=0, numSolverIterations=s.solver_iterations,
            enableConeFriction=int(s.cone_friction), erp=s.erp, contactERP=s.contact_erp,
            frictionERP=s.friction_erp, deterministicOverlappingPairs=int(s.deterministic_pairs),
            physicsClientId=c)
        pb.setGravity(*np.asarray(model.gravity.linear, dtype=float), physicsClientId=c)

        # The hand, first: its body id is the smallest (friction signs depend on it).
        flags = pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS | (
            pb.URDF_USE_SELF_COLLISION if s.self_collision else 0)
        with tempfile.TemporaryDirectory() as directory:
            self.hand = pb.loadURDF(hand_urdf(model, directory), [0, 0, 0], [0, 0, 0, 1],
                                    useFixedBase=True, flags=flags, physicsClientId=c)
        links = {pb.getJointInfo(self.hand, i, physicsClientId=c)[12].decode(): i
                 for i in range(pb.getNumJoints(self.hand, physicsClientId=c))}
        joints = {pb.getJointInfo(self.hand, i, physicsClientId=c)[1].decode(): i
                  for i in range(pb.getNumJoints(self.hand, physicsClientId=c))}
        self.link_index = links
        self.link_name = {i: name for name, i in links.items()}
        self.link_name[-1] = "palm_link"
        names_by_q = {model.idx_qs[j]: model.names[j] for j in range(1, model.njoints)}
        self.hand_joint_names = tuple(names_by_q[int(iq)] for iq in self.system.hand_q)
        self._hand_joints = [joints[name] for name in self.hand_joint_names]
        movable = [i for i in range(pb.getNumJoints(self.hand, physicsClientId=c))
                   if pb.getJointInfo(self.hand, i, physicsClientId=c)[2] != pb.JOINT_FIXED]
        # Position in PyBullet's movable-joint order (mass matrix, inverse dynamics)
        # of each hand joint in the system's order.
        self._bullet_order = np.array([movable.index(j) for j in self._hand_joints])
        self._to_bullet = np.argsort(self._bullet_order)  # system order -> bullet order
        self._fingertips = [links[name] for name in FINGERTIP_LINKS]
        self._tip_slot = {link: k for k, link in enumerate(self._fingertips)}
        self._tip_joint = {links[name]: model.frames[model.getFrameId(name)].parentJoint
                           for name in FINGERTIP_LINKS}
        self._distal = {finger: links[name] for finger, name in zip(FINGERS, DISTAL_LINKS)}
        self._body_slot = {-1 if link == "palm_link" else links[link]: k
                           for k, link in enumerate(BODIES.values())}
        for i in range(-1, pb.getNumJoints(self.hand, physicsClientId=c)):
            pb.changeDynamics(self.hand, i, lateralFriction=1.0, spinningFriction=0.0,
                              rollingFriction=0.0, restitution=s.restitution,
                              linearDamping=0.0, angularDamping=0.0,
                              jointDamping=s.joint_damping, physicsClientId=c)
        n = len(self._hand_joints)
        pb.setJointMotorControlArray(self.hand, self._hand_joints, pb.VELOCITY_CONTROL,
                                     targetVelocities=[0.0] * n, forces=[0.0] * n,
                                     physicsClientId=c)
        self._kinematics = model.createData()

        self._build_object()
        self._build_table()

    def _object_shape(self, geometry: pin.GeometryObject, com: np.ndarray) -> int:
        """The collision shape of `geometry`, its frame at `com` in its link's frame.

        The link's inertial frame must be at `com` too, with the link's
        orientation: a shape whose frame is not its link's inertial frame is a
        compound shape in PyBullet, and a compound body comes first in its
        contact manifolds, which flips the reported friction against the
        fingertips (see `_friction_sign`).
        """
        shape, c = geometry.geometry, self._client
        frame = {"collisionFramePosition": list(com), "physicsClientId": c}
        if isinstance(shape, coal.Sphere):
            return pb.createCollisionShape(pb.GEOM_SPHERE, radius=shape.radius, **frame)
        if isinstance(shape, coal.Box):
            return pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(shape.halfSide), **frame)
        if isinstance(shape, coal.Capsule):  # both along z; PyBullet's height = 2 halfLength
            return pb.createCollisionShape(pb.GEOM_CAPSULE, radius=shape.radius,
                                           height=2 * shape.halfLength, **frame)
        if isinstance(shape, coal.Cylinder):
            return pb.createCollisionShape(pb.GEOM_CYLINDER, radius=shape.radius,
                                           height=2 * shape.halfLength, **frame)
        if isinstance(shape, coal.ConvexBase):  # PyBullet's convex hull of the same vertices
            hull = pb.createCollisionShape(pb.GEOM_MESH, vertices=np.asarray(shape.points()).tolist(),
                                           **frame)
            # Its 1 mm collision margin inflates it. changeDynamics sets a base's margin but
            # not a link's: set it on the shape through a body that has it as its base (its
            # inertial frame at `com`, so that the base's shape is the hull itself).
            holder = pb.createMultiBody(0.0, hull, -1, baseInertialFramePosition=list(com),
                                        physicsClientId=c)
            pb.changeDynamics(holder, -1, collisionMargin=0.0, physicsClientId=c)
            pb.removeBody(holder, physicsClientId=c)
            return hull
        raise NotImplementedError(f"no PyBullet shape for {type(shape).__name__}")

    def _build_object(self) -> None:
        s, c, system = self.settings, self._client, self.system
        model, collision = system.model, system.scene.collision_model
        geometry = collision.geometryObjects[collision.getGeometryId(system.scene.object_geometry)]
        jid = system.object_joint_id
        inertia = model.inertias[jid]
        placement = geometry.placement  # in the joint's frame, as the inertia
        # PyBullet places a link's collider at its inertial frame: the object's
        # shape is no compound only if that frame and the geometry's frame are one
        # (see `_object_shape`), at the centre of mass, along the principal axes.
        rotation = placement.rotation
        inertia_local = rotation.T @ inertia.inertia @ rotation
        if (np.linalg.norm(placement.translation - inertia.lever) > 1e-12
                or np.abs(inertia_local - np.diag(np.diag(inertia_local))).max() > 1e-12):
            raise NotImplementedError(
                f"object geometry {geometry.name!r}: PyBullet needs its frame at the object's "
                "COM, with the principal axes of inertia (else it makes a compound shape, "
                "whose reported friction has the other sign)")
        principal = s.object_mass_scale * np.diag(inertia_local)
        mass = s.object_mass_scale * inertia.mass
        # The COM in the link frame, the joint's turned by the geometry's rotation.
        com = rotation.T @ placement.translation
        shape = self._object_shape(geometry, com)
        self.free_object = system.free_object
        if self.free_object:
            if not placement.isIdentity(1e-12):
                raise NotImplementedError(f"a free object's geometry ({geometry.name!r}) "
                                          "must be placed at its frame")
            self.object = pb.createMultiBody(
                baseMass=mass, baseCollisionShapeIndex=shape,
                baseVisualShapeIndex=-1,
                basePosition=[0, 0, 0], baseOrientation=[0, 0, 0, 1],
                baseInertialFramePosition=[0, 0, 0],
                baseInertialFrameOrientation=[0, 0, 0, 1], physicsClientId=c)
            self._object_link = -1
            pb.changeDynamics(self.object, -1, localInertiaDiagonal=list(principal),
                              linearDamping=s.free_object_damping,
                              angularDamping=s.free_object_damping, physicsClientId=c)
        else:
            hinge = model.jointPlacements[jid]
            damping = s.hinge_damping if s.hinge_damping is not None else system.hinge_damping
            # The link frame is the hinge frame turned by the geometry's R; the
            # hinge axis, z of the hinge frame, is R'z in it; the COM (the
            # geometry's origin) is at `com` in it. The geometry's pose at angle
            # theta is hinge Rz(theta) placement, as in the model.
            self.object = pb.createMultiBody(
                baseMass=0.0, basePosition=list(hinge.translation),
                baseOrientation=_quat_xyzw(hinge.rotation),
                linkMasses=[mass], linkCollisionShapeIndices=[shape],
                linkVisualShapeIndices=[-1],
                linkPositions=[[0, 0, 0]], linkOrientations=[_quat_xyzw(rotation)],
                linkInertialFramePositions=[list(com)],
                linkInertialFrameOrientations=[[0, 0, 0, 1]],
                linkParentIndices=[0], linkJointTypes=[pb.JOINT_REVOLUTE],
                linkJointAxis=[list(rotation.T[:, 2])], useMaximalCoordinates=False,
                physicsClientId=c)
            self._object_link = 0
            pb.changeDynamics(self.object, 0, localInertiaDiagonal=list(principal),
                              linearDamping=0.0, angularDamping=0.0, jointDamping=damping,
                              physicsClientId=c)
            pb.setJointMotorControl2(self.object, 0, pb.VELOCITY_CONTROL, targetVelocity=0.0,
                                     force=0.0, physicsClientId=c)
            self.hinge_damping = damping
        for link in (-1, 0) if not self.free_object else (-1,):
            pb.changeDynamics(self.object, link, lateralFriction=self.friction,
                              spinningFriction=0.0, rollingFriction=0.0,
                              restitution=s.restitution, physicsClientId=c)

    def _build_table(self) -> None:
        c, scene = self._client, self.system.scene
        self.tables = []
        for name in scene.environment_geometries:
            g = scene.collision_model.geometryObjects[scene.collision_model.getGeometryId(name)]
            if g.parentJoint != 0 or not isinstance(g.geometry, coal.Box):
                raise NotImplementedError(f"environment geometry {name!r}: a fixed box only")
            shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(g.geometry.halfSide),
                                            physicsClientId=c)
            body = pb.createMultiBody(0.0, shape, -1, list(g.placement.translation),
                                      _quat_xyzw(g.placement.rotation), physicsClientId=c)
            pb.changeDynamics(body, -1, lateralFriction=1.0, spinningFriction=0.0,
                              rollingFriction=0.0, restitution=self.settings.restitution,
                              physicsClientId=c)
            self.tables.append(body)

    # -------------------------------------------------------------- the plant
    def reset(self, q: np.ndarray) -> Observation:
        """Object and hand at `q` (the system's order), at rest, time 0; reseed the noise."""
        q = np.asarray(q, dtype=float)
        system, c = self.system, self._client
        if q.shape != (system.nq,):
            raise ValueError(f"q has shape {q.shape}, expected ({system.nq},)")
        for joint, angle in zip(self._hand_joints, q[system.hand_q]):
            pb.resetJointState(self.hand, joint, float(angle), 0.0, physicsClientId=c)
        q_object = q[system.object_q]
        if self.free_object:
            quat = q_object[3:] / np.linalg.norm(q_object[3:])
            pb.resetBasePositionAndOrientation(self.object, list(q_object[:3]), list(quat),
                                               physicsClientId=c)
            pb.resetBaseVelocity(self.object, [0, 0, 0], [0, 0, 0], physicsClientId=c)
            self._object_start = q_object[:3].copy()
        else:
            pb.resetJointState(self.object, 0, float(q_object[0]), 0.0, physicsClientId=c)
            self._object_start = None
        self._pending.clear()
        self.t = 0.0
        self._rng = np.random.default_rng(self.seed)
        return self.observe()

    def step(self, tau: np.ndarray) -> Observation:
        """One ``stepSimulation`` under the 16 hand torques (system order), clamped."""
        tau = clamped_torque(tau, self.settings.torque_limit, len(self._hand_joints))
        c = self._client
        self.last_torque = tau
        pb.setJointMotorControlArray(self.hand, self._hand_joints, pb.TORQUE_CONTROL,
                                     forces=tau.tolist(), physicsClientId=c)
        for body, link, force, torque in self._pending:
            if force is not None:
                position = self._com(body, link)
                pb.applyExternalForce(body, link, force.tolist(), position.tolist(),
                                      pb.WORLD_FRAME, physicsClientId=c)
            if torque is not None:
                pb.applyExternalTorque(body, link, torque.tolist(), pb.WORLD_FRAME,
                                       physicsClientId=c)
        self._pending.clear()
        pb.stepSimulation(physicsClientId=c)
        self.t += self.dt
        return self.observe()

    def _com(self, body: int, link: int) -> np.ndarray:
        if link == -1:
            return np.array(pb.getBasePositionAndOrientation(body, physicsClientId=self._client)[0])
        return np.array(pb.getLinkState(body, link, computeForwardKinematics=True,
                                        physicsClientId=self._client)[0])

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` in the system's order, noise-free."""
        system, c = self.system, self._client
        q = np.empty(system.nq)
        v = np.empty(system.nv)
        states = pb.getJointStates(self.hand, self._hand_joints, physicsClientId=c)
        q[system.hand_q] = [st[0] for st in states]
        v[system.hand_v] = [st[1] for st in states]
        if self.free_object:
            position, quat = pb.getBasePositionAndOrientation(self.object, physicsClientId=c)
            linear, angular = pb.getBaseVelocity(self.object, physicsClientId=c)
            rotation = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
            q[system.object_q] = (*position, *quat)
            v[system.object_v] = np.concatenate([rotation.T @ linear, rotation.T @ angular])
        else:
            angle, rate = pb.getJointState(self.object, 0, physicsClientId=c)[:2]
            q[system.object_q] = angle
            v[system.object_v] = rate
        return q, v

    def tactile(self) -> np.ndarray:
        """(4, 3): the force of each fingertip on the object, world frame, noise-free [N]."""
        forces = np.zeros((N_FINGERS, 3))
        sign = self._friction_sign(self.hand)
        # Kept for `blocked_directions`: the points change only when the simulation steps.
        self._hand_points = pb.getContactPoints(self.hand, self.object,
                                                physicsClientId=self._client)
        for point in self._hand_points:
            slot = self._tip_slot.get(point[3])
            if slot is None:
                continue
            # Normal on the object (B): -f_n n_B (n_B points from B to A).
            forces[slot] -= point[9] * np.asarray(point[7])
            forces[slot] += sign * (point[10] * np.asarray(point[11])
                                    + point[12] * np.asarray(point[13]))
        return forces

    def _friction_sign(self, other: int) -> float:
        """Sign of PyBullet's reported friction as a force on the object, against `other`.

        PyBullet's friction acts on the body created first (the smaller id)
        or on the one with a compound shape: the object's never is one
        (`_object_shape`), and the hand, whose links may be, is created first.
        """
        return 1.0 if self.object < other else -1.0

    def observe(self) -> Observation:
        """The current state, and the tactile forces with their noise (if any)."""
        q, v = self.state()
        self._observed_q = q  # where `body_contacts` takes the moments' axis
        return sensed(self.t, q, v, self.tactile(), self.settings.tactile_noise, self._rng)

    def divergence(self) -> str | None:
        """A one-line reason if the simulation has left its valid range, else None
        (`divergence.divergence_reason`)."""
        q, v = self.state()
        return divergence_reason(self.system, self.settings, q, v, self.t, self._object_start)

    # ---------------------------------------------------- dynamics and sensing
    def _hand_q_bullet(self) -> list[float]:
        states = pb.getJointStates(self.hand, self._hand_joints, physicsClientId=self._client)
        q = np.array([st[0] for st in states])
        return q[self._to_bullet].tolist()

    def hand_mass_matrix(self) -> np.ndarray:
        """(16, 16) joint-space inertia of the hand at its current posture, system order."""
        M = np.array(pb.calculateMassMatrix(self.hand, self._hand_q_bullet(),
                                            physicsClientId=self._client))
        return M[np.ix_(self._bullet_order, self._bullet_order)]

    def hand_gravity(self) -> np.ndarray:
        """(16,) joint torques that hold the hand against gravity at rest, system order."""
        zero = [0.0] * len(self._hand_joints)
        tau = np.array(pb.calculateInverseDynamics(self.hand, self._hand_q_bullet(), zero, zero,
                                                   physicsClientId=self._client))
        return tau[self._bullet_order]

    def contacts(self) -> list[Contact]:
        """Every contact point on the object after the last step (hand links and table)."""
        result = []
        c = self._client
        for other in [self.hand, *self.tables]:
            sign = self._friction_sign(other)
            for point in pb.getContactPoints(other, self.object, physicsClientId=c):
                normal = np.asarray(point[7])  # from the object (B) towards the other (A)
                friction = sign * (point[10] * np.asarray(point[11])
                                   + point[12] * np.asarray(point[13]))
                result.append(Contact(
                    other="hand" if other == self.hand else "table",
                    link=self.link_name[point[3]] if other == self.hand else "",
                    position_on_object=np.asarray(point[6]),
                    position_on_other=np.asarray(point[5]),
                    normal=normal, distance=point[8], normal_force=point[9],
                    friction=friction, force=-point[9] * normal + friction))
        return result

    def body_contacts(self) -> BodyContacts:
        """Per body of `allegro.BODIES`: within ``CONTACT_DISTANCE`` of the object (closest
        points), its contact force on the object at the last step (world) [N] and the
        force's moment about the object's task axis [N m] (at the last observation's
        configuration)."""
        near = np.zeros(len(self._body_slot), dtype=bool)
        for point in pb.getClosestPoints(self.hand, self.object, CONTACT_DISTANCE,
                                         linkIndexB=self._object_link,
                                         physicsClientId=self._client):
            slot = self._body_slot.get(point[3])
            if slot is not None and point[8] < CONTACT_DISTANCE:
                near[slot] = True
        force = np.zeros((len(self._body_slot), 3))
        sign = self._friction_sign(self.hand)
        slots, points, forces = [], [], []
        for point in self._hand_points:  # those of the last observation
            slot = self._body_slot.get(point[3])
            if slot is not None:
                f = -point[9] * np.asarray(point[7]) + sign * (
                    point[10] * np.asarray(point[11]) + point[12] * np.asarray(point[13]))
                force[slot] += f
                slots.append(slot)
                points.append(point[6])  # positionOnB: on the object
                forces.append(f)
        moment = axial_moments(self.system, self._observed_q, slots, points, forces, len(force))
        return BodyContacts(near, force, moment)

    def blocked_directions(self, q: np.ndarray) -> np.ndarray:
        """(m, 16): one row ``g = J(p)' n`` per fingertip touching the object.

        ``p`` and ``n`` are the fingertip's contact point and normal (towards
        the fingertip) of the last step, averaged over its points with their
        normal forces as weights; ``J(p)`` (3 x 16) is the Jacobian of ``p``
        fixed to the fingertip, from Pinocchio at the system configuration
        ``q``. So ``g' qdot`` is the rate at which the fingertip leaves the
        surface: the direction the object blocks (`JointPD`'s
        ``prediction="contact"``). Fingertips only, the links the tactile
        sensors cover: with every link's box contacts as well, which come and
        go from step to step, the PD flung a finger 0.9 rad off its target.
        """
        touching: dict[int, list[np.ndarray]] = {}
        for point in self._hand_points:  # those of the last observation (each step makes one)
            force = point[9]
            if force <= 0.0 or point[3] not in self._tip_slot:
                continue
            # contactNormalOnB points from the object (B) towards the fingertip (A).
            sums = touching.setdefault(point[3], [0.0, np.zeros(3), np.zeros(3)])
            sums[0] += force
            sums[1] += force * np.asarray(point[5])
            sums[2] += force * np.asarray(point[7])
        return blocked_rows(self.system, self._kinematics, q,
                            {self._tip_joint[link]: sums for link, sums in touching.items()})

    def fingertip_contacts(self, threshold: float | None = None) -> FingertipContacts:
        """Signed distance, nearest points and contact-point velocities of the four fingertips.

        From ``getClosestPoints`` within `threshold` [m] (phi = inf beyond it;
        None: the model's detection distance) and the links' velocities in the
        simulator's state.
        """
        c = self._client
        if threshold is None:
            threshold = self.system.detection_distance
        nearest: dict[int, tuple] = {}
        for k, link in enumerate(self._fingertips):
            points = pb.getClosestPoints(self.hand, self.object, threshold, linkIndexA=link,
                                         linkIndexB=self._object_link, physicsClientId=c)
            if points:
                nearest[k] = min(points, key=lambda point: point[8])
        if not nearest:
            return FingertipContacts.found({})
        com, linear, angular = self._object_twist()
        states = pb.getLinkStates(self.hand, self._fingertips, computeLinkVelocity=1,
                                  computeForwardKinematics=1, physicsClientId=c)
        found = {}
        for k, point in nearest.items():
            on_finger, on_object = np.asarray(point[5]), np.asarray(point[6])
            state = states[k]
            v_finger = np.asarray(state[6]) + _cross(state[7], on_finger - state[0])
            v_object = linear + _cross(angular, on_object - com)
            # point[7]: the normal from the object (B) towards the fingertip (A)
            found[k] = (point[8], on_finger, on_object, np.asarray(point[7]), v_finger - v_object)
        return FingertipContacts.found(found)

    def _object_twist(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """COM position, COM velocity and angular velocity of the object, world frame."""
        c = self._client
        if self.free_object:
            com = np.asarray(pb.getBasePositionAndOrientation(self.object, physicsClientId=c)[0])
            linear, angular = pb.getBaseVelocity(self.object, physicsClientId=c)
            return com, np.asarray(linear), np.asarray(angular)
        state = pb.getLinkState(self.object, 0, computeLinkVelocity=1,
                                computeForwardKinematics=1, physicsClientId=c)
        return np.asarray(state[0]), np.asarray(state[6]), np.asarray(state[7])

    def fingertip_positions(self) -> np.ndarray:
        """(4, 3) positions of the fingertip frames (index, middle, ring, thumb), world frame."""
        states = pb.getLinkStates(self.hand, self._fingertips, computeForwardKinematics=1,
                                  physicsClientId=self._client)
        return np.array([st[4] for st in states])

    def apply_force(self, target: str, force: np.ndarray, torque: np.ndarray | None = None
                    ) -> None:
        """A world-frame force (and torque) for the next step, at the target's COM.

        `target` is ``"object"``, a finger (``"index"``, ``"middle"``,
        ``"ring"``, ``"thumb"``: its distal link) or a hand link's name.
        """
        if target == "object":
            body, link = self.object, self._object_link
        elif target in self._distal:
            body, link = self.hand, self._distal[target]
        elif target in self.link_index:
            body, link = self.hand, self.link_index[target]
        else:
            raise ValueError(f"unknown target {target!r}: 'object', a finger of {FINGERS} "
                             "or a hand link")
        self._pending.append((body, link, np.asarray(force, dtype=float),
                              None if torque is None else np.asarray(torque, dtype=float)))

    def close(self) -> None:
        """Disconnect from PyBullet."""
        if self._client is not None and self._client >= 0:
            pb.disconnect(self._client)
            self._client = -1

    def __enter__(self) -> PyBulletEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _cross(a, b) -> np.ndarray:
    """``a x b`` of two 3-vectors: np.cross's arithmetic (the same numbers) without its
    axis handling, which costs about 50 us a call (8 calls a controller tick)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])

"""MuJoCo as the "real" physics of a closed loop: the hand and the object at 1 kHz.

`MuJoCoEnv(system)` steps the scene of `mujoco_scene.compile_scene` (the same
URDF, shapes, placements and inertias as the planner's and PyBullet's) under
the 16 hand torques, with MuJoCo's own soft contact (`MuJoCoSettings`). It
meets the `TorquePlant` protocol, with the conventions of
`crocoddyl_cqdc.sim.plant`:

- ``q``/``v`` in the system's (Pinocchio's) order, mapped to MuJoCo's by
  joint name (MuJoCo orders the hand joints numerically, Pinocchio index,
  thumb, middle, ring);
- a free object's ``q`` is position + quaternion xyzw (MuJoCo's qpos has
  wxyz) and its ``v`` the twist in its local frame: MuJoCo's free-joint qvel
  is the origin's velocity in the world frame, then the angular velocity in
  the local frame, so only the linear part turns by ``R'``;
- ``tactile[i]`` is the force fingertip ``i`` exerts on the object, world
  frame [N], from MuJoCo's contact results (`mujoco.mj_contactForce`).

MuJoCo facts this module relies on (checked by ``tests/test_sim_mujoco.py``):

- after ``mj_step`` the data holds the contacts and the constraint forces of
  the step just taken, and positions one step old: `step` recomputes the
  kinematics (``mj_kinematics``, ``mj_comPos``) at the new state and leaves
  the step's contacts, as PyBullet reports the contact points of its step;
- a contact's frame has the normal first, from ``geom1`` to ``geom2``, and
  ``mj_contactForce`` gives the force on ``geom2`` in that frame (normal,
  then the two tangents);
- the hand's joint-space inertia is ``qM`` after ``mj_crb`` (no armature
  here), its gravity torques ``mj_rne`` at zero velocity, computed on a
  second `mujoco.MjData` so the stepped one keeps its velocities.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import pinocchio as pin

from ..systems.allegro import BODIES, CONTACT_DISTANCE, DISTAL_LINKS, FINGERS, FINGERTIP_FRAMES, N_FINGERS
from .divergence import divergence_reason
from .mujoco_scene import OBJECT, compile_scene, wxyz
from .plant import (BodyContacts, FingertipContacts, Observation, PlantInput, axial_moments,
                    blocked_rows, clamped_torque, sensed)
from .settings import MuJoCoSettings


class MuJoCoEnv:
    """The system's hand and object in MuJoCo, stepped by joint torques."""

    input = PlantInput.TORQUE

    def __init__(self, system: Any, settings: MuJoCoSettings = MuJoCoSettings(),
                 seed: int = 0) -> None:
        self.system = system
        self.settings = settings
        self.dt = float(settings.time_step)
        self.friction = system.spec.friction if settings.friction is None else settings.friction
        self.seed = seed
        self.model = compile_scene(system, settings)
        self.data = mujoco.MjData(self.model)
        self._statics = mujoco.MjData(self.model)  # for the mass matrix and gravity
        self.free_object = system.free_object
        self.hand_joint_names = tuple(system.scene.hand_joint_names)
        m = self.model
        joints = [m.joint(name) for name in self.hand_joint_names]
        self._hand_qpos = np.array([j.qposadr[0] for j in joints])
        self._hand_dof = np.array([j.dofadr[0] for j in joints])
        self._motors = np.array([m.actuator(name).id for name in self.hand_joint_names])
        joint = m.joint(system.scene.object_joint)
        self._object_qpos, self._object_dof = int(joint.qposadr[0]), int(joint.dofadr[0])
        self._object_body = m.body(OBJECT).id
        self._object_geom = m.geom(OBJECT).id
        # Each hand body's one collision geometry, and its slot among `allegro.BODIES`.
        geom_of = {int(m.geom_bodyid[g]): g for g in range(m.ngeom)}
        self._body_geoms = np.array([geom_of[m.body(link).id] for link in BODIES.values()])
        self._body_slot = {int(g): k for k, g in enumerate(self._body_geoms)}
        self._tip_bodies = np.array([m.body(name).id for name in FINGERTIP_FRAMES])
        self._tip_geoms = np.array([geom_of[b] for b in self._tip_bodies])
        self._tip_slot = {int(g): k for k, g in enumerate(self._tip_geoms)}
        self._tip_joint = {int(g): system.model.frames[system.model.getFrameId(name)].parentJoint
                           for g, name in zip(self._tip_geoms, FINGERTIP_FRAMES)}
        self._bodies = {m.body(b).name: b for b in range(1, m.nbody)}
        self._distal = dict(zip(FINGERS, DISTAL_LINKS))
        self._kinematics = system.model.createData()
        self._force6 = np.zeros(6)
        self._fromto = np.zeros(6)
        self._jacp = np.zeros((3, m.nv))
        self._object_start: np.ndarray | None = None
        self.last_torque = np.zeros(len(self.hand_joint_names))
        self.t = 0.0
        self._rng = np.random.default_rng(seed)
        self.reset(system.q0)

    # -------------------------------------------------------------- the plant
    def reset(self, q: np.ndarray) -> Observation:
        """Object and hand at `q` (the system's order), at rest, time 0; reseed the noise."""
        q = np.asarray(q, dtype=float)
        system, m, d = self.system, self.model, self.data
        if q.shape != (system.nq,):
            raise ValueError(f"q has shape {q.shape}, expected ({system.nq},)")
        mujoco.mj_resetData(m, d)
        d.qpos[self._hand_qpos] = q[system.hand_q]
        q_object = q[system.object_q]
        if self.free_object:
            quaternion = q_object[3:] / np.linalg.norm(q_object[3:])
            d.qpos[self._object_qpos:self._object_qpos + 3] = q_object[:3]
            d.qpos[self._object_qpos + 3:self._object_qpos + 7] = wxyz(quaternion)
            self._object_start = q_object[:3].copy()
        else:
            d.qpos[self._object_qpos] = q_object[0]
        # Kinematics and the contacts of the state, with no forces yet (none has acted).
        mujoco.mj_forward(m, d)
        d.efc_force[:] = 0.0
        self.last_torque = np.zeros(len(self.hand_joint_names))
        self.t = 0.0
        self._rng = np.random.default_rng(self.seed)
        return self.observe()

    def step(self, tau: np.ndarray) -> Observation:
        """One ``mj_step`` under the 16 hand torques (system order), clamped."""
        tau = clamped_torque(tau, self.settings.torque_limit, len(self.hand_joint_names))
        m, d = self.model, self.data
        self.last_torque = tau
        d.ctrl[self._motors] = tau
        mujoco.mj_step(m, d)
        d.xfrc_applied[:] = 0.0  # a disturbance lasts one step, as on PyBullet
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        self.t += self.dt
        return self.observe()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` in the system's order, noise-free."""
        system, d = self.system, self.data
        q = np.empty(system.nq)
        v = np.empty(system.nv)
        q[system.hand_q] = d.qpos[self._hand_qpos]
        v[system.hand_v] = d.qvel[self._hand_dof]
        i, k = self._object_qpos, self._object_dof
        if self.free_object:
            w, x, y, z = d.qpos[i + 3:i + 7]
            rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
            q[system.object_q] = (*d.qpos[i:i + 3], x, y, z, w)
            v[system.object_v] = np.concatenate([rotation.T @ d.qvel[k:k + 3],
                                                 d.qvel[k + 3:k + 6]])
        else:
            q[system.object_q] = d.qpos[i]
            v[system.object_v] = d.qvel[k]
        return q, v

    def _object_contacts(self) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray, float]]:
        """``(other geometry, position, normal from the object to the other, force on the
        object, normal force)`` of each contact on the object of the last step."""
        m, d = self.model, self.data
        out = []
        for i in range(d.ncon):
            contact = d.contact[i]
            g1, g2 = int(contact.geom1), int(contact.geom2)
            if self._object_geom not in (g1, g2) or contact.efc_address < 0:
                continue
            mujoco.mj_contactForce(m, d, i, self._force6)
            frame = contact.frame.reshape(3, 3)  # rows: normal (geom1 -> geom2), tangents
            sign = 1.0 if g2 == self._object_geom else -1.0  # the force is on geom2
            out.append((g1 if sign > 0 else g2, contact.pos.copy(), -sign * frame[0],
                        sign * (frame.T @ self._force6[:3]), float(self._force6[0])))
        return out

    def _hand_object_contacts(self) -> list[tuple[int, np.ndarray, np.ndarray, np.ndarray, float]]:
        """`_object_contacts` with the hand's bodies."""
        return [c for c in self._object_contacts() if c[0] in self._body_slot]

    def contact_forces(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """``(other geometry's name, or its body's, position, force on the object)`` of every
        contact on the object of the last step (hand bodies and table), MuJoCo's report."""
        m = self.model
        return [(m.geom(geom).name or m.body(m.geom_bodyid[geom]).name, position, force)
                for geom, position, _, force, _ in self._object_contacts()]

    def tactile(self) -> np.ndarray:
        """(4, 3): the force of each fingertip on the object, world frame, noise-free [N]."""
        forces = np.zeros((N_FINGERS, 3))
        for geom, _, _, force, _ in self._hand_object_contacts():
            slot = self._tip_slot.get(geom)
            if slot is not None:
                forces[slot] += force
        return forces

    def observe(self) -> Observation:
        """The current state, and the tactile forces with their noise (if any)."""
        q, v = self.state()
        return sensed(self.t, q, v, self.tactile(), self.settings.tactile_noise, self._rng)

    def divergence(self) -> str | None:
        """A one-line reason if the simulation has left its valid range, else None
        (`divergence.divergence_reason`, PyBullet's rule)."""
        q, v = self.state()
        return divergence_reason(self.system, self.settings, q, v, self.t, self._object_start)

    # ---------------------------------------------------- dynamics and sensing
    def _static_state(self) -> mujoco.MjData:
        """The second data at the current configuration, at rest, its kinematics done."""
        m, s = self.model, self._statics
        s.qpos[:] = self.data.qpos
        s.qvel[:] = 0.0
        mujoco.mj_kinematics(m, s)
        mujoco.mj_comPos(m, s)
        return s

    def hand_mass_matrix(self) -> np.ndarray:
        """(16, 16) joint-space inertia of the hand at its current posture, system order."""
        m, s = self.model, self._static_state()
        mujoco.mj_crb(m, s)
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, s, full)
        return full[np.ix_(self._hand_dof, self._hand_dof)]

    def hand_gravity(self) -> np.ndarray:
        """(16,) joint torques that hold the hand against gravity at rest, system order."""
        m, s = self.model, self._static_state()
        mujoco.mj_comVel(m, s)
        bias = np.zeros(m.nv)
        mujoco.mj_rne(m, s, 0, bias)
        return bias[self._hand_dof]

    def body_contacts(self) -> BodyContacts:
        """Per body of `allegro.BODIES`: within ``CONTACT_DISTANCE`` of the object (nearest
        points), and its contact force on the object at the last step (world) [N]."""
        m, d = self.model, self.data
        near = np.zeros(len(self._body_geoms), dtype=bool)
        for k, geom in enumerate(self._body_geoms):
            distance = mujoco.mj_geomDistance(m, d, int(geom), self._object_geom,
                                              CONTACT_DISTANCE, None)
            near[k] = distance < CONTACT_DISTANCE
        force = np.zeros((len(self._body_geoms), 3))
        contacts = self._hand_object_contacts()
        for geom, _, _, on_object, _ in contacts:
            force[self._body_slot[geom]] += on_object
        # MuJoCo's contact point is midway between the surfaces: its moment arm is the
        # object's surface point's to within half the penetration.
        moment = axial_moments(self.system, self.state()[0],
                               [self._body_slot[c[0]] for c in contacts], [c[1] for c in contacts],
                               [c[3] for c in contacts], len(force))
        return BodyContacts(near, force, moment)

    def blocked_directions(self, q: np.ndarray) -> np.ndarray:
        """(m, 16): one row ``g = J(p)' n`` per fingertip touching the object.

        As `PyBulletEnv.blocked_directions`: ``p`` and ``n`` the fingertip's
        contact point and normal (towards the fingertip) of the last step,
        averaged over its contacts with their normal forces as weights,
        ``J(p)`` from Pinocchio at the system configuration ``q``.
        """
        touching: dict[int, list] = {}
        for geom, position, normal, _, normal_force in self._hand_object_contacts():
            if normal_force <= 0.0 or geom not in self._tip_slot:
                continue
            sums = touching.setdefault(geom, [0.0, np.zeros(3), np.zeros(3)])
            sums[0] += normal_force
            sums[1] += normal_force * position
            sums[2] += normal_force * normal
        return blocked_rows(self.system, self._kinematics, q,
                            {self._tip_joint[geom]: sums for geom, sums in touching.items()})

    def _point_velocity(self, body: int, point: np.ndarray) -> np.ndarray:
        mujoco.mj_jac(self.model, self.data, self._jacp, None, point, body)
        return self._jacp @ self.data.qvel

    def fingertip_contacts(self, threshold: float | None = None) -> FingertipContacts:
        """Signed distance, nearest points and contact-point velocities of the four fingertips.

        From ``mj_geomDistance`` within `threshold` [m] (phi = inf beyond it;
        None: the model's detection distance). The normal points from the
        object's nearest point to the fingertip sphere's centre (the
        outward normal there, also while the sphere penetrates).
        """
        m, d = self.model, self.data
        if threshold is None:
            threshold = self.system.detection_distance
        found = {}
        for k, (geom, body) in enumerate(zip(self._tip_geoms, self._tip_bodies)):
            distance = mujoco.mj_geomDistance(m, d, int(geom), self._object_geom, threshold,
                                              self._fromto)
            if distance >= threshold:
                continue
            on_finger, on_object = self._fromto[:3].copy(), self._fromto[3:].copy()
            outward = d.geom_xpos[geom] - on_object
            velocity = (self._point_velocity(int(body), on_finger)
                        - self._point_velocity(self._object_body, on_object))
            found[k] = (distance, on_finger, on_object, outward / np.linalg.norm(outward),
                        velocity)
        return FingertipContacts.found(found)

    def fingertip_positions(self) -> np.ndarray:
        """(4, 3) positions of the fingertip frames (index, middle, ring, thumb), world frame."""
        return self.data.xpos[self._tip_bodies].copy()

    def apply_force(self, target: str, force: np.ndarray, torque: np.ndarray | None = None
                    ) -> None:
        """A world-frame force (and torque) for the next step, at the target's COM.

        `target` is ``"object"``, a finger (``"index"``, ``"middle"``,
        ``"ring"``, ``"thumb"``: its distal link) or a hand link's name.
        """
        name = self._distal.get(target, target)
        if target == "object":
            body = self._object_body
        elif name in self._bodies and name != OBJECT:
            body = self._bodies[name]
        else:
            raise ValueError(f"unknown target {target!r}: 'object', a finger of {FINGERS} "
                             "or a hand link")
        self.data.xfrc_applied[body, :3] += np.asarray(force, dtype=float)
        if torque is not None:
            self.data.xfrc_applied[body, 3:] += np.asarray(torque, dtype=float)

    def close(self) -> None:
        """Nothing to release (MuJoCo's model and data are freed with the object)."""

    def __enter__(self) -> MuJoCoEnv:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

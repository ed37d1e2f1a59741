"""Per-fingertip contact geometry at a measured configuration.

For each fingertip ``i`` (index, middle, ring, thumb: the contact pairs
``system.fingertip_pairs``, ``"object_geom/fingertip_geom"``) at a configuration
``q`` (Pinocchio ordering, object first):

- ``phi[i]``: signed distance object-fingertip [m] (negative = penetration),
  from coal through ``pinocchio.computeDistances`` (signed distance enabled);
- ``normal[i]``: unit normal pointing from the object to the fingertip (so
  ``phi`` grows when they separate; the force of the fingertip on the object
  is along ``-normal``);
- ``p_object[i]``, ``p_finger[i]``: witness points on the object and on the
  fingertip, world frame [m];
- ``J[i]`` (3 x 16): translational Jacobian of the fingertip's witness point
  (as a point fixed to the fingertip) w.r.t. the hand joint velocities,
  world frame;
- ``G[i]`` (3 x n_o): Jacobian of the object's witness point (fixed to the
  object) w.r.t. the object's velocity (``v[object_v]``: the hinge rate, or
  the free-flyer twist in the local frame as Pinocchio defines it).

Both Jacobians come from one ``computeJointJacobians`` call: the WORLD
(spatial) Jacobian of the carrying joint, shifted to the witness point ``p``
with ``v_p = v_O + omega x p = [I, -[p]x] J_world v``. Buffers are
preallocated; a call costs one forward kinematics, four distance queries and
the Jacobians (tens of microseconds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..systems.allegro import N_FINGERS
from ..systems.kinematics import point_jacobian


@dataclass
class ContactFrames:
    """Contact geometry of the four fingertips at one configuration (arrays are reused)."""

    phi: np.ndarray  # (4,) [m]
    normal: np.ndarray  # (4, 3) object -> fingertip
    p_object: np.ndarray  # (4, 3) [m]
    p_finger: np.ndarray  # (4, 3) [m]
    J: np.ndarray  # (4, 3, 16)
    G: np.ndarray  # (4, 3, n_o)

    def normal_velocity(self, v_hand: np.ndarray, v_object: np.ndarray) -> np.ndarray:
        """``phidot[i] = n_i' (J_i v_hand - G_i v_object)`` [m/s] (positive = separating)."""
        rel = self.J @ v_hand - self.G @ v_object
        return np.einsum("ij,ij->i", self.normal, rel)


class ContactFrameComputer:
    """Evaluates `ContactFrames` for a system (`crocoddyl_cqdc.System`) at measured ``q``."""

    def __init__(self, system) -> None:
        self.model: pin.Model = system.model
        self.data = self.model.createData()
        self.geom_model: pin.GeometryModel = system.scene.collision_model
        self.geom_data = pin.GeometryData(self.geom_model)
        for req in self.geom_data.distanceRequests:
            req.enable_signed_distance = True
        names = [(g.name) for g in self.geom_model.geometryObjects]
        pairs = [system.pair_names[k] for k in system.fingertip_pairs]
        self.pair_index: list[int] = []
        self.finger_joint: list[int] = []
        for name in pairs:
            obj, other = name.split("/")
            a, b = names.index(obj), names.index(other)
            k = self.geom_model.findCollisionPair(pin.CollisionPair(a, b))
            if k >= len(self.geom_model.collisionPairs):
                raise ValueError(f"pair {name!r} is not a collision pair of the scene")
            cp = self.geom_model.collisionPairs[k]
            if cp.first != a:  # the normal must point object -> fingertip
                raise ValueError(f"pair {name!r} is stored fingertip-first")
            self.pair_index.append(k)
            self.finger_joint.append(self.geom_model.geometryObjects[b].parentJoint)
            self.object_joint = self.geom_model.geometryObjects[a].parentJoint
        self.object_v = np.asarray(system.object_v)
        self.hand_v = np.asarray(system.hand_v)
        n_o = self.object_v.size
        self.frames = ContactFrames(
            phi=np.zeros(N_FINGERS), normal=np.zeros((N_FINGERS, 3)),
            p_object=np.zeros((N_FINGERS, 3)), p_finger=np.zeros((N_FINGERS, 3)),
            J=np.zeros((N_FINGERS, 3, self.hand_v.size)), G=np.zeros((N_FINGERS, 3, n_o)))
        self._jac = np.zeros((6, self.model.nv))

    def compute(self, q: np.ndarray) -> ContactFrames:
        """Geometry at ``q`` (nq,). The returned object is overwritten by the next call."""
        m, d, gm, gd, f = self.model, self.data, self.geom_model, self.geom_data, self.frames
        pin.computeJointJacobians(m, d, q)  # also runs forward kinematics
        pin.updateGeometryPlacements(m, d, gm, gd)
        for i, k in enumerate(self.pair_index):
            res = gd.distanceResults[k]
            pin.computeDistance(gm, gd, k)
            f.phi[i] = res.min_distance
            n = np.asarray(res.normal)
            norm = np.linalg.norm(n)
            f.normal[i] = n / norm if norm > 0 else n
            f.p_object[i] = res.getNearestPoint1()
            f.p_finger[i] = res.getNearestPoint2()
            jf = pin.getJointJacobian(m, d, self.finger_joint[i], pin.WORLD)
            f.J[i] = point_jacobian(jf[:, self.hand_v], f.p_finger[i])
            if i == 0:
                jo = pin.getJointJacobian(m, d, self.object_joint, pin.WORLD)[:, self.object_v]
            f.G[i] = point_jacobian(jo, f.p_object[i])
        return f

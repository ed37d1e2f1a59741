"""Quasi-dynamic systems of the paper, ready for `ActionModelCQDC`.

`load_system(name)` builds a scene of `crocoddyl_cqdc.systems.scenes` (a name
or a scene file) and wraps it in a `System`: the C++ `QuasiDynamicSystem`
(model, collision geometry, contact pairs and the contact parameters: joint
stiffness, the hand's `allegro.JOINT_STIFFNESS`; friction, the scene's;
detection distance, the C++ default 0.05 m) plus what a user needs around it (start
configuration, index sets, postures, input bound).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from .._core import QuasiDynamicSystem
from . import allegro
from .scenes import Scene, SceneSpec, build_scene, scene_name, scene_spec

Contacts = Literal["fingertips", "whole_hand"]
CONTACTS: tuple[str, ...] = ("fingertips", "whole_hand")
"""Which hand bodies the model pairs with the object: the four fingertips (the paper's
model), or every body of the hand that PyBullet collides with (`allegro.BODIES`)."""


class System(QuasiDynamicSystem):
    """A scene as a quasi-dynamic system: object first, then the 16 hand joints.

    Attributes beyond the C++ base: `name`, `kind` ("RotZ" or "Free"), `spec`
    (the scene's `SceneSpec`), `scene` (the Pinocchio scene, with its visual
    model), `q0`, the index arrays `object_q`, `object_v`, `hand_q`,
    `hand_v`, `fingertip_pairs` (the rows of the fingertips among the contact
    pairs), `body_pairs` (the row of each of `allegro.BODIES`, -1 for a body
    the model leaves out), `contacts`, the postures and `u_bound`. The contact parameters
    (`stiffness`, `friction`, `detection_distance`) belong to the C++ base:
    set them here, and every action model built on the system sees them.
    """

    def __init__(self, scene: Scene, contacts: Contacts = "fingertips") -> None:
        if contacts not in CONTACTS:
            raise ValueError(f"unknown contacts {contacts!r}; valid: {', '.join(CONTACTS)}")
        pairs = list(scene.contact_pairs)
        if contacts == "whole_hand":
            pairs += [(scene.object_geometry, allegro.body_geometry(body)) for body in allegro.BODIES
                      if not body.endswith(" tip")]
        super().__init__(scene.model, scene.collision_model, scene.object_joint, pairs,
                         allegro.JOINT_STIFFNESS)
        self.name = scene.name
        self.scene = scene
        self.contacts = contacts
        self.fingertip_pairs = allegro.fingertip_pairs(self.pair_names)
        rows = {name.split("/")[-1]: k for k, name in enumerate(self.pair_names)}
        self.body_pairs = np.array([rows.get(allegro.body_geometry(body), -1)
                                    for body in allegro.BODIES])
        self.q0 = scene.q0.copy()
        self.object_q = np.arange(self.object_idx_q, self.object_idx_q + self.object_nq)
        self.object_v = np.arange(self.object_idx_v, self.object_idx_v + self.object_nv)
        self.hand_q = np.array(self.hand_idx_q)
        self.hand_v = np.array(self.hand_idx_v)
        self.hand_start_posture = scene.hand_start_posture
        self.hand_reset_posture = scene.hand_reset_posture

    @property
    def spec(self) -> SceneSpec:
        return self.scene.spec

    @property
    def kind(self) -> str:
        return self.scene.spec.kind

    @property
    def free_object(self) -> bool:
        """Whether the object has a free-flyer joint (else a hinge)."""
        return self.scene.spec.free_object

    @property
    def u_bound(self) -> float:
        """Bound on each commanded joint displacement per step [rad] (paper IV-A)."""
        return self.scene.spec.u_bound

    @property
    def hinge_damping(self) -> float:
        """The hinged object's viscous damping in the simulators [N m s/rad]: the scene's
        (`JointSpec.damping`), else ``M_o / h``, the model's quasi-dynamic resistance."""
        if self.spec.joint.damping is not None:
            return float(self.spec.joint.damping)
        return float(np.asarray(self.object_mass).reshape(-1)[0]) / self.spec.mpc.h

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def up(self) -> np.ndarray:
        """The world's upward unit vector (opposite to gravity)."""
        g = np.asarray(self.model.gravity.linear)
        return -g / np.linalg.norm(g)

    @property
    def object_axis(self) -> np.ndarray:
        """The axis the tasks turn the object about (world): a hinge's axis, the vertical
        (`up`) for a free object (the yaw task's; an SO(3) goal turns it about others too)."""
        if self.free_object:
            return self.up
        return np.array(self.model.jointPlacements[self.object_joint_id].rotation[:, 2])

    def object_origin(self, q: np.ndarray) -> np.ndarray:
        """The object joint's origin in the world at ``q``: a free object's position, a
        point of a hinge's axis (its placement)."""
        if self.free_object:
            return np.array(np.asarray(q)[self.object_q[:3]], dtype=float)
        return np.array(self.model.jointPlacements[self.object_joint_id].translation)

    @property
    def fingers(self) -> dict[str, np.ndarray]:
        """For each finger, where its joints 0..3 sit in a 16-vector of hand joints."""
        return allegro.finger_indices(self.scene.hand_joint_names)

    def posture(self, posture: allegro.Posture) -> np.ndarray:
        """A finger-wise posture as a 16-vector of hand joints (the order of `hand_q`)."""
        return allegro.posture_vector(self.scene.hand_joint_names, posture)

    def __repr__(self) -> str:
        return f"System({self.name!r}, kind={self.kind!r}, nq={self.nq}, nv={self.nv}, nu={self.nu})"


def load_system(name: str | Path, contacts: Contacts = "fingertips") -> System:
    """The system `name`: one of `SCENE_NAMES` or a scene file's path; raises ValueError
    otherwise (`SceneFileError` for a bad file).

    The contact pairs are the object against the four fingertip spheres (and
    the table); ``contacts="whole_hand"`` adds the palm and every link's
    collision box (convex pairs when the object is not a sphere).
    """
    if contacts not in CONTACTS:
        raise ValueError(f"unknown contacts {contacts!r}; valid: {', '.join(CONTACTS)}")
    spec = scene_spec(name)
    system = System(build_scene(scene_name(name), spec), contacts)
    system.friction = spec.friction
    return system

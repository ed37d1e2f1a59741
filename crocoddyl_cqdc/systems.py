"""Quasi-dynamic systems of the paper, ready for `ActionModelCQDC`.

`load_system(name)` builds one of the scenes of `crocoddyl_cqdc.scenes` and
wraps it in a `System`: the C++ `QuasiDynamicSystem` (model, collision
geometry, contact pairs, default contact parameters) plus what a user needs
around it (start configuration, index sets, postures, input bounds).
"""

from __future__ import annotations

import numpy as np

from ._core import QuasiDynamicSystem
from .scenes import SCENE_NAMES, Scene, build_scene

STIFFNESS = 200.0
"""Joint impedance K_r of the model, per joint [N m / rad]."""
FRICTION = 1.0
DETECTION_DISTANCE = 0.05
"""Pairs further apart than this are left out of the step [m]."""
INPUT_BOUND = {"RotZ": 0.05, "Free": 0.2}
"""Bound on each commanded joint displacement per step [rad] (paper IV-A)."""
DISTAL_LINK_GEOMETRIES = tuple(f"link_{4 * finger + link}.0_0" for finger in range(4) for link in (2, 3))
"""Collision boxes of the two distal links of each finger."""


class System(QuasiDynamicSystem):
    """A scene as a quasi-dynamic system: object first, then the 16 hand joints.

    Attributes beyond the C++ base: `name`, `kind` ("RotZ" or "Free"), `scene`
    (the Pinocchio scene, with its visual model), `q0`, the index arrays
    `object_q`, `object_v`, `hand_q`, `hand_v`, the postures and `u_bound`.
    """

    def __init__(self, scene: Scene, link_contacts: bool = False) -> None:
        pairs = list(scene.contact_pairs)
        if link_contacts:
            pairs += [(scene.object_geometry, link) for link in DISTAL_LINK_GEOMETRIES]
        super().__init__(scene.model, scene.collision_model, scene.object_joint, pairs)
        self.name = scene.name
        self.kind = scene.kind
        self.scene = scene
        self.stiffness = np.full(self.nu, STIFFNESS)
        self.friction = FRICTION
        self.detection_distance = DETECTION_DISTANCE
        self.u_bound = INPUT_BOUND[scene.kind]
        self.q0 = scene.q0.copy()
        self.object_q = np.arange(self.object_idx_q, self.object_idx_q + self.object_nq)
        self.object_v = np.arange(self.object_idx_v, self.object_idx_v + self.object_nv)
        self.hand_q = np.array(self.hand_idx_q)
        self.hand_v = np.array(self.hand_idx_v)
        self.hand_start_posture = scene.hand_start_posture.copy()
        self.hand_reset_posture = scene.hand_reset_posture.copy()

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    def __repr__(self) -> str:
        return f"System({self.name!r}, kind={self.kind!r}, nq={self.nq}, nv={self.nv}, nu={self.nu})"


def load_system(name: str, link_contacts: bool = False) -> System:
    """The system `name`, one of `SYSTEM_NAMES`; raises ValueError otherwise.

    The contact pairs are the object against the four fingertip spheres (and
    the table); `link_contacts` adds the boxes of the two distal links of
    each finger, which needs a sphere object (box-box pairs are unsupported).
    """
    if name not in SCENE_NAMES:
        raise ValueError(f"unknown system {name!r}; known systems: {', '.join(SCENE_NAMES)}")
    return System(build_scene(name), link_contacts)


SYSTEM_NAMES = SCENE_NAMES

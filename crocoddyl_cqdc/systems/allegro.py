"""The Allegro right hand's facts: joints, fingers, fingertips, links, postures.

The hand is example-robot-data's ``allegro_right_hand``: 16 revolute joints,
four per finger, named ``joint_<4 k + i>.0`` for finger ``k`` (index 0,
middle 1, ring 2, thumb 3) and joint ``i`` from the palm to the fingertip.
Pinocchio orders the joints by the kinematic tree (index, thumb, middle,
ring), not numerically: always map postures by joint name (`posture_vector`).

Postures are finger-wise: joints 0..3 of each finger. The start and reset
postures are those of the paper's authors.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

Posture = Mapping[str, Sequence[float]]
"""Joints 0..3 of each finger, keyed by finger name."""

FINGERS = ("index", "middle", "ring", "thumb")
N_FINGERS = len(FINGERS)
N_JOINTS = 16
"""Revolute joints of the hand, four per finger: the size of ``u``."""

JOINT_STIFFNESS = 200.0
"""Joint impedance K_r [N m/rad]: the model's spring, the contact controller's and the PD's gain."""
JOINT_DAMPING = 2.0
"""Joint damping D_r [N m s/rad] of the contact controller and the PD (not in the paper):
a joint lag D_r / K_r of 10 ms, one controller step."""
TORQUE_LIMIT = 0.7
"""What each joint of the real Allegro delivers [N m] (the URDF's 15 N m is no motor's)."""

FINGER_JOINT_NAMES: dict[str, tuple[str, ...]] = {
    finger: tuple(f"joint_{4 * k + i}.0" for i in range(4)) for k, finger in enumerate(FINGERS)
}
"""Joints 0..3 of each finger, from the palm to the fingertip."""

FINGERTIP_FRAMES = ("link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip")
"""Fingertip frames of the index, middle, ring and thumb."""

FINGERTIP_GEOMETRIES = tuple(f"{frame}_0" for frame in FINGERTIP_FRAMES)
"""Fingertip collision spheres (radius 12 mm) of the index, middle, ring and thumb."""

DISTAL_LINKS = tuple(f"link_{4 * k + 3}.0" for k in range(4))
"""The last revolute link of each finger (index, middle, ring, thumb)."""

CONTACT_DISTANCE = 3e-3
"""A hand body touches the object when their signed distance is below this [m] (the paper's
Fig. 6 contact events)."""

LINK_ROLES = ("base", "proximal", "middle", "distal")
"""Links 0..3 of a finger, from the palm: ``link_<4 k + i>.0`` is finger k's ``LINK_ROLES[i]``."""

BODIES: dict[str, str] = {
    "palm": "palm_link",
    **{f"{finger} {role}": f"link_{4 * k + i}.0" for k, finger in enumerate(FINGERS)
       for i, role in enumerate(LINK_ROLES)},
    **{f"{finger} tip": f"link_{4 * k + 3}.0_tip" for k, finger in enumerate(FINGERS)},
}
"""Every body of the hand that can touch an object, by label: its URDF link. Each has one
collision geometry, named ``<link>_0`` (a box, the fingertips' a 12 mm sphere)."""


def body_geometry(body: str) -> str:
    """The collision geometry of a body of `BODIES`."""
    return f"{BODIES[body]}_0"

THUMB_JOINT_13_UPPER_LIMIT = 2.0
"""The authors' thumb postures need ``joint_13.0`` up to 1.95 rad; their hand
model allows 2.0 rad where example-robot-data has 1.163 rad."""

START_POSTURE: Posture = {
    "index": (0.2, 0.95, 1.0, 1.0),
    "middle": (0.0, 0.6, 1.0, 1.0),
    "ring": (-0.2, 0.95, 1.0, 1.0),
    "thumb": (0.6, 1.95, 1.0, 1.0),
}
"""Start posture around an object held at the palm's centre (the sphere and the cuboid)."""

RESET_POSTURE: Posture = {
    "index": (0.1, 1.0, 1.0, 1.0),
    "middle": (0.0, 0.7, 1.0, 1.0),
    "ring": (-0.1, 1.0, 1.0, 1.0),
    "thumb": (0.6, 1.9, 1.0, 1.0),
}
"""Finger reset posture: the target of the MPC's reset cost ``C_r``."""


def finger_indices(joint_names: Sequence[str]) -> dict[str, np.ndarray]:
    """For each finger, where its joints 0..3 sit in a vector ordered as ``joint_names``."""
    position = {name: i for i, name in enumerate(joint_names)}
    return {finger: np.array([position[joint] for joint in joints])
            for finger, joints in FINGER_JOINT_NAMES.items()}


def posture_vector(joint_names: Sequence[str], posture: Mapping[str, float | Sequence[float]]
                   ) -> np.ndarray:
    """A finger-wise ``posture`` (or one number per finger) as a vector ordered as ``joint_names``."""
    out = np.empty(len(joint_names))
    for finger, index in finger_indices(joint_names).items():
        out[index] = posture[finger]
    return out


def fingertip_pairs(pair_names: Sequence[str]) -> np.ndarray:
    """Where the fingertip pairs (index, middle, ring, thumb) sit among contact pairs
    named ``"object_geometry/other_geometry"`` (``System.pair_names``)."""
    position = {name.split("/")[-1]: k for k, name in enumerate(pair_names)}
    return np.array([position[geometry] for geometry in FINGERTIP_GEOMETRIES])

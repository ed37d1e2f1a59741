"""The Allegro hand's URDF as the plants load it: example-robot-data's, with the model's limits.

Every engine builds the hand from this one file, so the plants and the
planner share the links, the collision boxes and the joint limits.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import example_robot_data
import pinocchio as pin

_ALLEGRO_URDF = "allegro_hand_description/urdf/allegro_right_hand.urdf"


def allegro_urdf_path() -> str:
    """The example-robot-data URDF of the Allegro right hand."""
    robots = example_robot_data.getModelPath(_ALLEGRO_URDF)
    return os.path.join(robots, _ALLEGRO_URDF)


def hand_urdf(model: pin.Model, directory: str, extra: ET.Element | None = None) -> str:
    """A copy of the Allegro URDF in `directory` with absolute mesh paths and `model`'s joint
    limits (and `extra` as the robot's first child: an engine's own element); its path."""
    source = allegro_urdf_path()
    package = os.path.dirname(os.path.realpath(os.path.dirname(os.path.dirname(
        os.path.dirname(source)))))  # .../share/example-robot-data
    tree = ET.parse(source)
    for mesh in tree.getroot().iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://example-robot-data"):
            mesh.set("filename", package + name[len("package://example-robot-data"):])
    for joint in tree.getroot().iter("joint"):
        if joint.get("type") != "revolute" or not model.existJointName(joint.get("name")):
            continue
        iq = model.idx_qs[model.getJointId(joint.get("name"))]
        limit = joint.find("limit")
        limit.set("lower", repr(float(model.lowerPositionLimit[iq])))
        limit.set("upper", repr(float(model.upperPositionLimit[iq])))
    if extra is not None:
        tree.getroot().insert(0, extra)
    path = os.path.join(directory, "allegro_right_hand.urdf")
    tree.write(path)
    return path

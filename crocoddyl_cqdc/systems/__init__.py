"""The hand, the scenes and the systems built on them."""

from . import allegro
from .allegro import CONTACT_DISTANCE
from .scene_file import SceneFileError, read_scene_file
from .scenes import (SCENE_NAMES, SPECS, SYSTEM_NAMES, Scene, SceneSpec, build_scene, scene_name,
                     scene_spec)
from .system import CONTACTS, System, load_system

__all__ = ["CONTACT_DISTANCE", "CONTACTS", "SCENE_NAMES", "SPECS", "SYSTEM_NAMES", "Scene",
           "SceneFileError", "SceneSpec", "System", "allegro", "build_scene", "load_system",
           "read_scene_file", "scene_name", "scene_spec"]

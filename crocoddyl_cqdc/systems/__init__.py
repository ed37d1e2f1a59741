"""The hand, the scenes and the systems built on them."""

from . import allegro
from .scenes import SPECS, SYSTEM_NAMES, Scene, SceneSpec, build_scene
from .allegro import CONTACT_DISTANCE
from .system import CONTACTS, System, load_system

__all__ = ["CONTACT_DISTANCE", "CONTACTS", "SPECS", "SYSTEM_NAMES", "Scene", "SceneSpec", "System", "allegro", "build_scene",
           "load_system"]

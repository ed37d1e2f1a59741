"""Scene files: one TOML file specifies an object, how it is held, the hand's start and the task.

`read_scene_file(path)` checks a file against the schema below (docs/scenes.md
has it with examples) and returns its `scenes.SceneSpec`; every mistake is a
`SceneFileError`, one line naming the file and the field. Lengths are in
metres, angles in radians, masses in kilograms.

    version = 1                      # required: the schema's version
    [object]
    name = "egg"                     # names its geometry "<name>_0" (default "object")
    shape = "mesh"                   # sphere | box | capsule | cylinder | mesh
    radius = 0.03                    # sphere, capsule, cylinder
    size = [0.07, 0.07, 0.07]        # box: full sizes
    length = 0.16                    # capsule (between its caps' centres), cylinder
    mesh = "meshes/egg.obj"          # mesh: OBJ or STL, relative to the file; closed, convex
    scale = 1.0                      # mesh: its units to metres
    rpy = [0, 0, 0]                  # hinge: the shape in the object's frame (along z)
    mass = 0.1                       # or density = 500.0 [kg/m^3]: mass = density x volume
    inertia = [1e-4, 1e-4, 1e-4]     # principal moments (or a 3 x 3); default: the solid's
    color = [0.1, 0.5, 0.8, 0.9]
    marker = true                    # a red marker on the surface along +x
    friction = 1.0                   # mu of every contact with the object
    [joint]
    type = "hinge"                   # hinge | free (on a table, palm down)
    axis = [0, 0, 1]                 # hinge: its direction, object frame
    point = [0, 0, 0]                # hinge: a point it passes through, object frame (the COM)
    damping = 0.01                   # hinge: PyBullet's [N m s/rad] (default M_o / h)
    [pose]
    position = [0.072, 0.0, -0.035]  # the object's frame in the hand's base frame
    rpy = [0, 0, 0]                  # from the nominal orientation (z up)
    [hand]
    start = "auto"                   # "auto" (chosen), "authors", or {index = [4], ...}
    u_bound = 0.05                   # per step [rad]; default 0.05 on a hinge, 0.2 free
    reset = [{index = [4], middle = [4], ring = [4], thumb = [4]}]  # default the authors'
    reset_phases = {index = 0.0, ...}  # with two reset postures
    reset_period_steps = 100
    [task]
    kind = "yaw"                     # yaw (default on a hinge) | goal (default free)
    rate = 0.79                      # yaw [rad/s]
    angle = 1.5707963267948966       # goal: about the vertical [rad]
    [mpc]                            # any field of MPCConfig
    [contact]                        # any field of ContactControllerParams
"""

from __future__ import annotations

import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..control.params import ContactControllerParams
from ..planning.config import MPCConfig
from ..planning.references import YAW_RATE
from . import allegro
from .spec import JointSpec, ObjectSpec, SceneSpec, TaskSpec
from .shapes import SHAPES, ShapeError, make_shape, read_mesh, volume_and_inertia

VERSION = 1
"""The schema's version, which every file states (``version = 1``)."""
U_BOUND = {"hinge": 0.05, "free": 0.2}
"""The default input bound [rad per step] by joint type: the paper's."""
START_POSTURES = {"authors": allegro.START_POSTURE}
_SIZES = {"sphere": ("radius",), "box": ("size",), "capsule": ("radius", "length"),
          "cylinder": ("radius", "length"), "mesh": ("mesh",)}
_TABLES = {"": ("version", "description", "object", "joint", "pose", "hand", "task", "mpc",
                "contact"),
           "object": ("name", "shape", "radius", "size", "length", "mesh", "scale", "rpy", "mass",
                      "density", "inertia", "color", "marker", "friction"),
           "joint": ("type", "axis", "point", "damping"), "pose": ("position", "rpy"),
           "hand": ("start", "u_bound", "reset", "reset_phases", "reset_period_steps"),
           "task": ("kind", "rate", "angle", "axis")}


class SceneFileError(ValueError):
    """A bad scene file: ``FILE: FIELD: what is wrong`` on one line."""


class _Reader:
    """The fields of one file, read with their dotted names for the errors."""

    def __init__(self, path: Path, data: dict[str, Any]) -> None:
        self.path, self.data = path, data

    def error(self, name: str, problem: str) -> SceneFileError:
        return SceneFileError(f"{self.path}: {name}: {problem}")

    def table(self, name: str) -> dict[str, Any]:
        value = self.data.get(name, {})
        if not isinstance(value, dict):
            raise self.error(name, "must be a table ([" + name + "])")
        return value

    def get(self, table: str, key: str, default: Any = ...) -> Any:
        values = self.table(table) if table else self.data
        if key not in values:
            if default is ...:
                raise self.error(self.name(table, key), "missing (required)")
            return default
        return values[key]

    @staticmethod
    def name(table: str, key: str) -> str:
        return f"{table}.{key}" if table else key

    def number(self, table: str, key: str, default: Any = ..., positive: bool = False) -> Any:
        value = self.get(table, key, default)
        if value is default and default is not ...:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise self.error(self.name(table, key), f"must be a number, got {value!r}")
        if positive and value <= 0:
            raise self.error(self.name(table, key), f"must be > 0, got {value!r}")
        return float(value)

    def vector(self, table: str, key: str, length: int, default: Any = ...,
               positive: bool = False) -> Any:
        value = self.get(table, key, default)
        if value is default and default is not ...:
            return value
        if (not isinstance(value, list) or len(value) != length
                or any(isinstance(x, bool) or not isinstance(x, (int, float))
                       or not np.isfinite(x) for x in value)):
            raise self.error(self.name(table, key), f"must be {length} numbers, got {value!r}")
        if positive and min(value) <= 0:
            raise self.error(self.name(table, key), f"must be > 0, got {value!r}")
        return tuple(float(x) for x in value)

    def choice(self, table: str, key: str, valid: tuple[str, ...], default: Any = ...) -> str:
        value = self.get(table, key, default)
        if value not in valid:
            raise self.error(self.name(table, key),
                             f"unknown {key} {value!r}; valid: {', '.join(valid)}")
        return value

    def posture(self, name: str, value: Any) -> allegro.Posture:
        if not isinstance(value, dict) or set(value) != set(allegro.FINGERS):
            raise self.error(name, "must be a posture: {" + ", ".join(
                f"{finger} = [4 angles]" for finger in allegro.FINGERS) + "}")
        posture = {}
        for finger in allegro.FINGERS:
            angles = value[finger]
            if (not isinstance(angles, list) or len(angles) != 4
                    or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in angles)):
                raise self.error(f"{name}.{finger}", f"must be 4 joint angles, got {angles!r}")
            posture[finger] = tuple(float(x) for x in angles)
        return posture

    def settings(self, table: str, kind: type) -> Any:
        """A settings dataclass from its table: its fields over the defaults (lists as tuples)."""
        values = self.table(table)
        names = {f.name for f in fields(kind)}
        for key in values:
            if key not in names:
                raise self.error(f"{table}.{key}", f"unknown {kind.__name__} field; valid: "
                                 + ", ".join(sorted(names)))
        given = {key: tuple(value) if isinstance(value, list) else value
                 for key, value in values.items()}
        try:
            return kind(**given)
        except (TypeError, ValueError) as error:
            raise self.error(table, str(error)) from None

    def check_keys(self) -> None:
        for table, keys in _TABLES.items():
            for key in (self.table(table) if table else self.data):
                if key not in keys:
                    raise self.error(self.name(table, key), "unknown field; valid: "
                                     + ", ".join(keys))


def read_scene_file(path: Path) -> SceneSpec:
    """The `SceneSpec` of a scene file; a `SceneFileError` names what is wrong."""
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SceneFileError(f"{path}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise SceneFileError(f"{path}: cannot read it: {error}") from None
    except tomllib.TOMLDecodeError as error:
        raise SceneFileError(f"{path}: not TOML: {error}") from None
    reader = _Reader(path, data)
    version = reader.get("", "version")
    if version != VERSION:
        raise reader.error("version", f"must be {VERSION}, got {version!r}")
    reader.check_keys()
    joint = _joint(reader)
    hand, task = reader.table("hand"), reader.table("task")
    start = hand.get("start", "auto")
    if start == "auto":
        start_posture = None
    elif isinstance(start, str):
        if start not in START_POSTURES:
            raise reader.error("hand.start", f"unknown posture {start!r}; valid: auto, "
                               + ", ".join(START_POSTURES) + ", or {index = [4 angles], ...}")
        start_posture = START_POSTURES[start]
    else:
        start_posture = reader.posture("hand.start", start)
    resets = hand.get("reset", [])
    if not isinstance(resets, list) or len(resets) > 2:
        raise reader.error("hand.reset", "must be a list of one or two postures")
    reset_postures = tuple(reader.posture(f"hand.reset[{k}]", posture)
                           for k, posture in enumerate(resets)) or (allegro.RESET_POSTURE,)
    phases = reader.get("hand", "reset_phases", {})
    if not isinstance(phases, dict) or (phases and set(phases) != set(allegro.FINGERS)) or any(
            isinstance(x, bool) or not isinstance(x, (int, float)) for x in phases.values()):
        raise reader.error("hand.reset_phases", "must give each finger its phase [rad]")
    period = reader.get("hand", "reset_period_steps", 0)
    if isinstance(period, bool) or not isinstance(period, int) or period < 0:
        raise reader.error("hand.reset_period_steps", f"must be an integer >= 0, got {period!r}")
    if (len(reset_postures) == 2) != bool(period):
        raise reader.error("hand.reset_period_steps", "must be given with two reset postures "
                           "(and only then)")
    default_kind = "yaw" if joint.type == "hinge" else "goal"
    kind = reader.choice("task", "kind", ("yaw", "goal"), default_kind)
    if kind == "goal" and joint.type == "hinge":
        raise reader.error("task.kind", "a goal needs a free object (joint.type = \"free\")")
    if joint.type == "free" and any(reader.vector("object", "rpy", 3, (0.0, 0.0, 0.0))):
        # PyBullet's free body has its shape in its own frame: no turn between them.
        raise reader.error("object.rpy", "turns the shape of a hinged object only; write a free "
                           "object's mesh the way it lies, or turn the object with pose.rpy")
    goal_axis = reader.vector("task", "axis", 3, None)
    if goal_axis is not None and np.linalg.norm(goal_axis) < 1e-9:
        raise reader.error("task.axis", f"must have a nonzero length, got {list(goal_axis)!r}")
    friction = reader.number("object", "friction", 1.0)
    if friction < 0:
        raise reader.error("object.friction", f"must be >= 0, got {friction!r}")
    return SceneSpec(
        kind="RotZ" if joint.type == "hinge" else "Free",
        object=_object(reader),
        joint=joint,
        position=reader.vector("pose", "position", 3),
        rpy=reader.vector("pose", "rpy", 3, (0.0, 0.0, 0.0)),
        start_posture=start_posture,
        u_bound=reader.number("hand", "u_bound", U_BOUND[joint.type], positive=True),
        task=TaskSpec(kind, rate=reader.number("task", "rate", YAW_RATE),
                      angle=reader.number("task", "angle", np.pi / 2), axis=goal_axis),
        friction=friction,
        reset_postures=reset_postures,
        reset_phases={finger: float(phase) for finger, phase in phases.items()},
        reset_period_steps=period,
        mpc=reader.settings("mpc", MPCConfig),
        contact=reader.settings("contact", ContactControllerParams),
        source=path,
    )


def _joint(reader: _Reader) -> JointSpec:
    kind = reader.choice("joint", "type", ("hinge", "free"))
    if kind == "free":
        for key in ("axis", "point", "damping"):
            if key in reader.table("joint"):
                raise reader.error(f"joint.{key}", "belongs to a hinge, not a free joint")
        return JointSpec("free")
    axis = reader.vector("joint", "axis", 3, (0.0, 0.0, 1.0))
    if np.linalg.norm(axis) < 1e-9:
        raise reader.error("joint.axis", f"has zero length: {list(axis)}")
    point = reader.vector("joint", "point", 3, (0.0, 0.0, 0.0))
    damping = reader.number("joint", "damping", None)
    if damping is not None and damping < 0:
        raise reader.error("joint.damping", f"must be >= 0, got {damping!r}")
    return JointSpec("hinge", axis, point, damping)


def _object(reader: _Reader) -> ObjectSpec:
    shape = reader.choice("object", "shape", SHAPES)
    name = reader.get("object", "name", "object")
    if not isinstance(name, str) or not name.isidentifier():
        raise reader.error("object.name", f"must be a name (letters, digits, _), got {name!r}")
    sizes: dict[str, Any] = {}
    for key in _SIZES[shape]:
        if key == "size":
            sizes["size"] = reader.vector("object", "size", 3, positive=True)
        elif key == "mesh":
            mesh = reader.get("object", "mesh")
            if not isinstance(mesh, str):
                raise reader.error("object.mesh", f"must be a file name, got {mesh!r}")
            path = (reader.path.parent / mesh).resolve()
            try:
                vertices = read_mesh(path, reader.number("object", "scale", 1.0, positive=True))
            except ShapeError as error:
                raise reader.error("object.mesh", str(error)) from None
            sizes.update(mesh=path, vertices=tuple(map(tuple, vertices.tolist())))
        else:
            sizes[key] = reader.number("object", key, positive=True)
    for key in ("radius", "size", "length", "mesh", "scale"):
        if key in reader.table("object") and key not in _SIZES[shape] + (
                ("scale",) if shape == "mesh" else ()):
            raise reader.error(f"object.{key}", f"is no size of a {shape}")
    rpy = reader.vector("object", "rpy", 3, (0.0, 0.0, 0.0))
    geometry = make_shape(shape, sizes.get("radius", 0.0), sizes.get("size", ()),
                          sizes.get("length", 0.0),
                          np.array(sizes["vertices"]) if "vertices" in sizes else None)
    volume, unit_inertia = volume_and_inertia(geometry)
    given = [key for key in ("mass", "density") if key in reader.table("object")]
    if len(given) != 1:
        raise reader.error("object.mass", "give either mass or density" if given else
                           "missing (required, or give density)")
    value = reader.number("object", given[0], positive=True)
    mass = value if given[0] == "mass" else value * volume
    inertia = reader.get("object", "inertia", None)
    if inertia is None:  # the solid's, of uniform density, turned by rpy into the object frame
        turn = pin.rpy.rpyToMatrix(*rpy) if any(rpy) else np.eye(3)
        matrix = turn @ (mass / volume * unit_inertia) @ turn.T
    elif isinstance(inertia, list) and len(inertia) == 3 and all(
            isinstance(row, list) for row in inertia):
        if any(len(row) != 3 or any(isinstance(x, bool) or not isinstance(x, (int, float))
                                    for x in row) for row in inertia):
            raise reader.error("object.inertia", f"must be 3 x 3 numbers, got {inertia!r}")
        matrix = np.array(inertia, dtype=float)
        if not np.allclose(matrix, matrix.T) or np.linalg.eigvalsh(matrix).min() <= 0:
            raise reader.error("object.inertia", "must be symmetric positive definite")
    else:
        matrix = np.diag(reader.vector("object", "inertia", 3, positive=True))
    color = reader.vector("object", "color", 4, (0.1, 0.5, 0.8, 0.9))
    marker = reader.get("object", "marker", True)
    if not isinstance(marker, bool):
        raise reader.error("object.marker", f"must be true or false, got {marker!r}")
    return ObjectSpec(name=name, shape=shape, mass=mass,
                      inertia=tuple(map(tuple, matrix.tolist())), rpy=rpy, color=color,
                      marker=marker, **sizes)

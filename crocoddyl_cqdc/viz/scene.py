"""The Meshcat scene shared by the live viewer and the replays.

`HandScene(system)` knows the nodes it draws and turns a state into node
poses; it does not talk to a server itself. `load(vis)` sends the geometry
once (the hand's visual meshes through Pinocchio, plus the extra nodes
below); `poses(...)` computes, for one instant, a `Pose` (a 4x4 transform
and, for arrows, a scale) per node, which the live viewer sends with
``set_transform`` and the replay keys into an animation. `set_camera(vis)`
hides meshcat's grid and axes and points the camera at the hand and the
object; call it first, as a server replays a scene to a page that connects
in the order it was set, and the meshes take the page a while.

Layout under ``/meshcat/<root>`` (`ROOT` by default):

- ``visuals/<geometry>``: one node per geometry of ``system.scene.visual_model``
  at its world placement ``oMg`` (relative to ``<root>``);
- ``markings``: at the object's frame (its body's, at its centre, wherever
  its hinge passes): an axes triad (x red, y green, z blue) sticking out of
  the object, any shape, and for a sphere coloured meridian bands (the one
  on the local +x, where the scene's red marker is, in red) and a yellow
  equator, so that a turning ball is seen to turn;
- ``contacts/<geometry>/point``, ``.../force`` (measured, red) and
  ``.../planned`` (planned, green): per contact pair, named by the geometry
  the object touches, the contact point and arrows with their tips at the
  contact point (forces on the object, world frame), `arrow_length` long:
  one scale for both, logarithmic, so that a tenth of a newton and a
  hundred newtons are both seen and neither leaves the screen;
- ``legend``: that scale, arrows of 1, 10 and 100 N with their labels, and
  which colour is measured and which planned, beside the hand;
- ``ghost/object`` and ``ghost/tips/<finger>``: wireframe cages of the
  object and the fingertips at the end of the MPC's planned horizon, a little
  larger than what they stand for, so that they never cover it (the live
  viewer also draws ``ghost/paths/<finger>``, the fingertips' planned paths
  as lines);
- ``target``: the object's target: for a hinge, a magenta pointer along the
  object frame's +x at the target angle (align the object's red +x band with
  it); for a free object, a translucent axes triad at the goal pose.

The root's static transform shows gravity pointing down the viewer's ``-z``
and the object's frame at the loaded configuration at the origin.

Hidden nodes (no force, no plan, no target) get an invisibly small scale, as
animations cannot key visibility.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import coal
import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
from pinocchio.visualize import MeshcatVisualizer

from ..systems import System
from ..systems.allegro import FINGERS, FINGERTIP_FRAMES, FINGERTIP_GEOMETRIES

ROOT = "replay"
"""Default name of the Meshcat node that holds the scene."""
FORCE_DECADE = 0.015
"""Arrow length per decade of force [m] (`arrow_length`)."""
FORCE_FLOOR = 0.1
"""The force [N] below which arrows shrink about linearly to nothing (`arrow_length`)."""
LEGEND_FORCES = (1.0, 10.0, 100.0)
"""The forces [N] of the legend's arrows."""
ARROW_RADIUS = 0.0015
POINT_RADIUS = 0.003
HIDDEN_SCALE = 1e-9
"""Scale of hidden nodes: invisible but non-singular."""

MEASURED_COLOR = 0xD62728
PLANNED_COLOR = 0x2CA02C
POINT_COLOR = 0xFFBF00
GHOST_COLOR = 0xE8E8E8
GHOST_OPACITY = 0.45
GHOST_MARGIN = 1.08
"""How much larger than the object the ghost's cage is."""
GHOST_TIP_RADIUS = 0.016
"""Radius of a fingertip's ghost [m]: about the Allegro tip's, plus a margin."""
TARGET_COLOR = 0xE040C0
LEGEND_COLOR = 0x404040
AXIS_COLORS = (0xE03030, 0x30B030, 0x3060E0)
BAND_COLORS = (0xE03030, 0xF5F5F5, 0x303030, 0xF5F5F5, 0x303030, 0xF5F5F5)
"""Half-meridians at 0, 60, ..., 300 degrees about the object's z."""
EQUATOR_COLOR = 0xF0C020

CAMERA_DIRECTION = np.array([0.09, -0.17, 0.12]) / np.linalg.norm([0.09, -0.17, 0.12])
"""From the scene's centre to the camera, viewer axes (z up): in front, to the right, above."""
CAMERA_FOV = np.radians(75.0)
"""meshcat's camera's vertical field of view."""
CAMERA_MARGIN = 0.04
"""Added to the radius the visual geometries' origins span, for the meshes about them [m]."""

_HEAD = 0.25
"""Fraction of an arrow's length taken by its head."""
_Z = np.array([0.0, 0.0, 1.0])
_Y_TO_Z = pin.SE3(pin.utils.rotate("x", np.pi / 2), np.zeros(3))  # three.js cylinders: y
_HIDDEN = np.diag([HIDDEN_SCALE] * 3 + [1.0])


class Pose(NamedTuple):
    """A node's transform (4x4, relative to the root) and optional scale (3,)."""

    transform: np.ndarray
    scale: np.ndarray | None = None

    def matrix(self) -> np.ndarray:
        """The transform with the scale folded in (what ``set_transform`` takes live)."""
        if self.scale is None:
            return self.transform
        matrix = self.transform.copy()
        matrix[:3, :3] = matrix[:3, :3] * self.scale
        return matrix


def pair_geometry_names(system: System) -> tuple[str, ...]:
    """The geometry the object touches, per contact pair (node names under ``contacts``)."""
    return tuple(name.split("/")[-1] for name in system.pair_names)


def object_extent(system: System) -> float:
    """Radius of a ball about the object's frame that holds the object [m]."""
    geometry = _object_collision(system).geometry
    if hasattr(geometry, "halfLength"):  # capsule, cylinder
        return float(geometry.halfLength + geometry.radius)
    if hasattr(geometry, "radius"):
        return float(geometry.radius)
    if hasattr(geometry, "halfSide"):
        return float(np.linalg.norm(geometry.halfSide))
    if isinstance(geometry, coal.ConvexBase):
        return float(np.linalg.norm(np.asarray(geometry.points()), axis=1).max())
    return 0.05


def object_frame(system: System) -> int:
    """The object's frame (its body's), the one the scene file places: its joint frame
    is at the hinge point, which need not be the object's centre."""
    return system.model.getFrameId(system.spec.object.name, pin.FrameType.BODY)


def _object_collision(system: System) -> pin.GeometryObject:
    model = system.scene.collision_model
    return model.geometryObjects[model.getGeometryId(system.scene.object_geometry)]


def _object_shape(system: System, grow: float) -> tuple[mg.Geometry, pin.SE3]:
    """A meshcat primitive of the object's collision shape, `grow` times as large (the
    ghost), and its placement in the shape's frame (three.js cylinders run along y,
    hpp-fcl's along z)."""
    geometry = _object_collision(system).geometry
    kind = type(geometry).__name__
    if kind == "Sphere":
        return mg.Sphere(grow * float(geometry.radius)), pin.SE3.Identity()
    if kind == "Box":
        return mg.Box((2 * grow * np.asarray(geometry.halfSide)).tolist()), pin.SE3.Identity()
    if kind in ("Capsule", "Cylinder"):
        return mg.Cylinder(2 * grow * float(geometry.halfLength + geometry.radius),
                           grow * float(geometry.radius)), _Y_TO_Z
    if isinstance(geometry, coal.Convex):  # a mesh with its triangles
        faces = np.array([[t[0], t[1], t[2]] for t in
                          (geometry.polygons(k) for k in range(geometry.num_polygons))])
        return (mg.TriangularMeshGeometry(grow * np.asarray(geometry.points()), faces),
                pin.SE3.Identity())
    return mg.Sphere(grow * object_extent(system)), pin.SE3.Identity()


def arrow_length(force: float | np.ndarray) -> float | np.ndarray:
    """The length [m] of the arrow of a force of magnitude `force` [N]:
    ``FORCE_DECADE * log10(1 + force / FORCE_FLOOR)``, one `FORCE_DECADE` per
    decade above `FORCE_FLOOR`, about proportional below it."""
    return FORCE_DECADE * np.log10(1.0 + np.asarray(force) / FORCE_FLOOR)


def arrow_pose(tip: np.ndarray, arrow: np.ndarray) -> Pose:
    """The pose of a unit arrow node (`set_unit_arrow`) drawn as `arrow` ending at `tip`."""
    length = float(np.linalg.norm(arrow))
    if length == 0.0:
        return Pose(pin.SE3(np.eye(3), np.asarray(tip, float)).homogeneous,
                    np.full(3, HIDDEN_SCALE))
    rotation = pin.Quaternion.FromTwoVectors(_Z, arrow / length).toRotationMatrix()
    return Pose(pin.SE3(rotation, tip - arrow).homogeneous, np.array([1.0, 1.0, length]))


def set_unit_arrow(vis: meshcat.Visualizer, color: int, radius: float = ARROW_RADIUS,
                   opacity: float = 1.0) -> None:
    """An arrow of length 1 along the node's z, its tail at the node's origin."""
    material = mg.MeshLambertMaterial(color=color, opacity=opacity)
    parts = {
        "shaft": (mg.Cylinder(1.0 - _HEAD, radius), (1.0 - _HEAD) / 2),
        "head": (mg.Cylinder(_HEAD, radiusTop=0.0, radiusBottom=2.5 * radius), 1.0 - _HEAD / 2),
    }
    for part, (geometry, centre) in parts.items():
        vis[part].set_object(geometry, material)
        vis[part].set_transform((pin.SE3(np.eye(3), centre * _Z) * _Y_TO_Z).homogeneous)


def set_axes(vis: meshcat.Visualizer, length: float, radius: float,
             opacity: float = 1.0) -> None:
    """An axes triad at the node's origin: x red, y green, z blue, `length` long."""
    rotations = (pin.utils.rotate("z", -np.pi / 2), np.eye(3), pin.utils.rotate("x", np.pi / 2))
    for axis, rotation, color in zip("xyz", rotations, AXIS_COLORS, strict=True):
        # Cylinders run along their y: turn y onto the axis, shift by half the length.
        direction = np.eye(3)[:, "xyz".index(axis)]
        vis[axis].set_object(mg.Cylinder(length, radius),
                             mg.MeshLambertMaterial(color=color, opacity=opacity))
        vis[axis].set_transform(pin.SE3(rotation, direction * length / 2).homogeneous)


def band_mesh(radius: float, half_width: float, azimuth: float | None,
              segments: int = 32) -> mg.TriangularMeshGeometry:
    """A band on a sphere of `radius`: a half-meridian at `azimuth` about z, or
    the equator (``azimuth=None``); `half_width` is an angle [rad]."""
    t = np.linspace(0.0, np.pi if azimuth is not None else 2 * np.pi, segments + 1)
    rows = []
    for offset in (-half_width, half_width):
        if azimuth is not None:  # polar angle t, azimuth +- half width
            a = azimuth + offset
            rows.append(np.c_[np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])
        else:  # azimuth t, latitude +- half width
            rows.append(np.c_[np.cos(offset) * np.cos(t), np.cos(offset) * np.sin(t),
                              np.full_like(t, np.sin(offset))])
    vertices = radius * np.vstack(rows)
    n = segments + 1
    faces = [[i, i + 1, n + i] for i in range(segments)]
    faces += [[i + 1, n + i + 1, n + i] for i in range(segments)]
    return mg.TriangularMeshGeometry(vertices, np.array(faces))


class _Plane(mg.Geometry):
    """three.js's PlaneGeometry: a `width` x `height` rectangle in the node's xy plane."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data: dict) -> dict:
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width,
                "height": self.height}


class _Text(mg.Texture):
    """meshcat's text texture: `text` in black, centred on a 256 x 256 canvas."""

    def __init__(self, text: str, font_size: int = 52) -> None:
        super().__init__()
        self.text, self.font_size = text, font_size

    def lower(self, object_data: dict) -> dict:
        return {"uuid": self.uuid, "type": "_text", "text": self.text,
                "font_size": self.font_size, "font_face": "sans-serif"}


def set_label(vis: meshcat.Visualizer, text: str, size: float) -> None:
    """`text` on a square of side `size` [m] in the node's xy plane, facing its +z."""
    vis.set_object(_Plane(size, size), mg.MeshBasicMaterial(map=_Text(text), transparent=True))


class HandScene:
    """The nodes of one system's scene and their poses for a state.

    `markings`, `contacts` (the points, force arrows and their legend), `ghost`
    and `target` turn those nodes on.
    """

    def __init__(self, system: System, root: str = ROOT, markings: bool = True,
                 contacts: bool = True, ghost: bool = True, target: bool = True) -> None:
        self.system = system
        self.root = root
        self.markings = markings
        self.contacts = contacts
        self.ghost = ghost
        self.target = target
        self.pairs = pair_geometry_names(system)
        self.extent = object_extent(system)
        model = system.model
        self._data = model.createData()
        self._visual_model = system.scene.visual_model
        self._visual_data = self._visual_model.createData()
        self._visual_names = [g.name for g in self._visual_model.geometryObjects]
        self._object_frame = object_frame(system)
        collision = _object_collision(system)
        self._ghost_shape, shape_offset = _object_shape(system, GHOST_MARGIN)
        self._ghost_offset = collision.placement * shape_offset  # in the object's joint frame
        self._object_geometry_joint = collision.parentJoint
        self._tip_frames = [model.getFrameId(frame) for frame in FINGERTIP_FRAMES]
        # The pair of each finger's tip, in FINGERS order (None if it has none).
        self._fingertip_pairs = [self.pairs.index(g) if g in self.pairs else None
                                 for g in FINGERTIP_GEOMETRIES]

    # -- geometry, sent once ------------------------------------------------------------

    def node(self, name: str) -> str:
        return f"{self.root}/{name}"

    def load(self, vis: meshcat.Visualizer, q: np.ndarray | None = None) -> None:
        """Send every node's geometry to `vis`, the hand and object at `q` (default q0),
        the root's transform putting the object at `q` at the origin, up as z."""
        q = self.system.q0 if q is None else q
        vis[self.root].set_transform(_view_transform(self.system, q))
        viz = MeshcatVisualizer(self.system.model, None, self._visual_model)
        viz.initViewer(viewer=vis)
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)  # Pinocchio only warns on a bad mesh
            viz.loadViewerModel(rootNodeName=self.root)
        viz.display(q)
        if self.markings:
            self._load_markings(vis[self.node("markings")])
        if self.contacts:
            point = mg.MeshLambertMaterial(color=POINT_COLOR)
            for name in self.pairs:
                node = vis[self.node(f"contacts/{name}")]
                node["point"].set_object(mg.Sphere(POINT_RADIUS), point)
                set_unit_arrow(node["force"], MEASURED_COLOR)
                set_unit_arrow(node["planned"], PLANNED_COLOR, radius=0.8 * ARROW_RADIUS,
                               opacity=0.8)
            self._load_legend(vis[self.node("legend")], q)
        if self.ghost:
            ghost = mg.MeshBasicMaterial(color=GHOST_COLOR, opacity=GHOST_OPACITY,
                                         wireframe=True)
            vis[self.node("ghost/object")].set_object(self._ghost_shape, ghost)
            for finger in FINGERS:
                vis[self.node(f"ghost/tips/{finger}")].set_object(
                    mg.Sphere(GHOST_TIP_RADIUS), ghost)
        if self.target:
            self._load_target(vis[self.node("target")])

    def _load_markings(self, vis: meshcat.Visualizer) -> None:
        set_axes(vis["axes"], 1.5 * self.extent, 0.0025)
        if type(_object_collision(self.system).geometry).__name__ != "Sphere":
            return
        radius = 1.01 * self.extent
        for k, color in enumerate(BAND_COLORS):
            vis[f"bands/{k}"].set_object(band_mesh(radius, 0.06, k * np.pi / 3),
                                         mg.MeshLambertMaterial(color=color))
        vis["bands/equator"].set_object(band_mesh(radius, 0.04, None),
                                        mg.MeshLambertMaterial(color=EQUATOR_COLOR))

    def _load_target(self, vis: meshcat.Visualizer) -> None:
        if self.system.free_object:
            set_axes(vis, 1.8 * self.extent, 0.004, opacity=0.5)
            return
        # A pointer along the object frame's +x, outside the object.
        length = 0.6 * self.extent
        material = mg.MeshLambertMaterial(color=TARGET_COLOR, opacity=0.85)
        vis["pointer"].set_object(mg.Cylinder(length, 0.003), material)
        vis["pointer"].set_transform(pin.SE3(pin.utils.rotate("z", -np.pi / 2),
                                             np.array([1.1 * self.extent + length / 2, 0, 0]))
                                     .homogeneous)
        vis["tip"].set_object(mg.Sphere(0.006), material)
        vis["tip"].set_transform(pin.SE3(np.eye(3), np.array([1.1 * self.extent + length, 0, 0]))
                                 .homogeneous)

    def _load_legend(self, vis: meshcat.Visualizer, q: np.ndarray) -> None:
        """The force scale at the top left of `set_camera`'s view, facing it: arrows of
        `LEGEND_FORCES` over their labels, and short arrows keyed measured and planned."""
        centre, distance = self._framing(q)
        forward = -CAMERA_DIRECTION
        right = np.cross(forward, _Z)
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        half_height = distance * np.tan(CAMERA_FOV / 2)
        placement = np.eye(4)
        placement[:3, :3] = np.c_[right, up, -forward]  # x right, y up, z to the camera
        placement[:3, 3] = centre + half_height * (0.55 * up - 1.05 * right)
        vis.set_transform(np.linalg.inv(_view_transform(self.system, q)) @ placement)
        label, step = 0.036, 0.03  # a label's square and the arrows' spacing [m]
        # Text sits on its square's middle line: a label's centre is below its line.
        items = [(f"scale/{k}", f"{force:g} N", LEGEND_COLOR, float(arrow_length(force)),
                  (k * step, 0.0), (k * step, -0.007), np.pi / 2)
                 for k, force in enumerate(LEGEND_FORCES)]
        items += [(f"keys/{name}", name, color, 0.015, (0.0, y + 0.002),
                   (0.024 + label / 2, y), 0.0)
                  for name, color, y in (("measured", MEASURED_COLOR, -0.032),
                                         ("planned", PLANNED_COLOR, -0.048))]
        for k, (node, text, color, length, (x, y), (label_x, label_y), angle) in enumerate(items):
            # A unit arrow runs along its z: turn it onto the legend's x, then by `angle`.
            rotation = pin.utils.rotate("z", angle) @ pin.utils.rotate("y", np.pi / 2)
            set_unit_arrow(vis[f"{node}/arrow"], color)
            vis[f"{node}/arrow"].set_transform(
                pin.SE3(rotation, np.array([x, y, 0.0])).homogeneous
                @ np.diag([1.0, 1.0, length, 1.0]))
            set_label(vis[f"{node}/label"], text, label)
            vis[f"{node}/label"].set_transform(
                # Each label a little nearer the camera than the one before: three.js then
                # blends the transparent squares in order instead of hiding one behind another.
                pin.SE3(np.eye(3), np.array([label_x, label_y, 0.001 * k])).homogeneous)

    def _framing(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        """The centre of the hand and object at `q` in the viewer's axes, and the camera's
        distance from it that shows them whole."""
        view = _view_transform(self.system, q)
        pin.updateGeometryPlacements(self.system.model, self._data, self._visual_model,
                                     self._visual_data, q)
        points = np.array([view[:3, :3] @ placement.translation + view[:3, 3]
                           for placement in self._visual_data.oMg])
        centre = (points.min(axis=0) + points.max(axis=0)) / 2
        radius = float(np.max(np.linalg.norm(points - centre, axis=1))) + CAMERA_MARGIN
        return centre, radius / np.sin(CAMERA_FOV / 2)

    def set_camera(self, vis: meshcat.Visualizer, q: np.ndarray | None = None) -> None:
        """No grid and no axes, the camera looking at the hand and object at `q` (default
        q0) from `CAMERA_DIRECTION`, at the distance that shows them whole."""
        q = self.system.q0 if q is None else q
        centre, distance = self._framing(q)
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        # The camera orbits the origin of /Cameras/default; its position is in three.js
        # axes (y up): the viewer's (x, y, z) is (x, z, -y).
        vis["/Cameras/default"].set_transform(pin.SE3(np.eye(3), centre).homogeneous)
        x, y, z = distance * CAMERA_DIRECTION
        vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    # -- poses, per instant -----------------------------------------------------------

    def geometry_poses(self, q: np.ndarray) -> dict[str, Pose]:
        """The visual geometries and the markings at `q`."""
        model, data = self.system.model, self._data
        pin.updateGeometryPlacements(model, data, self._visual_model, self._visual_data, q)
        poses = {self.node(f"visuals/{name}"): Pose(placement.homogeneous)
                 for name, placement in zip(self._visual_names, self._visual_data.oMg,
                                            strict=True)}
        if self.markings:
            poses[self.node("markings")] = Pose(
                pin.updateFramePlacement(model, data, self._object_frame).homogeneous)
        return poses

    def contact_poses(self, points: np.ndarray, forces: np.ndarray | None,
                      planned_forces: np.ndarray | None) -> dict[str, Pose]:
        """Points (n_pairs, 3) and arrows of measured and planned forces on the object."""
        poses = {}
        for i, name in enumerate(self.pairs):
            node = self.node(f"contacts/{name}")
            poses[f"{node}/point"] = Pose(pin.SE3(np.eye(3), points[i]).homogeneous)
            for key, values in (("force", forces), ("planned", planned_forces)):
                force = np.zeros(3) if values is None else values[i]
                size = float(np.linalg.norm(force))
                arrow = force * (arrow_length(size) / size) if size > 0.0 else force
                poses[f"{node}/{key}"] = arrow_pose(points[i], arrow)
        return poses

    def ghost_poses(self, plan: np.ndarray | None) -> dict[str, Pose]:
        """The ghost at the end of the planned configurations `plan` (H, nq), or hidden."""
        names = ["ghost/object", *(f"ghost/tips/{finger}" for finger in FINGERS)]
        if plan is None:
            return {self.node(name): Pose(_HIDDEN) for name in names}
        tips = self.fingertip_positions(plan[-1:])[0]
        obj = self._data.oMi[self._object_geometry_joint] * self._ghost_offset
        poses = {self.node("ghost/object"): Pose(obj.homogeneous)}
        for finger, tip in zip(FINGERS, tips, strict=True):
            poses[self.node(f"ghost/tips/{finger}")] = Pose(pin.SE3(np.eye(3), tip).homogeneous)
        return poses

    def target_pose(self, target: float | np.ndarray | None) -> dict[str, Pose]:
        """The target: a hinge angle [rad], or a free object's pose (x, y, z, qx, qy, qz, qw)."""
        node = self.node("target")
        if target is None:
            return {node: Pose(_HIDDEN)}
        q = self.system.q0.copy()
        target = np.atleast_1d(np.asarray(target, dtype=float))
        if target.shape != (len(self.system.object_q),):
            raise ValueError(f"target must have {len(self.system.object_q)} entries "
                             f"(the object's coordinates), got shape {target.shape}")
        q[self.system.object_q] = target
        q = pin.normalize(self.system.model, q)
        pin.forwardKinematics(self.system.model, self._data, q)
        return {node: Pose(pin.updateFramePlacement(self.system.model, self._data,
                                                    self._object_frame).homogeneous)}

    def poses(self, q: np.ndarray, points: np.ndarray | None = None,
              forces: np.ndarray | None = None, planned_forces: np.ndarray | None = None,
              plan: np.ndarray | None = None,
              target: float | np.ndarray | None = None) -> dict[str, Pose]:
        """Every animated node's pose for one instant (contacts only with `points`)."""
        poses = {}
        if self.target:
            poses.update(self.target_pose(target))
        if self.ghost:
            poses.update(self.ghost_poses(plan))
        poses.update(self.geometry_poses(q))  # last: leaves data at q
        if points is not None:
            poses.update(self.contact_poses(points, forces, planned_forces))
        return poses

    # -- helpers -----------------------------------------------------------------------

    def fingertip_positions(self, qs: np.ndarray) -> np.ndarray:
        """World positions of the four fingertip frames, (len(qs), 4, 3)."""
        model, data = self.system.model, self._data
        out = np.empty((len(qs), len(self._tip_frames), 3))
        for k, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            for j, frame in enumerate(self._tip_frames):
                out[k, j] = pin.updateFramePlacement(model, data, frame).translation
        return out

    def fingertip_forces(self, forces: np.ndarray) -> np.ndarray:
        """Forces per fingertip (4, 3) spread to the pairs (n_pairs, 3), others zero;
        forces already (n_pairs, 3) are returned as they are."""
        forces = np.asarray(forces, dtype=float)
        if forces.shape == (len(self.pairs), 3):
            return forces
        if forces.shape != (len(self._fingertip_pairs), 3):
            raise ValueError(f"forces must be (n_pairs, 3) = ({len(self.pairs)}, 3) or per "
                             f"fingertip ({len(self._fingertip_pairs)}, 3), got {forces.shape}")
        full = np.zeros((len(self.pairs), 3))
        for force, pair in zip(forces, self._fingertip_pairs, strict=True):
            if pair is not None:
                full[pair] = force
        return full


def contact_points(system: System, q: np.ndarray, collision_data: pin.GeometryData | None = None,
                   data: pin.Data | None = None) -> np.ndarray:
    """Witness points on the object per contact pair of the system at `q`, world frame,
    (n_pairs, 3): the model's pairs (the whole hand's too), not the scene's collision
    pairs (the fingertips and the table)."""
    model, geometry_model = system.model, system.scene.collision_model
    data = model.createData() if data is None else data
    collision_data = geometry_model.createData() if collision_data is None else collision_data
    pin.updateGeometryPlacements(model, data, geometry_model, collision_data, q)
    request = coal.DistanceRequest()
    points = np.empty((len(system.pair_names), 3))
    for k, name in enumerate(system.pair_names):
        first, other = (geometry_model.getGeometryId(g) for g in name.split("/"))
        placements = [collision_data.oMg[i] for i in (first, other)]
        result = coal.DistanceResult()
        coal.distance(geometry_model.geometryObjects[first].geometry,
                      coal.Transform3s(placements[0].rotation, placements[0].translation),
                      geometry_model.geometryObjects[other].geometry,
                      coal.Transform3s(placements[1].rotation, placements[1].translation),
                      request, result)
        points[k] = result.getNearestPoint1()
    return points


def _view_transform(system: System, q: np.ndarray) -> np.ndarray:
    """The root's transform: gravity down the viewer's -z, the object at `q` at the origin."""
    gravity = system.model.gravity.linear
    up = -gravity if np.any(gravity) else _Z
    rotation = pin.Quaternion.FromTwoVectors(up, _Z).toRotationMatrix()
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, q)
    centre = pin.updateFramePlacement(system.model, data, object_frame(system)).translation
    return pin.SE3(rotation, -rotation @ centre).homogeneous

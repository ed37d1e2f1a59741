"""Replays of trajectories as standalone Meshcat HTML files.

`write_replay(system, qs, times, path)` writes one HTML file that a browser
opens offline: the three.js viewer of `meshcat` and the scene's visual meshes
are embedded in it, with one animation keyframe per sample of the trajectory.
Contact forces on the object can be drawn as arrows, and contact points as
dots.

The file is made by a `meshcat.Visualizer`, which starts meshcat's server
(a subprocess listening on loopback only) for the time of the call: the server
keeps the scene and turns it into the static HTML. It is killed when the call
returns or raises; no display is needed.

Layout of the Meshcat scene (paths under ``/meshcat``):

- ``replay``: a static transform that shows the scene with gravity pointing
  down the viewer's ``-z`` and the object's frame at ``qs[0]`` at the origin;
- ``replay/visuals/<geometry>``: one node per geometry of
  ``system.scene.visual_model``, animated with its world placement ``oMg``
  (Pinocchio's ``updateGeometryPlacements``), relative to ``replay``;
- ``replay/contacts/<geometry>/point`` and ``.../force``: per contact pair
  (named by the geometry the object touches), the contact point and the
  force arrow, whose tip is at the contact point and whose length is
  ``force_scale * |f|``.

Animation keys are in seconds from ``times[0]`` (clip ``fps`` is 1).
"""

from __future__ import annotations

import html
import io
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stdout
from pathlib import Path
from typing import NamedTuple

import meshcat
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin
import zmq
from meshcat.animation import Animation, AnimationFrameVisualizer
from pinocchio.visualize import MeshcatVisualizer

from ..systems import System

ROOT = "replay"
"""Name of the Meshcat node that holds the replayed scene."""
ARROW_LENGTH = 0.05
"""Length of the longest force arrow when `force_scale` is not given [m]."""
ARROW_RADIUS = 0.0015
POINT_RADIUS = 0.003
SERVER_TIMEOUT_MS = 60_000
"""How long to wait for an answer of the meshcat server before giving up."""
QUATERNION_TOLERANCE = 1e-3
"""Quaternions of `qs` further than this from unit norm are rejected."""

_FORCE_COLOR = 0xD62728
_POINT_COLOR = 0xFFBF00
_HEAD = 0.25
"""Fraction of an arrow's length taken by its head."""
_Z = np.array([0.0, 0.0, 1.0])


class _Contacts(NamedTuple):
    names: tuple[str, ...]  # the geometry each pair's object touches
    points: np.ndarray  # (T, n_pairs, 3), world frame
    forces: np.ndarray | None  # (T, n_pairs, 3), world frame, on the object


def write_replay(
    system: System,
    qs: np.ndarray,
    times: np.ndarray,
    path: Path | str,
    *,
    forces: np.ndarray | None = None,
    contact_points: np.ndarray | None = None,
    title: str | None = None,
    force_scale: float | None = None,
) -> Path:
    """Write an offline HTML replay of the trajectory `qs` at `times` to `path`.

    `qs` is (T, nq), configurations of `system.model`; `times` (T,), strictly
    increasing [s]. `contact_points` (T, n_pairs, 3) are drawn as dots and
    `forces` (T, n_pairs, 3), the contact forces on the object, as arrows
    ending at the contact points, so `forces` needs `contact_points`; the
    pairs are those of `system.pair_names`, all in the world frame.
    `force_scale` [m/N] sets the arrow lengths; by default the largest force
    is drawn `ARROW_LENGTH` long. `title` is the page title (by default
    "<system name> replay").

    Raises ValueError on inputs of the wrong shape, non-finite values, times
    that do not increase, or free-flyer quaternions that are not unit.
    Returns `path` as a `Path`.
    """
    qs, times = _check_trajectory(system.model, qs, times)
    contacts = _check_contacts(system, len(times), forces, contact_points)
    if force_scale is not None and not (np.isfinite(force_scale) and force_scale > 0):
        raise ValueError(f"force_scale must be positive and finite, got {force_scale}")
    page = _render(system, qs, times, contacts, force_scale)
    page = page.replace("<title>MeshCat</title>",
                        f"<title>{html.escape(title or f'{system.name} replay')}</title>", 1)
    path = Path(path)
    path.write_text(page, encoding="utf-8")
    return path


def geometry_placements(model: pin.Model, geometry_model: pin.GeometryModel,
                        qs: np.ndarray) -> np.ndarray:
    """World placements ``oMg`` of every geometry at each q, (T, n_geometries, 4, 4)."""
    data, geometry_data = model.createData(), geometry_model.createData()
    placements = np.empty((len(qs), geometry_model.ngeoms, 4, 4))
    for k, q in enumerate(qs):
        pin.updateGeometryPlacements(model, data, geometry_model, geometry_data, q)
        placements[k] = [placement.homogeneous for placement in geometry_data.oMg]
    return placements


def _check_array(name: str, value: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """`value` as a float array of `shape`, with only finite entries."""
    array = np.asarray(value, dtype=float)
    if array.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} has non-finite entries (NaN or inf)")
    return array


def _check_trajectory(model: pin.Model, qs: np.ndarray,
                      times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Checked `qs` (quaternions normalized) and `times`."""
    qs = np.asarray(qs, dtype=float)
    if qs.ndim != 2 or qs.shape[0] < 1 or qs.shape[1] != model.nq:
        raise ValueError(f"qs must have shape (T, nq) = (T, {model.nq}) with T >= 1, "
                         f"got {qs.shape}")
    qs = _check_array("qs", qs, qs.shape)
    times = _check_array("times", times, (len(qs),))
    if np.any(np.diff(times) <= 0.0):
        step = int(np.argmax(np.diff(times) <= 0.0))
        raise ValueError(f"times must be strictly increasing, but times[{step + 1}] = "
                         f"{times[step + 1]} <= times[{step}] = {times[step]}")
    return np.array([_normalized(model, q) for q in qs]), times


def _normalized(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """`q` with unit quaternions; raises ValueError if one is far from unit."""
    if not pin.isNormalized(model, q, QUATERNION_TOLERANCE):
        raise ValueError("qs has a quaternion whose norm is not 1 "
                         f"(tolerance {QUATERNION_TOLERANCE}): {q}")
    return pin.normalize(model, q)


def _check_contacts(system: System, steps: int, forces: np.ndarray | None,
                    points: np.ndarray | None) -> _Contacts | None:
    """The contact data to draw, checked against the system's pairs."""
    if points is None:
        if forces is not None:
            raise ValueError("forces are drawn at contact_points: pass contact_points too")
        return None
    shape = (steps, len(system.pair_names), 3)
    names = tuple(name.split("/")[-1] for name in system.pair_names)
    return _Contacts(names, _check_array("contact_points", points, shape),
                     None if forces is None else _check_array("forces", forces, shape))


@contextmanager
def _meshcat_server() -> Iterator[meshcat.Visualizer]:
    """A `meshcat.Visualizer` with its own server, killed on exit."""
    with redirect_stdout(io.StringIO()):  # meshcat prints the server's URL
        vis = meshcat.Visualizer()
    window = vis.window
    try:
        window.zmq_socket.setsockopt(zmq.RCVTIMEO, SERVER_TIMEOUT_MS)
        window.zmq_socket.setsockopt(zmq.SNDTIMEO, SERVER_TIMEOUT_MS)
        yield vis
    except zmq.Again as error:
        raise RuntimeError(f"the meshcat server did not answer within "
                           f"{SERVER_TIMEOUT_MS / 1000:g} s") from error
    finally:
        window.zmq_socket.close(linger=0)
        window.server_proc.kill()
        window.server_proc.communicate()  # reaps it and closes its pipes


def _render(system: System, qs: np.ndarray, times: np.ndarray,
            contacts: _Contacts | None, force_scale: float | None) -> str:
    """The static HTML of the animated scene."""
    visual_model = system.scene.visual_model
    with _meshcat_server() as vis:
        viz = MeshcatVisualizer(system.model, None, visual_model)
        viz.initViewer(viewer=vis)
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)  # Pinocchio only warns on a bad mesh
            viz.loadViewerModel(rootNodeName=ROOT)
        viz.display(qs[0])  # initial poses, with the meshes' scales
        _set_view(vis, system, qs[0])
        animation = Animation(default_framerate=1)
        frames = [animation.at_frame(vis, t - times[0]) for t in times]
        placements = geometry_placements(system.model, visual_model, qs)
        _animate_geometries(frames, visual_model, placements)
        if contacts is not None:
            _draw_contacts(vis, frames, contacts, force_scale)
        vis.set_animation(animation, play=True)
        return vis.static_html()


def _set_view(vis: meshcat.Visualizer, system: System, q: np.ndarray) -> None:
    """Up (against gravity) as the viewer's z, the object at the origin, no grid."""
    gravity = system.model.gravity.linear
    up = -gravity if np.any(gravity) else _Z
    rotation = pin.Quaternion.FromTwoVectors(up, _Z).toRotationMatrix()
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, q)
    centre = data.oMi[system.model.getJointId(system.scene.object_joint)].translation
    vis[ROOT].set_transform(pin.SE3(rotation, -rotation @ centre).homogeneous)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    # The camera's position is in three.js axes (y up): viewer (x, y, z) is (x, z, -y).
    vis["/Cameras/default/rotated/<object>"].set_property("position", [0.09, 0.12, 0.17])


def _animate_geometries(frames: list[AnimationFrameVisualizer],
                        geometry_model: pin.GeometryModel, placements: np.ndarray) -> None:
    """One keyframe per sample for each geometry node: its placement ``oMg``."""
    names = [geometry.name for geometry in geometry_model.geometryObjects]
    for frame, frame_placements in zip(frames, placements, strict=True):
        for name, placement in zip(names, frame_placements, strict=True):
            frame[f"{ROOT}/visuals/{name}"].set_transform(placement)


def _draw_contacts(vis: meshcat.Visualizer, frames: list[AnimationFrameVisualizer],
                   contacts: _Contacts, force_scale: float | None) -> None:
    """Dots at the contact points and, if forces are given, arrows ending there."""
    point_material = mg.MeshLambertMaterial(color=_POINT_COLOR)
    for i, name in enumerate(contacts.names):
        node = f"{ROOT}/contacts/{name}"
        vis[f"{node}/point"].set_object(mg.Sphere(POINT_RADIUS), point_material)
        for frame, point in zip(frames, contacts.points[:, i], strict=True):
            frame[f"{node}/point"].set_property("position", "vector3", point.tolist())
    if contacts.forces is None:
        return
    largest = float(np.max(np.linalg.norm(contacts.forces, axis=-1)))
    scale = force_scale if force_scale is not None else ARROW_LENGTH / max(largest, 1e-12)
    for i, name in enumerate(contacts.names):
        node = f"{ROOT}/contacts/{name}/force"
        _set_unit_arrow(vis[node])
        for frame, point, force in zip(frames, contacts.points[:, i], contacts.forces[:, i],
                                       strict=True):
            _set_arrow_key(frame[node], point, scale * force)


def _set_unit_arrow(vis: meshcat.Visualizer) -> None:
    """An arrow of length 1 along the node's z, its tail at the node's origin."""
    material = mg.MeshLambertMaterial(color=_FORCE_COLOR)
    y_to_z = pin.SE3(pin.utils.rotate("x", np.pi / 2), np.zeros(3))  # three.js cylinders: y
    parts = {
        "shaft": (mg.Cylinder(1.0 - _HEAD, ARROW_RADIUS), (1.0 - _HEAD) / 2),
        "head": (mg.Cylinder(_HEAD, radiusTop=0.0, radiusBottom=2.5 * ARROW_RADIUS),
                 1.0 - _HEAD / 2),
    }
    for part, (geometry, centre) in parts.items():
        vis[part].set_object(geometry, material)
        vis[part].set_transform((pin.SE3(np.eye(3), centre * _Z) * y_to_z).homogeneous)


def _set_arrow_key(frame: AnimationFrameVisualizer, tip: np.ndarray,
                   arrow: np.ndarray) -> None:
    """Key the arrow node so that the unit arrow becomes `arrow` ending at `tip`."""
    length = float(np.linalg.norm(arrow))
    if length == 0.0:  # hidden: a non-singular, invisibly small scale
        frame.set_property("scale", "vector3", [1e-9, 1e-9, 1e-9])
        frame.set_transform(pin.SE3(np.eye(3), tip).homogeneous)
        return
    rotation = pin.Quaternion.FromTwoVectors(_Z, arrow / length).toRotationMatrix()
    frame.set_property("scale", "vector3", [1.0, 1.0, length])
    frame.set_transform(pin.SE3(rotation, tip - arrow).homogeneous)

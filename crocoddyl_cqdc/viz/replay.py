"""Replays of trajectories as standalone Meshcat HTML files.

`write_replay(system, qs, times, path)` writes one HTML file that a browser
opens offline: the three.js viewer of `meshcat` and the scene's visual meshes
are embedded in it once, with one animation keyframe (node transforms) per
kept sample of the trajectory; meshcat's "Animations" panel has play, pause,
reset and a time slider. Samples closer than ``1 / fps`` are dropped (25 fps
by default), which bounds the file at about 1.7 MB plus 75 kB per second of
replay (the hand's meshes are ~1.3 MB).

What is drawn is `scene.HandScene`'s: the hand and the object with its
rotation markings, measured and planned contact forces as arrows (red and
green, on one logarithmic scale, its legend beside the hand) at the contact
points, a ghost of the MPC's planned horizon and the object's target.

Opening the page with ``?t=<seconds>`` (for example ``replay.html?t=2.5``)
shows it paused at that time; ``?paused`` only pauses. A line at the
bottom of the page says so (`HELP_LINE`).

The file is made by a `meshcat.Visualizer` of a `server.Server`, meshcat's
server (a subprocess listening on loopback only) for the time of the call:
the server keeps the scene and turns it into the static HTML. It is killed
when the call returns or raises; no display is needed.

Layout of the Meshcat scene: `scene`'s, under ``/meshcat/replay`` (`ROOT`),
whose static transform shows gravity pointing down the viewer's ``-z`` and
the object's frame at ``qs[0]`` at the origin. Animation keys are in seconds
from ``times[0]`` (clip ``fps`` is 1).
"""

from __future__ import annotations

import html
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NamedTuple

import meshcat
import numpy as np
import pinocchio as pin
import zmq
from meshcat.animation import Animation, AnimationFrameVisualizer

from ..systems import System
from . import scene
from .scene import ROOT, HandScene, Pose
from .server import Server

SERVER_TIMEOUT_MS = 60_000
"""How long to wait for an answer of the meshcat server before giving up."""
QUATERNION_TOLERANCE = 1e-3
"""Quaternions of `qs` further than this from unit norm are rejected."""
FPS = 25.0
"""Default largest frame rate of a replay [1/s]: denser samples are dropped."""

_SEEK_SCRIPT = """<script>
(function () {
  // replay.html?t=2.5 shows the replay paused at 2.5 s; ?paused only pauses.
  var query = new URLSearchParams(window.location.search);
  if (!query.has("t") && !query.has("paused")) { return; }
  var time = parseFloat(query.get("t") || "0");
  var tries = 0;
  function seek() {
    var animator = viewer.animator;
    if ((!animator || animator.actions.length === 0) && tries++ < 200) {
      window.setTimeout(seek, 25);
      return;
    }
    animator.pause();
    animator.seek(time);
    animator.display_progress(time);
    document.title = document.title + " @ " + time + " s";
  }
  seek();
})();
</script>
"""
HELP_LINE = ("Play, pause, time: Open Controls > Animations. A moment: add ?t=SECONDS to "
             "the address (replay.html?t=2.5: paused at 2.5 s).")
"""What the page says at its bottom of how to move in time."""
_HELP = ('<div id="replay-help" style="position: fixed; left: 8px; bottom: 6px; '
         'font: 12px sans-serif; color: #f0f0f0; text-shadow: 0 0 3px #000; '
         f'pointer-events: none;">{html.escape(HELP_LINE)}</div>\n')


class _Contacts(NamedTuple):
    names: tuple[str, ...]  # the geometry each pair's object touches
    points: np.ndarray  # (T, n_pairs, 3), world frame
    forces: np.ndarray | None  # (T, n_pairs, 3), world frame, on the object
    planned: np.ndarray | None  # (T, n_pairs, 3), world frame, on the object


def write_replay(
    system: System,
    qs: np.ndarray,
    times: np.ndarray,
    path: Path | str,
    *,
    forces: np.ndarray | None = None,
    contact_points: np.ndarray | None = None,
    title: str | None = None,
    planned_forces: np.ndarray | None = None,
    plans: np.ndarray | None = None,
    targets: np.ndarray | float | None = None,
    fps: float | None = FPS,
    markings: bool = True,
) -> Path:
    """Write an offline HTML replay of the trajectory `qs` at `times` to `path`.

    `qs` is (T, nq), configurations of `system.model`; `times` (T,), strictly
    increasing [s]. `contact_points` (T, n_pairs, 3) are drawn as dots,
    `forces` (T, n_pairs, 3), the measured contact forces on the object, as
    red arrows ending at the contact points and `planned_forces` (same shape,
    e.g. the MPC's first planned force) as green ones, so forces need
    `contact_points`; the pairs are those of `system.pair_names`, all in the
    world frame. Arrows are `scene.arrow_length` long, whatever the run.

    `plans` (T, H, nq), the MPC's planned configurations over its horizon at
    each sample, draws a ghost of the object and fingertips at ``plans[:, -1]``.
    `targets`, the object's target: a hinge angle [rad] (scalar or (T,)), or a
    free object's pose (7,) or (T, 7) (position, quaternion x y z w).
    `fps`: samples closer in time than ``1 / fps`` to the last kept one are
    dropped (None keeps all); the first and last are kept. `markings` draws
    the object's axes and bands. `title` is the page title (by default
    "<system name> replay").

    Raises ValueError on inputs of the wrong shape, non-finite values, times
    that do not increase, or free-flyer quaternions that are not unit.
    Returns `path` as a `Path`.
    """
    qs, times = _check_trajectory(system.model, qs, times)
    contacts = _check_contacts(system, len(times), forces, contact_points, planned_forces)
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive and finite or None, got {fps}")
    if plans is not None:
        plans = np.asarray(plans, dtype=float)
        if plans.ndim != 3 or plans.shape[0] != len(times) or plans.shape[2] != system.nq:
            raise ValueError(f"plans must have shape (T, H, nq) = ({len(times)}, H, "
                             f"{system.nq}), got {plans.shape}")
        plans = _check_array("plans", plans, plans.shape)
    targets = _check_targets(system, len(times), targets)
    keep = keep_samples(times, fps)
    page = _render(system, qs[keep], times[keep],
                   None if contacts is None else _Contacts(
                       contacts.names, contacts.points[keep],
                       None if contacts.forces is None else contacts.forces[keep],
                       None if contacts.planned is None else contacts.planned[keep]),
                   None if plans is None else plans[keep],
                   None if targets is None else targets[keep], markings)
    page = page.replace("<title>MeshCat</title>",
                        f"<title>{html.escape(title or f'{system.name} replay')}</title>", 1)
    page = page.replace("</body>", _HELP + _SEEK_SCRIPT + "</body>", 1)
    path = Path(path)
    path.write_text(page, encoding="utf-8")
    return path


def keep_samples(times: np.ndarray, fps: float | None) -> np.ndarray:
    """Indices of `times` kept at no more than `fps` frames per second (all if None)."""
    if fps is None or len(times) <= 2:
        return np.arange(len(times))
    period, kept = 1.0 / fps, [0]
    for k in range(1, len(times) - 1):
        if times[k] - times[kept[-1]] >= period * (1 - 1e-9):
            kept.append(k)
    kept.append(len(times) - 1)
    return np.array(kept)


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
                    points: np.ndarray | None,
                    planned: np.ndarray | None = None) -> _Contacts | None:
    """The contact data to draw, checked against the system's pairs."""
    if points is None:
        if forces is not None or planned is not None:
            raise ValueError("forces are drawn at contact_points: pass contact_points too")
        return None
    shape = (steps, len(system.pair_names), 3)
    return _Contacts(scene.pair_geometry_names(system),
                     _check_array("contact_points", points, shape),
                     None if forces is None else _check_array("forces", forces, shape),
                     None if planned is None else _check_array("planned_forces", planned, shape))


def _check_targets(system: System, steps: int,
                   targets: np.ndarray | float | None) -> np.ndarray | None:
    """Targets as (T, n_object_q), one row per sample, or None."""
    if targets is None:
        return None
    n = len(system.object_q)
    targets = np.asarray(targets, dtype=float)
    if n == 1 and targets.ndim <= 1:
        targets = targets.reshape(-1, 1)
    if targets.ndim == 1:
        targets = targets[None]
    if targets.shape[0] == 1:
        targets = np.repeat(targets, steps, axis=0)
    return _check_array("targets", targets, (steps, n))


@contextmanager
def _meshcat_server() -> Iterator[meshcat.Visualizer]:
    """A `meshcat.Visualizer` with its own server, killed on exit."""
    server = Server()
    socket = server.vis.window.zmq_socket
    try:
        socket.setsockopt(zmq.RCVTIMEO, SERVER_TIMEOUT_MS)
        socket.setsockopt(zmq.SNDTIMEO, SERVER_TIMEOUT_MS)
        yield server.vis
    except zmq.Again as error:
        raise RuntimeError(f"the meshcat server did not answer within "
                           f"{SERVER_TIMEOUT_MS / 1000:g} s") from error
    finally:
        server.stop()


def _render(system: System, qs: np.ndarray, times: np.ndarray,
            contacts: _Contacts | None, plans: np.ndarray | None = None,
            targets: np.ndarray | None = None, markings: bool = True) -> str:
    """The static HTML of the animated scene."""
    drawing = HandScene(system, ROOT, markings=markings, contacts=contacts is not None,
                        ghost=plans is not None, target=targets is not None)
    with _meshcat_server() as vis:
        drawing.set_camera(vis, qs[0])
        drawing.load(vis, qs[0])
        animation = Animation(default_framerate=1)
        for k, t in enumerate(times):
            poses = drawing.poses(
                qs[k],
                points=None if contacts is None else contacts.points[k],
                forces=None if contacts is None or contacts.forces is None
                else contacts.forces[k],
                planned_forces=None if contacts is None or contacts.planned is None
                else contacts.planned[k],
                plan=None if plans is None else plans[k],
                target=None if targets is None else targets[k])
            _key(animation.at_frame(vis, t - times[0]), poses)
        vis.set_animation(animation, play=True)
        return vis.static_html()


def _key(frame: AnimationFrameVisualizer, poses: dict[str, Pose]) -> None:
    """Key every node's transform (and scale, for arrows and hidden nodes) in `frame`."""
    for node, pose in poses.items():
        if pose.scale is not None:
            frame[node].set_property("scale", "vector3", pose.scale.tolist())
        frame[node].set_transform(pose.transform)

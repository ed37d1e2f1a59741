"""A live Meshcat viewer of a running loop.

``viewer = Viewer(system)`` starts a meshcat server on localhost
(`server.Server`: killed however the process ends; or, with
``url="tcp://127.0.0.1:6000"``, connects to a running one, e.g. one started
by ``meshcat-server``), sets the camera and loads the scene of
`scene.HandScene` once, then prints the web address to open (`web_url`).
``viewer.wait()`` blocks until a browser has the page open (or a timeout),
so that a person sees the run from its start. ``viewer.show(q, ...)`` then
streams a state; it is rate-limited so that drawing never costs the loop
more than `max_load` of its wall time (10 %) nor draws more than `max_rate`
frames per second (30 Hz): calls in between only remember their arguments
and return in about a microsecond; `flush()` draws the last one.
``close()`` (or ``with Viewer(...) as viewer:``) stops the server it started.

A drawn frame is one ``set_transform`` per node (about 45: the hand's
20-odd meshes, markings, arrows, ghost, target). meshcat's own client sends
each as a blocking round trip with pure-Python msgpack (~12 ms a frame); here
they are packed with numpy and pipelined to the server on a zmq DEALER
socket, the replies collected at the next frame, which costs the loop
~0.5 ms a frame.
"""

from __future__ import annotations

import time
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import umsgpack
import zmq
from meshcat.commands import SetObject

from ..systems import System
from ..systems.allegro import FINGERS
from .scene import PLANNED_COLOR, HandScene, Pose, contact_points
from .server import Server, quiet

ROOT = "live"
MAX_RATE = 30.0
"""Most frames drawn per second [Hz]."""
MAX_LOAD = 0.1
"""Largest share of wall time spent drawing."""
TIMEOUT_MS = 10_000


class Viewer:
    """A Meshcat view of `system` that `show` updates; see the module's docstring.

    `url`: a meshcat server's zmq address to connect to; None starts one
    (killed by `close`). `open_browser` opens the page in the default browser.
    """

    def __init__(self, system: System, url: str | None = None, *,
                 max_rate: float = MAX_RATE, max_load: float = MAX_LOAD,
                 open_browser: bool = False, paths: bool = True, verbose: bool = True) -> None:
        if not (max_rate > 0 and 0 < max_load <= 1):
            raise ValueError(f"need max_rate > 0 and 0 < max_load <= 1, got {max_rate}, "
                             f"{max_load}")
        self.system = system
        self.max_rate = float(max_rate)
        self.max_load = float(max_load)
        self.paths = paths
        self.server: Server | None = None
        """The server this viewer started (None when it connected to `url`)."""
        if url is None:
            self.server = Server()
            self.vis = self.server.vis
        else:
            with quiet():
                self.vis = meshcat.Visualizer(zmq_url=url)
        self._window = self.vis.window
        socket = self._window.zmq_socket
        socket.setsockopt(zmq.RCVTIMEO, TIMEOUT_MS)
        socket.setsockopt(zmq.SNDTIMEO, TIMEOUT_MS)
        self.web_url: str = self._window.web_url
        self.scene = HandScene(system, ROOT)
        self.scene.set_camera(self.vis)  # first: a page that connects gets it first
        self.vis[ROOT].delete()
        self.scene.load(self.vis)
        self._sender = _Sender(self._window.zmq_url)
        self._data = system.model.createData()
        self._collision_data = system.scene.collision_model.createData()
        # q0 with no force, plan or target: a page that connects before the first `show`
        # gets the arrows, ghost and target hidden rather than at the origin, unscaled.
        self._send(self.scene.poses(system.q0, contact_points(
            system, system.q0, self._collision_data, self._data)))
        self._sender.collect()
        self._next = 0.0  # perf_counter time before which show() skips
        self._pending: dict[str, Any] | None = None
        self._path_points: dict[str, int] = {}
        self._last_xs: np.ndarray | None = None
        self.drawn = 0
        self.skipped = 0
        self.draw_time = 0.0
        """Total wall time spent drawing [s]."""
        self._closed = False
        if verbose:
            print(f"Meshcat live viewer of {system.name}: {self.web_url}", flush=True)
        if open_browser:
            self._window.open()

    def __enter__(self) -> Viewer:
        return self

    def wait(self, timeout: float | None = None) -> bool:
        """Block until a browser has the page open, or `timeout` seconds passed (None: no
        limit); return whether one has.

        A server this viewer did not start tells of a browser only by holding every
        other request until one connects (meshcat's ``wait``), so there the wait has
        no timeout: `timeout` must be None.
        """
        if self.server is not None:
            return self.server.wait_for_browser(timeout)
        if timeout is not None:
            raise ValueError("a server this viewer did not start cannot be waited on with a "
                             "timeout (meshcat's wait blocks the server until a browser comes)")
        socket = zmq.Context.instance().socket(zmq.REQ)
        socket.setsockopt(zmq.LINGER, 0)
        socket.connect(self._window.zmq_url)
        try:
            socket.send(b"wait")
            while not socket.poll(1000):  # in slices, so that Ctrl-C is seen
                pass
            socket.recv()
        finally:
            socket.close()
        return True

    def __exit__(self, *exc: object) -> None:
        self.close()

    def show(self, q: np.ndarray, forces: np.ndarray | None = None,
             planned_forces: np.ndarray | None = None, plan: Any = None,
             target: float | np.ndarray | None = None,
             points: np.ndarray | None = None) -> bool:
        """Draw the state, unless the rate limit says to skip; returns whether it drew.

        `q` (nq,); `forces` and `planned_forces` on the object, world frame
        [N], per contact pair (n_pairs, 3) or per fingertip (4, 3), drawn at
        `points` (n_pairs, 3; by default the witness points on the object at
        `q`). `plan`: the MPC's planned configurations (H, nq) or an object
        with `xs` (`MPCResult`); if `planned_forces` is None, the plan's first
        forces are drawn. `target`: hinge angle [rad] or free pose (7,).
        The arrays are read when the frame is drawn: do not modify them in
        place before the next `show` or `flush`.
        """
        now = time.perf_counter()
        if now < self._next:
            self._pending = {"q": q, "forces": forces, "planned_forces": planned_forces,
                             "plan": plan, "target": target, "points": points}
            self.skipped += 1
            return False
        self._draw(q, forces, planned_forces, plan, target, points)
        end = time.perf_counter()
        cost = end - now
        self.draw_time += cost
        self._next = now + max(1.0 / self.max_rate, cost / self.max_load)
        return True

    def flush(self) -> bool:
        """Draw the last skipped state, if any; returns whether it drew."""
        if self._pending is None:
            return False
        start = time.perf_counter()
        self._draw(**self._pending)
        self.draw_time += time.perf_counter() - start
        return True

    def _draw(self, q: np.ndarray, forces: np.ndarray | None,
              planned_forces: np.ndarray | None, plan: Any,
              target: float | np.ndarray | None, points: np.ndarray | None) -> None:
        self._pending = None
        system, drawing = self.system, self.scene
        q = np.asarray(q, dtype=float)
        if q.shape != (system.nq,):
            raise ValueError(f"q must have shape ({system.nq},), got {q.shape}")
        xs = getattr(plan, "xs", plan)
        if planned_forces is None and hasattr(plan, "forces"):
            planned_forces = np.asarray(plan.forces)[0]
        if xs is not None:
            xs = np.asarray(xs, dtype=float)
            if xs.ndim != 2 or xs.shape[1] != system.nq:
                raise ValueError(f"plan must be (H, {system.nq}) configurations, got {xs.shape}")
        if forces is not None:
            forces = drawing.fingertip_forces(forces)
        if planned_forces is not None:
            planned_forces = drawing.fingertip_forces(planned_forces)
        if points is None:
            points = contact_points(system, q, self._collision_data, self._data)
        poses = drawing.poses(q, points, forces, planned_forces, xs, target)
        if self.paths and not _same(xs, self._last_xs):
            self._draw_paths(xs)
            self._last_xs = None if xs is None else xs.copy()
        self._send(poses)
        self.drawn += 1

    def _send(self, poses: dict[str, Pose]) -> None:
        self._sender.collect()
        self._sender.set_transforms(list(poses), np.array([pose.matrix() for pose in poses.values()]))

    def _draw_paths(self, xs: np.ndarray | None) -> None:
        """The fingertips' planned paths as lines (hidden without a plan)."""
        if xs is None:
            for finger in list(self._path_points):
                self.vis[f"{ROOT}/ghost/paths/{finger}"].delete()
            self._path_points.clear()
            return
        tips = self.scene.fingertip_positions(xs)
        for j, finger in enumerate(FINGERS):
            line = mg.Line(mg.PointsGeometry(tips[:, j].T.astype(np.float32)),
                           mg.LineBasicMaterial(color=PLANNED_COLOR, linewidth=2))
            self._sender.set_object(f"{ROOT}/ghost/paths/{finger}", line)
            self._path_points[finger] = len(tips)

    def stats(self) -> dict[str, float]:
        """Frames drawn and skipped, and the mean wall time per drawn frame [s]."""
        return {"drawn": self.drawn, "skipped": self.skipped,
                "mean_draw_s": self.draw_time / max(self.drawn, 1)}

    def close(self) -> None:
        """Close the connection and stop the server this viewer started."""
        if self._closed:
            return
        self._closed = True
        self._sender.close()
        if self.server is not None:
            self.server.stop()
        else:
            self._window.zmq_socket.close(linger=0)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass



def _same(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    if a is None or b is None:
        return a is b
    return a.shape == b.shape and bool(np.array_equal(a, b))


_FLOAT32 = np.dtype([("tag", "u1"), ("value", ">f4")])


def _msgpack_str(text: str) -> bytes:
    data = text.encode("utf-8")
    if len(data) < 32:
        return bytes([0xA0 | len(data)]) + data
    if len(data) < 256:
        return bytes([0xD9, len(data)]) + data
    return bytes([0xDA]) + len(data).to_bytes(2, "big") + data


class _Sender:
    """Pipelined meshcat commands on a DEALER socket (the server's socket is a REP).

    `set_transform` packs meshcat's ``{"type", "path", "matrix"}`` message
    (16 column-major float32) with numpy; `collect` waits for the replies of
    the messages sent before, so at most one frame is in flight.
    """

    def __init__(self, url: str) -> None:
        self.socket = zmq.Context.instance().socket(zmq.DEALER)
        self.socket.setsockopt(zmq.LINGER, 0)
        self.socket.connect(url)
        self.outstanding = 0
        self._headers: dict[str, tuple[bytes, bytes]] = {}

    def _header(self, node: str) -> tuple[bytes, bytes]:
        header = self._headers.get(node)
        if header is None:
            path = "/meshcat/" + node.lstrip("/")
            header = (path.encode("utf-8"),
                      b"\x83" + _msgpack_str("type") + _msgpack_str("set_transform")
                      + _msgpack_str("path") + _msgpack_str(path)
                      + _msgpack_str("matrix") + b"\xdc\x00\x10")
            self._headers[node] = header
        return header

    def set_transforms(self, nodes: list[str], matrices: np.ndarray) -> None:
        """Send ``set_transform`` of each node, matrices (n, 4, 4)."""
        body = np.empty((len(nodes), 16), _FLOAT32)
        body["tag"] = 0xCA
        body["value"] = matrices.transpose(0, 2, 1).reshape(len(nodes), 16)
        data = body.tobytes()
        size = 16 * _FLOAT32.itemsize
        send = self.socket.send_multipart
        for k, node in enumerate(nodes):
            path, header = self._header(node)
            send([b"", b"set_transform", path, header + data[k * size:(k + 1) * size]])
        self.outstanding += len(nodes)

    def set_object(self, node: str, obj: mg.Object) -> None:
        path = "/meshcat/" + node.lstrip("/")
        data = umsgpack.packb(SetObject(obj, path=_Path(path)).lower())
        self.socket.send_multipart([b"", b"set_object", path.encode("utf-8"), data])
        self.outstanding += 1

    def collect(self) -> None:
        """Wait for the server's replies to everything sent so far."""
        while self.outstanding:
            if not self.socket.poll(TIMEOUT_MS):
                raise RuntimeError(f"the meshcat server did not answer within "
                                   f"{TIMEOUT_MS / 1000:g} s")
            self.socket.recv_multipart()
            self.outstanding -= 1

    def close(self) -> None:
        self.socket.close(linger=0)


class _Path:
    """What meshcat's commands call ``.lower()`` on for the path."""

    def __init__(self, path: str) -> None:
        self.path = path

    def lower(self) -> str:
        return self.path

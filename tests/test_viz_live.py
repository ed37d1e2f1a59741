"""The live viewer against a local meshcat server: transforms reach the server,
the rate limit skips calls, wait() sees a page connect, close() stops the server."""

from __future__ import annotations

import asyncio
import base64
import re
import time

import numpy as np
import pinocchio as pin
import pytest
import tornado.websocket
import umsgpack

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.viz import Viewer
from crocoddyl_cqdc.viz.live import ROOT
from crocoddyl_cqdc.viz.scene import arrow_length


def _server_transforms(viewer: Viewer) -> dict[str, np.ndarray]:
    """The transforms the server holds, by path, as 4x4 (from its static page)."""
    viewer._sender.collect()
    page = viewer.vis.static_html()
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)
    out = {}
    for blob in blobs:
        command = umsgpack.unpackb(base64.b64decode(blob))
        if command["type"] == "set_transform":
            out[command["path"]] = np.array(command["matrix"], dtype=float).reshape(4, 4).T
    return out


def _object_frame(system: cq.System, q: np.ndarray) -> np.ndarray:
    data = system.model.createData()
    pin.forwardKinematics(system.model, data, q)
    return data.oMi[system.model.getJointId(system.scene.object_joint)].homogeneous


@pytest.fixture(scope="module")
def viewer():
    system = cq.load_system("rotz_sphere")
    with Viewer(system, max_rate=1e6, max_load=1.0, verbose=False) as view:
        yield view


def test_show_updates_transforms(viewer: Viewer) -> None:
    system = viewer.system
    q = system.q0.copy()
    q[system.object_q[0]] = 0.7
    forces = np.tile([0.0, 0.0, 2.0], (4, 1))
    plan = np.stack([q, q + 0.05])
    assert viewer.show(q, forces=forces, plan=plan, target=1.2)
    transforms = _server_transforms(viewer)
    data, visual_data = system.model.createData(), system.scene.visual_model.createData()
    pin.updateGeometryPlacements(system.model, data, system.scene.visual_model, visual_data, q)
    for geometry, placement in zip(system.scene.visual_model.geometryObjects, visual_data.oMg,
                                   strict=True):
        got = transforms[f"/meshcat/{ROOT}/visuals/{geometry.name}"]
        np.testing.assert_allclose(got, placement.homogeneous, atol=1e-6)  # float32
    np.testing.assert_allclose(transforms[f"/meshcat/{ROOT}/markings"],
                               _object_frame(system, q), atol=1e-6)
    q_target = q.copy()
    q_target[system.object_q[0]] = 1.2
    np.testing.assert_allclose(transforms[f"/meshcat/{ROOT}/target"],
                               _object_frame(system, q_target), atol=1e-6)
    name = system.pair_names[0].split("/")[-1]
    arrow = transforms[f"/meshcat/{ROOT}/contacts/{name}/force"]
    assert np.linalg.norm(arrow[:3, 2]) == pytest.approx(arrow_length(2.0), rel=1e-5)


def test_rate_limit_skips_and_flush_draws(viewer: Viewer) -> None:
    viewer.max_rate, viewer.max_load = 5.0, 0.1
    viewer._next = 0.0
    q = viewer.system.q0.copy()
    drawn = [viewer.show(q) for _ in range(50)]
    assert drawn[0] and not any(drawn[1:])
    start = time.perf_counter()
    for _ in range(1000):
        viewer.show(q)
    skipped_cost = (time.perf_counter() - start) / 1000
    assert skipped_cost < 50e-6
    q[viewer.system.object_q[0]] = -0.4
    viewer.show(q)
    assert viewer.flush()
    markings = _server_transforms(viewer)[f"/meshcat/{ROOT}/markings"]
    np.testing.assert_allclose(markings, _object_frame(viewer.system, q), atol=1e-6)
    assert not viewer.flush()
    viewer.max_rate, viewer.max_load = 1e6, 1.0


def test_drawing_costs_little(viewer: Viewer) -> None:
    q = viewer.system.q0.copy()
    costs = []
    for k in range(20):
        time.sleep(0.01)
        q[0] = 0.01 * k
        start = time.perf_counter()
        viewer.show(q, forces=np.ones((4, 3)))
        costs.append(time.perf_counter() - start)
    assert np.median(costs) < 5e-3, costs


def test_bad_q_raises(viewer: Viewer) -> None:
    viewer._next = 0.0
    with pytest.raises(ValueError, match="q must have shape"):
        viewer.show(np.zeros(3))


def test_close_stops_server() -> None:
    view = Viewer(cq.load_system("rotz_cuboid"), verbose=False)
    assert view.web_url.startswith("http://127.0.0.1:")
    process = view._window.server_proc
    view.show(view.system.q0)
    view.close()
    assert process.poll() is not None
    view.close()  # idempotent


def test_wait_returns_once_a_page_connects(viewer: Viewer) -> None:
    """What a browser's page does first, a websocket to the server's address, ends the wait."""
    assert viewer.server is not None and viewer.server.browsers == 0
    start = time.perf_counter()
    assert not viewer.wait(0.2)
    assert time.perf_counter() - start >= 0.2
    socket_url = "ws" + viewer.web_url.removesuffix("static/").removeprefix("http")

    async def visit() -> bool:
        page = await tornado.websocket.websocket_connect(socket_url)
        seen = await asyncio.to_thread(viewer.wait, 10.0)
        page.close()
        return seen

    assert asyncio.run(visit())
    for _ in range(100):  # the server notes the page's leaving a moment later
        if viewer.server.browsers == 0:
            break
        time.sleep(0.05)
    assert viewer.server.browsers == 0


def test_a_server_started_elsewhere_is_waited_on_without_timeout(viewer: Viewer) -> None:
    other = Viewer(viewer.system, url=viewer._window.zmq_url, verbose=False)
    try:
        assert other.server is None
        with pytest.raises(ValueError, match="cannot be waited on with a timeout"):
            other.wait(1.0)
    finally:
        other.close()

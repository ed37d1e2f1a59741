"""A replay and the live viewer in a real browser: headless Chromium renders the
pages (software GL).

The replay is opened with ``?t=<s>`` (the replay's seek parameter) to take
screenshots at two animation times, with `scripts/make_figure.py`'s
`screenshot`. Checks: the canvas is not blank, the hand's meshes are drawn
(enough grey pixels, the background being a blue gradient), and the object's
markings move between the two times; and ``scripts/make_figure.py``, the
README's figure, writes its screenshot of a short demo. The live viewer's
page is opened while ``cqdc run --live`` streams a run that waits for it,
and must show the hand and the ball's yellow equator at the camera's
distance. Everything is written under pytest's tmp_path. Without Chromium on
PATH the tests skip (``scripts/install_chromium.sh`` installs one; ``.ci/run``
runs it).
"""

from __future__ import annotations

import asyncio
import base64
import json
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import tornado.websocket

from test_cli_live import read_until, start_cqdc

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.viz import write_replay
from crocoddyl_cqdc.viz.scene import contact_points

MAKE_FIGURE = Path(__file__).resolve().parents[1] / "scripts" / "make_figure.py"
sys.path.insert(0, str(MAKE_FIGURE.parent))
try:
    from make_figure import NO_BROWSER, SIZE, find_browser, screenshot
finally:
    sys.path.remove(str(MAKE_FIGURE.parent))


def _pixels(path: Path) -> np.ndarray:
    """The RGB pixels (H, W, 3) of the PNG `path`."""
    from PIL import Image

    return np.asarray(Image.open(path).convert("RGB"), dtype=float)


def _grey(image: np.ndarray) -> np.ndarray:
    """The hand's dark grey pixels (the background is a blue gradient, b well above r)."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (np.abs(r - b) < 25) & (np.abs(r - g) < 25) & (r < 110)


def _yellow(image: np.ndarray) -> np.ndarray:
    """Pixels of the sphere's yellow equator, a colour found nowhere else in the scene."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    return (r > 140) & (g > 100) & (b < 90) & (r - b > 90)


CONTROLS_BAR = 24
"""Height of meshcat's "Open Controls" bar at the top of its page [px]."""
MESH_COUNT = "(() => { let n = 0; viewer.scene.traverse(o => { n += o.isMesh ? 1 : 0; }); return n; })()"
"""The page's expression for the meshes it has drawn so far (meshcat's ``viewer``)."""


def _screenshot_live(browser: str, url: str, out: Path, meshes: int, timeout: float = 120.0
                     ) -> Path:
    """The live page at `url` rendered into the PNG `out` once it has `meshes` meshes and
    has held that many for a second (the scene is whole: a live page is screenshot when
    it is ready, as virtual time runs slow on a page that a stream keeps redrawing).

    Chromium is driven over its DevTools protocol (`tornado`'s websocket client)."""
    process = subprocess.Popen(
        [browser, "--headless", "--no-sandbox", "--disable-gpu-sandbox", "--use-gl=angle",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
         "--remote-debugging-port=0", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for line in process.stderr:
            if found := re.search(r"DevTools listening on ws://([\d.:]+)/", line):
                break
        else:
            raise AssertionError("Chromium printed no DevTools address")
        threading.Thread(target=process.stderr.read, daemon=True).start()  # keep it flowing
        targets = json.loads(urllib.request.urlopen(f"http://{found[1]}/json", timeout=30).read())
        page_socket = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")

        async def drive() -> bytes:
            socket = await tornado.websocket.websocket_connect(page_socket,
                                                               max_message_size=1 << 28)
            ids = iter(range(1, 1 << 30))

            async def call(method: str, **params: object) -> dict:
                number = next(ids)
                socket.write_message(json.dumps({"id": number, "method": method,
                                                 "params": params}))
                while True:
                    answer = json.loads(await socket.read_message())
                    if answer.get("id") == number:
                        return answer["result"]

            await call("Emulation.setDeviceMetricsOverride", width=SIZE[0], height=SIZE[1],
                       deviceScaleFactor=1, mobile=False)
            await call("Page.navigate", url=url)
            held, end = 0, time.monotonic() + timeout
            while held < 4:
                assert time.monotonic() < end, f"the live page never drew {meshes} meshes"
                await asyncio.sleep(0.25)
                result = await call("Runtime.evaluate", expression=MESH_COUNT,
                                    returnByValue=True)
                held = held + 1 if result["result"].get("value", 0) >= meshes else 0
            shot = await call("Page.captureScreenshot", format="png")
            socket.close()
            return base64.b64decode(shot["data"])

        out.write_bytes(asyncio.run(asyncio.wait_for(drive(), timeout + 30)))
    finally:
        process.kill()
        process.communicate()
    return out


@pytest.fixture(scope="module")
def browser() -> str:
    path = find_browser()
    if path is None:
        pytest.skip(NO_BROWSER)
    return path


@pytest.fixture(scope="module")
def shots(browser: str, tmp_path_factory: pytest.TempPathFactory) -> dict[str, np.ndarray]:
    """Screenshots of a replay of the hinged sphere turning 1 rad/s, at 0.2 s and 1.7 s."""
    system = cq.load_system("rotz_sphere")
    times = np.linspace(0.0, 2.0, 41)
    qs = np.tile(system.q0, (len(times), 1))
    qs[:, system.object_q[0]] = times
    points = np.array([contact_points(system, q) for q in qs])
    forces = np.zeros_like(points)
    forces[..., :] = 2.0 * system.up
    folder = tmp_path_factory.mktemp("browser")
    page = write_replay(system, qs, times, folder / "replay.html", forces=forces,
                        contact_points=points, planned_forces=0.8 * forces,
                        targets=times + 0.5, title="browser test")
    start = time.perf_counter()
    early = _pixels(screenshot(browser, page, folder / "early.png", 0.2))
    late = _pixels(screenshot(browser, page, folder / "late.png", 1.7))
    print(f"two screenshots in {time.perf_counter() - start:.1f} s")
    return {"early": early, "late": late}


def test_canvas_is_not_blank(shots: dict[str, np.ndarray]) -> None:
    for image in shots.values():
        assert image.shape[:2] == (SIZE[1], SIZE[0])
        assert image.std(axis=(0, 1)).mean() > 20


def test_hand_meshes_are_drawn(shots: dict[str, np.ndarray]) -> None:
    grey = _grey(shots["early"])
    assert grey.mean() > 0.05, f"only {grey.mean():.1%} grey pixels: no hand?"
    lower_half = grey[SIZE[1] // 2:]
    assert lower_half.mean() > 0.05  # the palm, below the ball in this view


def test_object_turns_between_times(shots: dict[str, np.ndarray]) -> None:
    h, w = SIZE[1], SIZE[0]
    centre = (slice(h // 4, 3 * h // 4), slice(w // 3, 2 * w // 3))
    border = (slice(0, h // 8), slice(0, w // 8))  # sky only
    change = np.abs(shots["early"] - shots["late"]).max(axis=-1)
    assert (change[centre] > 40).mean() > 0.02, "the ball's markings did not move"
    assert (change[border] > 40).mean() < 0.001


def test_make_figure_writes_a_screenshot_of_a_short_demo(browser: str, tmp_path: Path) -> None:
    out = tmp_path / "figure" / "replay.png"
    done = subprocess.run([sys.executable, str(MAKE_FIGURE), "--duration", "0.5", "--time", "0.4",
                           "--out", str(out)], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    image = _pixels(out)
    assert image.shape[:2] == (SIZE[1], SIZE[0])
    assert image.std(axis=(0, 1)).mean() > 20


def test_live_page_shows_the_hand_and_ball_while_a_run_streams(browser: str,
                                                               tmp_path: Path) -> None:
    """`cqdc run --live` waits for the page, which Chromium opens while the run streams:
    the hand fills a good part of it (not meshcat's default camera, grid and a tiny
    hand) and the ball's equator is drawn; Ctrl-C then ends the run."""
    run = start_cqdc("run", "rotz_sphere", "--live", "--realtime", "--no-keep-open",
                     "--duration", "30", "--out", str(tmp_path / "run"))
    try:
        lines = read_until(run, "waiting for a browser")
        url = next((line.split(": ", 1)[1].strip() for line in lines
                    if line.startswith("Meshcat live viewer")), None)
        assert url is not None, "".join(lines)
        meshes = cq.load_system("rotz_sphere").scene.visual_model.ngeoms
        image = _pixels(_screenshot_live(browser, url, tmp_path / "live.png", meshes))
        assert run.stdout.readline().startswith("a browser has it open: the run starts")
        assert run.poll() is None, "the run ended before the page was seen"
    finally:
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=60)
    assert run.returncode == 130, err[-2000:]
    assert "Traceback" not in out + err
    scene = image[CONTROLS_BAR:]  # below meshcat's dark "Open Controls" bar
    grey, yellow = _grey(scene), _yellow(scene)
    assert grey.mean() > 0.05, f"only {grey.mean():.1%} grey pixels: the hand is small or absent"
    assert yellow.mean() > 0.002, f"only {yellow.mean():.2%} yellow pixels: no ball equator"
    rows, columns = np.nonzero(grey)
    assert np.ptp(rows) > SIZE[1] / 3 and np.ptp(columns) > SIZE[0] / 4  # the hand is large

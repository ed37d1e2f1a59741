"""A replay in a real browser: headless Chromium renders the page (software GL).

The page is opened with ``?t=<s>`` (the replay's seek parameter) to take
screenshots at two animation times, with `scripts/make_figure.py`'s
`screenshot`. Checks: the canvas is not blank, the hand's meshes are drawn
(enough grey pixels, the background being a blue gradient), and the object's
markings move between the two times; and ``scripts/make_figure.py``, the
README's figure, writes its screenshot of a short demo. Everything is written
under pytest's tmp_path. Without Chromium on PATH the tests skip
(``scripts/install_chromium.sh`` installs one; ``.ci/run`` runs it).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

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
    image = shots["early"]
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    # The background is a blue gradient (b well above r); the hand is dark grey.
    grey = (np.abs(r - b) < 25) & (np.abs(r - g) < 25) & (r < 110)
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

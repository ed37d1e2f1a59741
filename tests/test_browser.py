"""A replay in a real browser: headless Chromium renders the page (software GL).

The page is opened with ``?t=<s>`` (the replay's seek parameter) to take
screenshots at two animation times. Checks: the canvas is not blank, the
hand's meshes are drawn (enough grey pixels, the background being a blue
gradient), and the object's markings move between the two times. Saves
``docs/replay.png``. Where no browser is found, ``scripts/install_chromium.sh``
is run (root with apt-get); if that fails the test is skipped.
"""

from __future__ import annotations

import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import crocoddyl_cqdc as cq
from crocoddyl_cqdc.viz import write_replay
from crocoddyl_cqdc.viz.scene import contact_points

REPO = Path(__file__).resolve().parents[1]
INSTALL = REPO / "scripts" / "install_chromium.sh"
SCREENSHOT = REPO / "docs" / "replay.png"
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
SIZE = (800, 600)


def _browser() -> str | None:
    for name in BROWSERS:
        if path := shutil.which(name):
            return path
    try:
        done = subprocess.run(["sh", str(INSTALL)], capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired):
        return None
    lines = done.stdout.strip().splitlines()
    return lines[-1] if done.returncode == 0 and lines and Path(lines[-1]).exists() else None


@pytest.fixture(scope="module")
def browser() -> str:
    path = _browser()
    if path is None:
        pytest.skip("no Chromium found and scripts/install_chromium.sh could not install one "
                    "(needs root and apt-get)")
    return path


def _screenshot(browser: str, page: Path, out: Path, t: float) -> np.ndarray:
    """Render `page` paused at time `t` [s]; the RGB pixels (H, W, 3)."""
    from PIL import Image

    command = [browser, "--headless", "--no-sandbox", "--disable-gpu-sandbox",
               "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
               "--hide-scrollbars", "--mute-audio", "--no-first-run",
               f"--window-size={SIZE[0]},{SIZE[1]}", "--virtual-time-budget=6000",
               f"--screenshot={out}", f"{page.as_uri()}?t={t}"]
    subprocess.run(command, capture_output=True, timeout=60, check=True)
    return np.asarray(Image.open(out).convert("RGB"), dtype=float)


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
    early = _screenshot(browser, page, folder / "early.png", 0.2)
    late = _screenshot(browser, page, folder / "late.png", 1.7)
    print(f"two screenshots in {time.perf_counter() - start:.1f} s")
    SCREENSHOT.parent.mkdir(exist_ok=True)
    shutil.copyfile(folder / "late.png", SCREENSHOT)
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

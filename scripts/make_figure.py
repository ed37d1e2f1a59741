"""The README's figure: a short demo run, its replay rendered by headless Chromium.

    python scripts/make_figure.py [--duration 2] [--time 1] [--out docs/replay.png]

runs ``cqdc demo`` (rotz_sphere, the contact controller on PyBullet) into a
temporary folder, opens its ``replay.html?t=TIME`` (the replay's seek
parameter: paused at TIME seconds) in headless Chromium with software GL and
writes the screenshot to ``--out``. Needs Chromium on PATH
(``scripts/install_chromium.sh`` installs Debian's). tests/test_browser.py
takes its screenshots with `screenshot`.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
SIZE = (800, 600)
"""Width and height of the screenshots [px]."""
FIGURE = Path(__file__).resolve().parents[1] / "docs" / "replay.png"
NO_BROWSER = "no Chromium on PATH: run scripts/install_chromium.sh"


def find_browser() -> str | None:
    """The path of the first Chromium-like browser on PATH, or None."""
    for name in BROWSERS:
        if path := shutil.which(name):
            return path
    return None


def screenshot(browser: str, page: Path, out: Path, t: float) -> Path:
    """Render the replay `page` paused at time `t` [s] into the PNG `out` (`SIZE`)."""
    command = [browser, "--headless", "--no-sandbox", "--disable-gpu-sandbox",
               "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
               "--hide-scrollbars", "--mute-audio", "--no-first-run",
               f"--window-size={SIZE[0]},{SIZE[1]}", "--virtual-time-budget=6000",
               f"--screenshot={out}", f"{page.resolve().as_uri()}?t={t}"]
    subprocess.run(command, capture_output=True, timeout=60, check=True)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds (default 2)")
    parser.add_argument("--time", type=float, default=1.0,
                        help="the replay's time shown [s] (default 1)")
    parser.add_argument("--out", type=Path, default=FIGURE, help=f"the PNG (default {FIGURE})")
    args = parser.parse_args(argv)
    if not 0.0 <= args.time <= args.duration:
        parser.error(f"--time {args.time} is outside the run (0 to {args.duration} s)")
    browser = find_browser()
    if browser is None:
        print(f"make_figure.py: {NO_BROWSER}", file=sys.stderr)
        return 1
    from crocoddyl_cqdc.cli.command import main as cqdc

    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "demo"
        status = cqdc(["demo", "--duration", str(args.duration), "--out", str(run)])
        if status != 0:
            print(f"make_figure.py: the demo failed (exit status {status})", file=sys.stderr)
            return status
        shot = screenshot(browser, run / "replay.html", Path(tmp) / "replay.png", args.time)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

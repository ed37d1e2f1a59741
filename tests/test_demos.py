"""Each demo runs, for a short duration, as a user would start it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

DEMOS = Path(__file__).resolve().parent.parent / "demos"


@pytest.mark.parametrize("demo, extra", [
    ("sphere.py", ["--duration", "0.5"]),
    ("cuboid.py", ["--duration", "0.3"]),
    ("valve.py", ["--duration", "0.3"]),
    ("free_sphere.py", ["--duration", "0.3"]),
    ("hex_prism.py", ["--seeds", "1", "--duration", "0.3"]),
    ("egg.py", ["--seeds", "1", "--duration", "0.3"]),
])
def test_demo_runs(demo: str, extra: list[str], tmp_path: Path) -> None:
    out = [] if demo == "sphere.py" else ["--out", str(tmp_path / "out")]
    result = subprocess.run([sys.executable, str(DEMOS / demo), *extra, *out], capture_output=True,
                            text=True, timeout=300, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    assert result.stdout.strip()

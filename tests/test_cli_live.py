"""`cqdc run` as a person stops and watches it: Ctrl-C keeps the run and prints one line,
SIGTERM leaves no Meshcat server behind, the live viewer's options, the replay a run
writes and the one `cqdc view` writes for a run folder without it.

The signals go to real ``python -m crocoddyl_cqdc.cli`` subprocesses, whose SIGINT
is reset to its default first (a process started in the background may inherit it
ignored, and Python then has no KeyboardInterrupt).
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
import webbrowser
from pathlib import Path

import numpy as np
import pytest
from test_replay import meshcat_children

from crocoddyl_cqdc.cli.command import main
from crocoddyl_cqdc.cli.run import EXIT_INTERRUPTED, Pace
from crocoddyl_cqdc.recording import SeriesWriter


def start_cqdc(*args: str) -> subprocess.Popen:
    """``cqdc ARGS`` in a subprocess, its output in text pipes, SIGINT at its default."""
    # -P: the source tree (the cwd of pytest) must not shadow the installed package.
    return subprocess.Popen([sys.executable, "-P", "-m", "crocoddyl_cqdc.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def read_until(process: subprocess.Popen, prefix: str) -> list[str]:
    """The lines ``process`` prints up to the first that starts with `prefix` (included)."""
    lines = []
    for line in process.stdout:
        lines.append(line)
        if line.startswith(prefix):
            return lines
    raise AssertionError(f"no line starting {prefix!r} in:\n{''.join(lines)}"
                         f"{process.stderr.read()[-2000:]}")


def _until(condition, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.1)


def _waiting_for_a_browser(process: subprocess.Popen) -> list[int]:
    """Read the live run's output until it waits for a browser; its meshcat server's pids."""
    lines = read_until(process, "waiting for a browser")
    assert any(line.startswith("Meshcat live viewer of rotz_sphere: http://") for line in lines), \
        "".join(lines)
    servers = meshcat_children(process.pid)
    assert servers, "the live run has no meshcat server"
    return servers


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.Popen, str]:
    """A 30 s run given Ctrl-C once its series file holds a second of rows."""
    out = tmp_path_factory.mktemp("interrupted") / "run"
    series = out / SeriesWriter.SERIES_FILE
    process = start_cqdc("run", "rotz_sphere", "--duration", "30", "--out", str(out))
    try:
        _until(lambda: series.is_file() and series.stat().st_size > 4096 or
               process.poll() is not None, 120, "the run's first second of rows")
        assert process.poll() is None, process.communicate()[1][-2000:]
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    return out, process, stdout + stderr


def test_ctrl_c_keeps_whole_rows_and_their_metrics(
        interrupted: tuple[Path, subprocess.Popen, str]) -> None:
    out, process, output = interrupted
    assert process.returncode == EXIT_INTERRUPTED == 130, output[-2000:]
    assert "Traceback" not in output
    lines = [line for line in output.splitlines() if line.startswith("cqdc:")]
    assert len(lines) == 1 and lines[0].startswith("cqdc: interrupted at t = ")
    assert f"wrote {out}/" in lines[0]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "interrupted"
    series = np.load(out / SeriesWriter.SERIES_FILE)
    assert 1.0 <= metrics["simulated_s"] < 30.0
    assert series["t"][-1] == pytest.approx(metrics["simulated_s"], abs=1e-9)
    assert f"{metrics['simulated_s']:.2f} s" in lines[0]
    assert not (out / "replay.html").exists()  # Ctrl-C means stop: `cqdc view` writes it


def test_view_writes_the_replay_of_a_run_folder_without_one(
        interrupted: tuple[Path, subprocess.Popen, str], monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    out = interrupted[0]
    opened: list[str] = []
    monkeypatch.setattr(webbrowser, "open", lambda url: opened.append(url) or True)
    assert main(["view", str(out), "--at", "1.5"]) == 0
    assert (out / "replay.html").is_file()
    assert opened == [(out / "replay.html").resolve().as_uri() + "?t=1.5"]
    assert "writing the replay" in capsys.readouterr().out


def test_ctrl_c_while_waiting_for_a_browser_is_one_line(tmp_path: Path) -> None:
    process = start_cqdc("run", "rotz_sphere", "--live", "--out", str(tmp_path / "run"))
    try:
        servers = _waiting_for_a_browser(process)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == EXIT_INTERRUPTED, stderr[-2000:]
    assert "Traceback" not in stdout + stderr
    assert stderr.strip().splitlines() == ["cqdc: interrupted"]
    assert not meshcat_children(process.pid) and not any(Path(f"/proc/{pid}").exists()
                                                         for pid in servers)


def test_sigterm_leaves_no_meshcat_server(tmp_path: Path) -> None:
    """The server runs in a session of its own: only the run's handler can stop it."""
    process = start_cqdc("run", "rotz_sphere", "--live", "--out", str(tmp_path / "run"))
    try:
        servers = _waiting_for_a_browser(process)
        process.send_signal(signal.SIGTERM)
        process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == -signal.SIGTERM  # ended by the signal, as without the handler
    _until(lambda: not any(Path(f"/proc/{pid}").exists() for pid in servers), 10,
           f"the meshcat server {servers} to end")


def test_run_writes_the_replay(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["run", "rotz_sphere", "--duration", "0.3", "--out", str(out)]) == 0
    assert (out / "replay.html").is_file()
    assert f"wrote {out / 'replay.html'}" in capsys.readouterr().out


@pytest.mark.parametrize("arguments, message", [
    (["--wait", "3"], "--wait is an option of the live viewer"),
    (["--no-keep-open"], "--keep-open/--no-keep-open is an option of the live viewer"),
    (["--live", "--meshcat-url", "tcp://127.0.0.1:6000", "--wait", "3"],
     "--wait SECONDS needs the viewer's own server"),
])
def test_live_options_are_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                  arguments: list[str], message: str) -> None:
    assert main(["run", "rotz_sphere", *arguments, "--out", str(tmp_path / "run")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


def test_pace_runs_no_faster_than_the_wall_clock() -> None:
    pace, start = Pace(), time.perf_counter()
    for k in range(1, 31):
        pace(0.01 * k)
    assert time.perf_counter() - start >= 0.29
    time.sleep(0.2)  # a slow stretch: not made up for afterwards
    late = time.perf_counter()
    pace(0.31)
    pace(0.36)
    assert 0.045 <= time.perf_counter() - late < 0.15


def test_live_viewer_stays_open_after_the_run_until_ctrl_c(tmp_path: Path) -> None:
    """The default with --live: the run, its views, then the viewer open; Ctrl-C closes it
    and the exit status is the run's."""
    process = start_cqdc("demo", "--live", "--wait", "0", "--duration", "0.3",
                     "--out", str(tmp_path / "demo"))
    try:
        lines = read_until(process, "the live viewer stays open at http://")
        assert lines[-1].endswith("Ctrl-C closes it\n"), "".join(lines)
        assert any(line.startswith("wrote ") and "replay.html" in line for line in lines)
        servers = meshcat_children(process.pid)
        assert servers and process.poll() is None
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 0, stderr[-2000:]
    assert stdout.strip() == "closed the live viewer" and "Traceback" not in stderr
    _until(lambda: not any(Path(f"/proc/{pid}").exists() for pid in servers), 10,
           f"the meshcat server {servers} to end")

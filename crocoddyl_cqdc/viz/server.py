"""Meshcat servers this process starts, stopped however the process ends.

`Server()` starts meshcat's zmq server as a subprocess (in a session of its
own, as meshcat starts it, so a terminal's Ctrl-C does not reach it) and a
`meshcat.Visualizer` connected to it; `stop()` kills the server's process
group. Every server still running is also killed at the interpreter's exit
(atexit: a normal end, an exception, Ctrl-C's KeyboardInterrupt) and on
SIGTERM or SIGHUP, whose handler kills them and then lets the signal end the
process as it would have. Otherwise a killed run leaves its server holding
the ports (7000 and 6000), and the next one moves to 7001.

`wait_for_browser` returns once a browser has the page open: the server
prints ``opened:`` on its stderr when a page's websocket connects and
``closed:`` when it goes, lines that a thread reads (which also keeps the
pipe from filling up).
"""

from __future__ import annotations

import atexit
import io
import os
import signal
import subprocess
import threading
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stdout
from types import FrameType
from typing import Any

import meshcat

STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""Signals on which the servers are killed before the process ends."""

_running: set[subprocess.Popen] = set()
_owner = os.getpid()  # a forked child does not kill its parent's servers
_previous: dict[int, Any] = {}
_watching = False


class Server:
    """A meshcat server subprocess and a `meshcat.Visualizer` (`vis`) connected to it."""

    def __init__(self) -> None:
        with quiet():
            self.vis = meshcat.Visualizer()
        self.process: subprocess.Popen = self.vis.window.server_proc
        self._browsers = 0
        self._changed = threading.Condition()
        _watch_signals()
        _running.add(self.process)
        threading.Thread(target=self._read_stderr, name="meshcat-server-stderr",
                         daemon=True).start()

    def _read_stderr(self) -> None:
        stream = self.process.stderr
        for line in iter(stream.readline, b""):
            step = 1 if line.startswith(b"opened:") else -1 if line.startswith(b"closed:") else 0
            if step:
                with self._changed:
                    self._browsers += step
                    self._changed.notify_all()
        stream.close()

    @property
    def browsers(self) -> int:
        """Pages connected now."""
        return self._browsers

    def wait_for_browser(self, timeout: float | None = None) -> bool:
        """Block until a page is connected or `timeout` seconds passed (None: no limit);
        return whether one is."""
        with self._changed:
            return self._changed.wait_for(lambda: self._browsers > 0, timeout)

    def stop(self) -> None:
        """Kill the server (idempotent)."""
        _kill(self.process)
        _running.discard(self.process)
        self.vis.window.zmq_socket.close(linger=0)


@contextmanager
def quiet() -> Iterator[None]:
    """Silence meshcat's prints of the server URL."""
    with redirect_stdout(io.StringIO()):
        yield


def _kill(process: subprocess.Popen) -> None:
    if process.poll() is None:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:  # ended meanwhile
            pass
    process.wait()
    if process.stdout is not None:
        process.stdout.close()


def _stop_all() -> None:
    if os.getpid() != _owner:
        return
    for process in list(_running):
        _kill(process)
        _running.discard(process)


def _on_signal(signum: int, frame: FrameType | None) -> None:
    """Kill the servers, then do what the signal did before."""
    _stop_all()
    previous = _previous[signum]
    if callable(previous):
        previous(signum, frame)
        return
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _watch_signals() -> None:
    """Register `_stop_all` at exit and `_on_signal` for `STOP_SIGNALS`, once (signal
    handlers from the main thread only, as Python allows)."""
    global _watching
    if _watching or threading.current_thread() is not threading.main_thread():
        return
    _watching = True
    atexit.register(_stop_all)
    for signum in STOP_SIGNALS:
        current = signal.getsignal(signum)
        if current is signal.SIG_IGN or current is None:  # ignored, or not set from Python
            continue
        _previous[signum] = current
        signal.signal(signum, _on_signal)

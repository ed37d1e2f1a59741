"""`cqdc view`: open a run's replay.html in the browser, or serve its folder over HTTP.

A run folder without a replay.html (a `cqdc run` interrupted, or one from
before runs wrote their views) gets it written first from the run's files
(`write_views`). ``--at SECONDS`` opens the replay paused there: the page's
``?t=SECONDS``.
"""

from __future__ import annotations

import argparse
import functools
import http.server
import webbrowser
from pathlib import Path

from ..errors import UsageError


def replay_page(run_dir: Path) -> Path:
    """``run_dir/replay.html``, written from the run's files first if it is missing."""
    page = run_dir / "replay.html"
    if page.is_file():
        return page
    if not (run_dir / "metrics.json").is_file():
        raise UsageError(f"no replay.html in {run_dir}, and no run there to make one from "
                         "(no metrics.json: cqdc run or cqdc demo write both)")
    from ..experiments.run import write_views

    print(f"writing the replay of the run in {run_dir}", flush=True)
    if page not in write_views(run_dir):
        raise UsageError(f"the run in {run_dir} has fewer than two samples: nothing to replay")
    return page


def cmd_view(args: argparse.Namespace) -> int:
    """Open (or, with --serve, serve) ``RUN_DIR/replay.html``, at ``--at`` seconds if given."""
    page = replay_page(args.run_dir)
    query = "" if args.at is None else f"?t={args.at:g}"
    if args.serve:
        handler = functools.partial(http.server.SimpleHTTPRequestHandler,
                                    directory=str(args.run_dir))
        try:
            server = http.server.ThreadingHTTPServer(("127.0.0.1", args.port), handler)
        except OSError as error:
            raise UsageError(f"cannot serve on port {args.port}: "
                             f"{error.strerror or error}") from None
        with server:
            print(f"serving http://127.0.0.1:{server.server_address[1]}/replay.html{query} "
                  "(Ctrl-C stops)", flush=True)
            try:
                server.serve_forever()
            except KeyboardInterrupt:
                pass
        return 0
    url = page.resolve().as_uri() + query
    opened = webbrowser.open(url)
    print(f"{'opened' if opened else 'open this in a browser:'} {url}")
    return 0

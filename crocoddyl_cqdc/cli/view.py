"""`cqdc view`: open a run's replay.html in the browser, or serve its folder over HTTP."""

from __future__ import annotations

import argparse
import functools
import http.server
import webbrowser

from ..errors import UsageError


def cmd_view(args: argparse.Namespace) -> int:
    """Open (or, with --serve, serve) ``RUN_DIR/replay.html``."""
    page = args.run_dir / "replay.html"
    if not page.is_file():
        raise UsageError(f"no replay.html in {args.run_dir} (run `cqdc demo` or `cqdc run` first)")
    if args.serve:
        handler = functools.partial(http.server.SimpleHTTPRequestHandler,
                                    directory=str(args.run_dir))
        try:
            server = http.server.ThreadingHTTPServer(("127.0.0.1", args.port), handler)
        except OSError as error:
            raise UsageError(f"cannot serve on port {args.port}: "
                             f"{error.strerror or error}") from None
        with server:
            print(f"serving http://127.0.0.1:{server.server_address[1]}/replay.html (Ctrl-C stops)")
            try:
                server.serve_forever()
            except KeyboardInterrupt:
                pass
        return 0
    url = page.resolve().as_uri()
    opened = webbrowser.open(url)
    print(f"{'opened' if opened else 'open this in a browser:'} {url}")
    return 0

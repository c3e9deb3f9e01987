"""Serve one output folder on 127.0.0.1 (the loopback only), read-only, until stopped."""

from __future__ import annotations

import functools
import threading
import time
from pathlib import Path
from typing import Callable

from regiongrasp_cli.errors import InputError


def make_server(folder: str | Path, port: int = 0):
    """A threading HTTP server for `folder` on 127.0.0.1:port (0 = any free port).

    Serves files under the folder only (the standard handler refuses paths outside it),
    answers GET and HEAD, and logs nothing."""
    from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer

    class Quiet(SimpleHTTPRequestHandler):
        def log_message(self, format, *args) -> None:  # noqa: A002 - the base class's name
            pass

    if not 0 <= port <= 65535:
        raise InputError(f"--port must be 0..65535, got {port}")
    handler = functools.partial(Quiet, directory=str(Path(folder).resolve()))
    try:
        server = ThreadingHTTPServer(("127.0.0.1", port), handler)
    except OSError as exc:
        raise InputError(f"cannot serve on 127.0.0.1:{port}: {exc.strerror or exc}") from None
    server.daemon_threads = True
    return server


def serve_folder(folder: str | Path, port: int = 0, seconds: float | None = None,
                 on_ready: Callable[[str], None] | None = None) -> None:
    """Serve `folder` until Ctrl-C (KeyboardInterrupt, re-raised) or for `seconds`.

    on_ready gets the page's URL once the socket listens."""
    if seconds is not None and seconds <= 0:
        raise InputError(f"--serve-seconds must be positive, got {seconds}")
    server = make_server(folder, port)
    host, bound = server.server_address[:2]
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True)
    thread.start()
    try:
        if on_ready is not None:
            on_ready(f"http://{host}:{bound}/viewer.html")
        deadline = None if seconds is None else time.monotonic() + seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)

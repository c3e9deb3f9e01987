"""Serve one output folder on 127.0.0.1 (the loopback only), read-only, until stopped.

Only regular files inside the folder are served, after resolving symlinks (a link that points
outside the folder is refused), never a directory listing; `/` is the viewer. Requests whose
Host header is not this server's loopback address are refused (a page elsewhere cannot reach
it through a DNS name that points at 127.0.0.1).
"""

from __future__ import annotations

import math
import mimetypes
import threading
import time
from pathlib import Path
from typing import Callable
from urllib.parse import unquote, urlsplit

from regiongrasp_cli.errors import InputError

INDEX = "viewer.html"
MAX_PORT = 65535


def _handler_for(root: Path):
    from http import HTTPStatus
    from http.server import BaseHTTPRequestHandler

    class FolderHandler(BaseHTTPRequestHandler):
        def log_message(self, format, *args) -> None:  # noqa: A002 - the base class's name
            pass

        def _allowed_hosts(self) -> set[str]:
            port = self.server.server_address[1]
            return {f"127.0.0.1:{port}", f"localhost:{port}"}

        def _target(self) -> Path | None:
            relative = unquote(urlsplit(self.path).path).lstrip("/") or INDEX
            try:
                target = (root / relative).resolve(strict=True)
            except (OSError, RuntimeError):
                return None
            if not target.is_relative_to(root) or not target.is_file():
                return None
            return target

        def _answer(self, with_body: bool) -> None:
            if self.headers.get("Host", "") not in self._allowed_hosts():
                self.send_error(HTTPStatus.FORBIDDEN, "unexpected Host header")
                return
            target = self._target()
            if target is None:
                self.send_error(HTTPStatus.NOT_FOUND)
                return
            body = target.read_bytes()
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", mimetypes.guess_type(target.name)[0] or "application/octet-stream")
            self.send_header("Content-Length", str(len(body)))
            self.send_header("X-Content-Type-Options", "nosniff")
            self.end_headers()
            if with_body:
                self.wfile.write(body)

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            self._answer(with_body=True)

        def do_HEAD(self) -> None:  # noqa: N802
            self._answer(with_body=False)

    return FolderHandler


def check_serve_options(port: int = 0, seconds: float | None = None) -> None:
    """InputError unless port is 0..MAX_PORT and seconds (when given) a positive finite number:
    `view --serve` checks them before it writes the page."""
    if not 0 <= port <= MAX_PORT:
        raise InputError(f"--port must be 0..{MAX_PORT}, got {port}")
    if seconds is not None and not (math.isfinite(seconds) and seconds > 0):
        raise InputError(f"--serve-seconds must be a positive number, got {seconds}")


def make_server(folder: str | Path, port: int = 0):
    """A threading HTTP server for `folder` on 127.0.0.1:port (0 = any free port); GET and HEAD."""
    from http.server import ThreadingHTTPServer

    check_serve_options(port)
    try:
        server = ThreadingHTTPServer(("127.0.0.1", port), _handler_for(Path(folder).resolve()))
    except OSError as exc:
        raise InputError(f"cannot serve on 127.0.0.1:{port}: {exc.strerror or exc}") from None
    server.daemon_threads = True
    return server


def serve_folder(folder: str | Path, port: int = 0, seconds: float | None = None,
                 on_ready: Callable[[str], None] | None = None) -> None:
    """Serve `folder` until Ctrl-C (KeyboardInterrupt, re-raised) or for `seconds`.

    on_ready gets the page's URL once the socket listens."""
    check_serve_options(port, seconds)
    server = make_server(folder, port)
    host, bound = server.server_address[:2]
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.2}, daemon=True)
    thread.start()
    try:
        if on_ready is not None:
            on_ready(f"http://{host}:{bound}/{INDEX}")
        deadline = None if seconds is None else time.monotonic() + seconds
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=5)

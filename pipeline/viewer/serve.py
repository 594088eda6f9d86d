"""``headforge view --serve``: the viewer folder over HTTP on 127.0.0.1, for a moment's look.

GET serves the folder (so ``#fap=other.fap`` can fetch any stream put beside the page);
POST /script turns a script's text into .fap text in the model's own timing (the page
posts dropped scripts here; from file:// it cannot).
"""

from __future__ import annotations

import functools
import http.server
import threading
from pathlib import Path
from typing import Callable

__all__ = ["ViewerServer", "MAX_SCRIPT_BYTES"]

MAX_SCRIPT_BYTES = 1 << 20       # a script is a few lines; anything bigger is not one


class _Handler(http.server.SimpleHTTPRequestHandler):
    script_to_fap: Callable[[str], str] | None = None

    def do_POST(self) -> None:  # noqa: N802 (http.server's naming)
        n = int(self.headers.get("Content-Length") or 0)
        if self.path.split("?")[0] != "/script" or self.script_to_fap is None:
            self.send_error(404, "only POST /script")
            return
        if n > MAX_SCRIPT_BYTES:
            self.send_error(413, "script too large")
            return
        text = self.rfile.read(n).decode("utf-8", errors="replace")
        try:
            body, code = self.script_to_fap(text).encode(), 200
        except Exception as e:       # every bad script is the page's message, not a crash
            body, code = str(e).encode(), 400
        self.send_response(code)
        self.send_header("Content-Type", "text/plain; charset=utf-8")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, format, *args) -> None:  # noqa: A002 (http.server's signature)
        pass                         # a viewer's requests are no news on the terminal


class ViewerServer:
    """The folder ``root`` on http://127.0.0.1:``port``/ (0: any free port), in a thread."""

    def __init__(self, root: Path, *, port: int = 0, script_to_fap: Callable[[str], str] | None = None):
        handler = type("ViewerHandler", (_Handler,), {"script_to_fap": staticmethod(script_to_fap)
                                                       if script_to_fap else None})
        self._server = http.server.ThreadingHTTPServer(
            ("127.0.0.1", port), functools.partial(handler, directory=str(root)))
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self._server.server_port}/index.html"

    def __enter__(self) -> "ViewerServer":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._server.shutdown()
        self._server.server_close()

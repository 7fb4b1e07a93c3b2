"""The built-in web view's HTTP server: ``index.html`` and ``view.js`` (shipped in
``web/``, no build step, no CDN) and ``config.json`` (which WebSocket to draw).

The page speaks the Foxglove WebSocket protocol itself and decodes the CDR of the topics
it draws (``/world/robots``, ``/world/pucks``, ``/world/markers``, ``/trial/summary``):
it shows what Foxglove would, from the same server.  Served from the simulator's process
(``ei-forage launch --view``) or on its own (``ei-forage view --connect ws://...``).
"""

from __future__ import annotations

import json
import socket
import socketserver
import threading
from functools import partial
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from ei_coordination.config import ConfigError
from ei_msgs_py import palette

from ei_sim.live.address import url_host

__all__ = ["ViewServer", "page_files"]

_TYPES = {"index.html": "text/html; charset=utf-8", "view.js": "text/javascript; charset=utf-8"}


def page_files() -> dict[str, bytes]:
    """The shipped page: file name -> bytes (package data of ``ei_sim.live``)."""
    web = resources.files("ei_sim.live") / "web"
    return {name: (web / name).read_bytes() for name in _TYPES}


class _Handler(BaseHTTPRequestHandler):
    def __init__(self, *args, files: dict[str, bytes], config: bytes, **kwargs):
        self.files, self.config = files, config
        super().__init__(*args, **kwargs)

    def do_GET(self) -> None:  # noqa: N802 - the stdlib's name
        path = self.path.split("?", 1)[0].lstrip("/") or "index.html"
        if path == "config.json":
            body, kind = self.config, "application/json"
        elif path in self.files:
            body, kind = self.files[path], _TYPES[path]
        else:
            self.send_error(404)
            return
        self.send_response(200)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def log_message(self, *args) -> None:  # quiet: the run's stderr is for the run
        pass


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def server_bind(self) -> None:  # the stdlib's looks the host name up (slow offline)
        socketserver.TCPServer.server_bind(self)
        self.server_name, self.server_port = str(self.server_address[0]), self.server_address[1]


class _Server6(_Server):
    address_family = socket.AF_INET6


class ViewServer:
    """Serves the page on ``host:port`` (0: a free port) in a daemon thread; the page
    connects to ``ws_url``.  ConfigError when it cannot listen."""

    def __init__(self, host: str, port: int, ws_url: str, *, flag: str = "--view"):
        config = json.dumps({"ws": ws_url, "palette": palette.as_json()}).encode()
        handler = partial(_Handler, files=page_files(), config=config)
        try:
            self.httpd = (_Server6 if ":" in host else _Server)((host, port), handler)
        except OSError as e:
            raise ConfigError(f"{flag}: cannot listen on {url_host(host)}:{port}: "
                              f"{e.strerror or e}") from None
        self.host = host
        self.port = int(self.httpd.server_address[1])
        self.ws_url = ws_url
        self._thread = threading.Thread(target=self.httpd.serve_forever, name="ei-view",
                                        kwargs={"poll_interval": 0.2}, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{url_host(host)}:{self.port}/"

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()

    def __enter__(self) -> "ViewServer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

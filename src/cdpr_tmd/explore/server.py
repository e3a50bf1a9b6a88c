"""The explorer's web server: Python's ``http.server.ThreadingHTTPServer`` serving one
page and its script from the package (no CDN, no file of the user's read or written)
and a small JSON API over :class:`~cdpr_tmd.explore.session.Explorer`
(``docs/explorer.md``).

Endpoints (every other path or method is 404 / 405):

- ``GET /``, ``GET /app.js``, ``GET /app.css``: the page, from ``explore/static``;
- ``GET /api/init``: the controls (key, label, unit, choices) and their starting values;
- ``POST /api/evaluate``: ``{"values": {key: text}}`` -> :meth:`Explorer.evaluate`;
- ``POST /api/map``: ``{"kind": "settling" | "workspace", "values": ...}`` -> ``{"job": id}``;
- ``POST /api/optimize``: ``{"values": ...}`` -> ``{"job": id}`` ("optimise from here");
- ``GET /api/job/<id>``: a map's or the optimisation's progress and, once done, its
  result;
- ``POST /api/export``: the case as TOML, sent as a download (``case.toml``); nothing is
  written on the server.
"""

from __future__ import annotations

import errno
import ipaddress
import json
import socket
import sys
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources

from cdpr_tmd._util import nan_to_none
from cdpr_tmd.errors import CdprTmdError, ConfigError
from cdpr_tmd.explore.session import CONTROLS, VISIBLE_WHEN, Explorer

#: The files the page is made of (name -> content type); nothing else is served.
STATIC = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "app.css": "text/css; charset=utf-8",
}
#: The largest request body read, bytes.
MAX_BODY = 64 * 1024


def is_loopback(host: str) -> bool:
    """True if ``host`` (a name or an address) is this machine only."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _static(name: str) -> bytes:
    return resources.files("cdpr_tmd.explore").joinpath("static", name).read_bytes()


class Handler(BaseHTTPRequestHandler):
    """One request; ``server.explorer`` is the :class:`Explorer`."""

    server_version = "cdpr-tmd-explore"
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args) -> None:  # noqa: A002 - the base class's name
        if getattr(self.server, "verbose", False):
            super().log_message(format, *args)

    # -- replies -------------------------------------------------------------------
    def _send(self, status: int, body: bytes, ctype: str, extra: dict | None = None) -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header(
            "Content-Security-Policy",
            "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'",
        )
        for k, v in (extra or {}).items():
            self.send_header(k, v)
        self.end_headers()
        self.wfile.write(body)

    def _json(self, obj: dict, status: int = 200) -> None:
        body = json.dumps(nan_to_none(obj), allow_nan=False).encode()
        self._send(status, body, "application/json")

    def _error(self, status: int, message: str) -> None:
        self._json({"ok": False, "error": message, "errors": {}}, status)

    def _host_ok(self) -> bool:
        """Refuse a Host header naming another machine while bound to loopback (a page
        elsewhere reaching this server through DNS rebinding)."""
        if not self.server.loopback:
            return True
        host = (self.headers.get("Host") or "").rsplit(":", 1)[0].strip("[]")
        return host in ("127.0.0.1", "localhost", "::1", self.server.host)

    def _body(self) -> dict | None:
        try:
            n = int(self.headers.get("Content-Length") or 0)
        except ValueError:
            n = -1
        if not 0 <= n <= MAX_BODY:
            self._error(413, f"the request body must be at most {MAX_BODY} bytes")
            return None
        try:
            obj = json.loads(self.rfile.read(n) or b"{}")
        except (ValueError, UnicodeDecodeError):
            self._error(400, "the request body must be one JSON object")
            return None
        if not isinstance(obj, dict):
            self._error(400, "the request body must be one JSON object")
            return None
        values = obj.get("values", {})
        if not isinstance(values, dict) or not all(
            isinstance(v, str | int | float) and not isinstance(v, bool) for v in values.values()
        ):
            self._error(400, "values must be an object of key -> text")
            return None
        return obj

    # -- methods --------------------------------------------------------------------
    def do_GET(self) -> None:  # noqa: N802 - http.server's name
        if not self._host_ok():
            return self._error(403, "unexpected Host header")
        path = self.path.split("?", 1)[0]
        name = "index.html" if path == "/" else path.lstrip("/")
        if name in STATIC:
            return self._send(200, _static(name), STATIC[name])
        ex: Explorer = self.server.explorer
        if path == "/api/init":
            controls = [
                {
                    "key": k,
                    "label": label,
                    "unit": unit,
                    "kind": kind,
                    "visible_when": VISIBLE_WHEN.get(k),
                }
                for k, (label, unit, kind) in CONTROLS.items()
            ]
            return self._json(
                {
                    "controls": controls,
                    "values": ex.initial_values(),
                    "choices": ex.choices(),
                    "base_command": ex.command({}),
                }
            )
        if path.startswith("/api/job/"):
            try:
                job = ex.job(int(path[len("/api/job/") :]))
            except (ValueError, ConfigError) as exc:
                return self._error(404, str(exc))
            return self._json(job.state())
        self._error(404, f"no such page: {path}")

    def do_POST(self) -> None:  # noqa: N802
        if not self._host_ok():
            return self._error(403, "unexpected Host header")
        obj = self._body()
        if obj is None:
            return None
        ex: Explorer = self.server.explorer
        values = {k: str(v) for k, v in obj.get("values", {}).items()}
        try:
            if self.path == "/api/evaluate":
                return self._json(ex.evaluate(values))
            if self.path == "/api/map":
                return self._json({"ok": True, "job": ex.start_map(str(obj.get("kind")), values)})
            if self.path == "/api/optimize":
                return self._json({"ok": True, "job": ex.start_optimize(values)})
            if self.path == "/api/export":
                text = ex.toml(values).encode()
                return self._send(
                    200,
                    text,
                    "application/toml; charset=utf-8",
                    {"Content-Disposition": 'attachment; filename="case.toml"'},
                )
        except CdprTmdError as exc:
            return self._error(400, str(exc))
        self._error(404, f"no such endpoint: {self.path}")

    def do_PUT(self) -> None:  # noqa: N802
        self._error(405, "only GET and POST")

    do_DELETE = do_PATCH = do_PUT  # noqa: N815


class ExplorerServer(ThreadingHTTPServer):
    """The HTTP server holding the :class:`Explorer` (``.explorer``)."""

    daemon_threads = True

    def __init__(self, explorer: Explorer, host: str, port: int, verbose: bool = False):
        self.explorer = explorer
        self.host = host
        self.loopback = is_loopback(host)
        self.verbose = verbose
        if ":" in host:
            self.address_family = socket.AF_INET6
        super().__init__((host, port), Handler)

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        return f"http://{'[' + host + ']' if ':' in host else host}:{port}/"


def make_server(explorer: Explorer, host: str = "127.0.0.1", port: int = 8765) -> ExplorerServer:
    """Bind the explorer's server (not yet serving).

    Parameters
    ----------
    explorer : Explorer
    host : str
        Address to bind (default loopback only); a non-loopback one is said on stderr.
    port : int
        TCP port, 0 to 65535 (0: any free port).

    Raises
    ------
    ConfigError
        ``--port`` out of range or taken, or ``--host`` not an address of this machine,
        each naming the option.
    """
    if not isinstance(port, int) or not 0 <= port <= 65535:
        raise ConfigError("--port", f"must be an integer in [0, 65535], got {port!r}")
    if not is_loopback(host):
        print(
            f"cdpr-tmd: warning: --host {host} is not loopback: anyone who can reach this "
            "machine on that address can use the explorer (it runs simulations on request)",
            file=sys.stderr,
        )
    try:
        return ExplorerServer(explorer, host, port)
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise ConfigError(
                "--port", f"port {port} on {host} is taken; choose another with --port N"
            ) from None
        raise ConfigError(
            "--host", f"cannot listen on {host}:{port}: {exc.strerror or exc}"
        ) from None

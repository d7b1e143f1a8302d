"""The Bokeh server of ``serve``, behind the gate: every request needs the token (else 403), files come only from
under the served folder, and Bokeh's own scripts come from the installed package (no CDN).

:func:`make_server` builds it on a bound socket; the caller starts the IO loop. A request whose query holds the
token gets the cookie set from it (:data:`~.gate.COOKIE`, HttpOnly, SameSite=Strict), so the page's own
requests and its websocket need nothing more.
"""
from __future__ import annotations

import mimetypes
from pathlib import Path

from .gate import COOKIE, OutsideFolder, admits, under

POLL_MS = 100
"""How often the server takes what the run's process has said (its pipe must never fill up)."""


def _handlers():
    from tornado.web import HTTPError, RequestHandler

    class Forbidden(RequestHandler):
        """Any request without the token."""

        def prepare(self):
            raise HTTPError(403, "the access token is missing or wrong: open the URL serve printed")

    class Files(RequestHandler):
        """GET /files/PATH: a file under the served folder (``root``), else 403 (outside) or 404."""

        def initialize(self, root):
            self.root = root

        def get(self, name):
            try:
                path = under(self.root, name)
            except OutsideFolder as exc:
                raise HTTPError(403, str(exc)) from None
            if not path.is_file():
                raise HTTPError(404, f"{name}: no such file")
            self.set_header("Content-Type", mimetypes.guess_type(path.name)[0] or "application/octet-stream")
            self.write(path.read_bytes())

    return Forbidden, Files


def _token_cookie(token: str):
    from tornado.web import OutputTransform

    class TokenCookie(OutputTransform):
        """Sets the cookie on the answer to a request whose query holds the token."""

        def __init__(self, request):
            super().__init__(request)
            given = request.query_arguments.get("token")
            self.sets = bool(given) and admits(token, given[0].decode("utf-8", "replace"), None)

        def transform_first_chunk(self, status_code, headers, chunk, finishing):
            if self.sets:
                headers.add("Set-Cookie", f"{COOKIE}={token}; Path=/; HttpOnly; SameSite=Strict")
            return super().transform_first_chunk(status_code, headers, chunk, finishing)

    return TokenCookie


def make_server(root: Path, runs, token: str, host: str = "127.0.0.1", port: int = 8050):
    """(the Bokeh server, listening on ``host``:``port`` (0: any free port), the port): the page
    (:class:`~.page.Page`) at /, the run folders' files at /files/, every request needing ``token``."""
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import BaseServer
    from bokeh.server.tornado import BokehTornado
    from bokeh.server.util import bind_sockets, create_hosts_allowlist
    from tornado.httpserver import HTTPServer
    from tornado.ioloop import IOLoop, PeriodicCallback

    from .page import REFRESH_MS, Page

    forbidden, files = _handlers()

    class Guarded(BokehTornado):
        """Bokeh's application, with every request through the gate first."""

        def find_handler(self, request, **kwargs):
            query = request.query_arguments.get("token")
            cookie = request.cookies.get(COOKIE)
            if not admits(token, query[0].decode("utf-8", "replace") if query else None,
                          cookie.value if cookie is not None else None):
                return self.get_handler_delegate(request, forbidden)
            return super().find_handler(request, **kwargs)

    def page(doc):
        view = Page(runs, root)
        doc.title = "delta-cosim serve"
        for part in (view.layout if isinstance(view.layout, list) else [view.layout]):
            doc.add_root(part)
        doc.add_periodic_callback(view.refresh, REFRESH_MS)

    sockets, port = bind_sockets(host, port)
    wildcard = host in ("0.0.0.0", "::", "")
    origins = ["*"] if wildcard else [f"{host}:{port}", f"127.0.0.1:{port}", f"localhost:{port}"]
    app = Guarded({"/": Application(FunctionHandler(page))}, extra_websocket_origins=create_hosts_allowlist(
                  origins, port), absolute_url=f"http://{host}:{port}",
                  extra_patterns=[(r"/files/(.*)", files, {"root": Path(root).resolve()})],
                  transforms=[_token_cookie(token)])
    http = HTTPServer(app)
    http.add_sockets(sockets)
    server = BaseServer(IOLoop.current(), app, http)
    PeriodicCallback(runs.poll, POLL_MS).start()
    return server, port

"""The Bokeh server of ``serve``, behind the gate: every request needs the token (else 403), files come only from
under the served folder, and Bokeh's own scripts come from the installed package (no CDN).

:func:`make_server` builds it on a bound socket; the caller starts the IO loop. A request whose query holds the
token gets the cookie set from it (:data:`~.gate.COOKIE`, HttpOnly, SameSite=Strict), so the page's own
requests and its websocket need nothing more.
"""
from __future__ import annotations

import mimetypes
from pathlib import Path

from .gate import OutsideFolder, admits, cookie_name, under

POLL_MS = 100
"""How often the server looks at the run's process besides when its pipe has data (the event loop's handler, so
that the pipe never fills up and holds the run back)."""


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

        async def get(self, name):
            try:
                path = under(self.root, name)
            except OutsideFolder as exc:
                raise HTTPError(403, str(exc)) from None
            if not path.is_file():
                raise HTTPError(404, f"{name}: no such file")
            self.set_header("Content-Type", mimetypes.guess_type(path.name)[0] or "application/octet-stream")
            self.set_header("X-Content-Type-Options", "nosniff")
            self.set_header("Content-Security-Policy", "sandbox")   # a file's own scripts never run as the page
            with open(path, "rb") as f:                              # in pieces: a 1 h results.csv is gigabytes
                while piece := f.read(1 << 20):
                    self.write(piece)
                    await self.flush()

    return Forbidden, Files


def _token_cookie(token: str, cookie: str):
    from tornado.web import OutputTransform

    class TokenCookie(OutputTransform):
        """Sets the cookie on the answer to a request whose query holds the token."""

        def __init__(self, request):
            super().__init__(request)
            given = request.query_arguments.get("token")
            self.sets = bool(given) and admits(token, given[0].decode("utf-8", "replace"), None)

        def transform_first_chunk(self, status_code, headers, chunk, finishing):
            if self.sets:
                headers.add("Set-Cookie", f"{cookie}={token}; Path=/; HttpOnly; SameSite=Strict")
            return super().transform_first_chunk(status_code, headers, chunk, finishing)

    return TokenCookie


WILDCARDS = ("0.0.0.0", "::", "")
"""The hosts that mean every address of the machine."""


def url_host(host: str) -> str:
    """``host`` as a URL writes it: an IPv6 address in brackets."""
    return f"[{host}]" if ":" in host else host


def make_server(root: Path, runs, token: str, host: str = "127.0.0.1", port: int = 8050):
    """(the Bokeh server, listening on ``host``:``port`` (0: any free port), the port): the page
    (:class:`~.page.Page`) at /, the run folders' files at /files/, every request needing ``token``."""
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import BaseServer
    from bokeh.server.tornado import BokehTornado
    from bokeh.server.util import bind_sockets
    from tornado.httpserver import HTTPServer
    from tornado.ioloop import IOLoop, PeriodicCallback

    from .page import REFRESH_MS, Page

    forbidden, files = _handlers()
    sockets, port = bind_sockets(host, port)
    cookie_key = cookie_name(port)

    class Guarded(BokehTornado):
        """Bokeh's application, with every request through the gate first."""

        def find_handler(self, request, **kwargs):
            query = request.query_arguments.get("token")
            cookie = request.cookies.get(cookie_key)
            if not admits(token, query[0].decode("utf-8", "replace") if query else None,
                          cookie.value if cookie is not None else None):
                return self.get_handler_delegate(request, forbidden)
            return super().find_handler(request, **kwargs)

    def page(doc):
        view = Page(runs, root)
        doc.title = "delta-cosim serve"
        doc.add_root(view.layout)
        doc.add_periodic_callback(view.refresh, REFRESH_MS)
        ended = lambda: doc.add_next_tick_callback(view.refresh)   # noqa: E731  (a run's end shows at once)
        runs.listeners.append(ended)
        doc.on_session_destroyed(lambda context: runs.listeners.remove(ended))

    wildcard, named = host in WILDCARDS, url_host(host)
    origins = ["*"] if wildcard else [f"{named}:{port}", f"127.0.0.1:{port}", f"localhost:{port}"]
    # the token stays out of the session token Bokeh embeds in the page (it copies cookies and headers there)
    app = Guarded({"/": Application(FunctionHandler(page))}, extra_websocket_origins=origins,
                  absolute_url=f"http://{named}:{port}", exclude_cookies=[cookie_key], exclude_headers=["Cookie"],
                  extra_patterns=[(r"/files/(.*)", files, {"root": Path(root).resolve()})],
                  transforms=[_token_cookie(token, cookie_key)])
    http = HTTPServer(app)
    http.add_sockets(sockets)
    server = BaseServer(IOLoop.current(), app, http)
    loop = IOLoop.current()
    runs.watch = lambda pipe: loop.add_handler(pipe.fileno(), lambda fd, events: runs.poll(), IOLoop.READ)
    runs.unwatch = lambda pipe: loop.remove_handler(pipe.fileno())
    PeriodicCallback(runs.poll, POLL_MS).start()     # a process that dies without a word, too
    runs.ready()
    return server, port

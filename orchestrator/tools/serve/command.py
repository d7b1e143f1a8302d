"""``delta-cosim serve``: the live view in the browser (see :mod:`orchestrator.tools.serve`)."""
from __future__ import annotations

import sys
from pathlib import Path

from ..arguments import add_fmu_dir

LOCAL = ("127.0.0.1", "localhost", "::1")


def add_parser(subparsers) -> None:
    """The ``serve`` command and its arguments, in ``subparsers``."""
    p = subparsers.add_parser("serve", help="a live view of a co-simulation in the browser (needs the 'live' extra)")
    p.add_argument("--port", type=int, default=8050, help="the port to listen on (default 8050; 0: any free one)")
    p.add_argument("--host", default="127.0.0.1",
                   help="the address to listen on (default 127.0.0.1, this machine only; another one is warned "
                        "about: anyone who can reach it and has the token can run what is under this folder)")
    p.add_argument("--no-browser", action="store_true", help="do not open the browser")
    add_fmu_dir(p)
    p.set_defaults(func=cmd_serve)


def _needs_bokeh() -> None:
    import importlib.util

    from ...common.errors import ScenarioError

    if importlib.util.find_spec("bokeh") is None:
        raise ScenarioError("serve needs Bokeh, which is not installed: pip install 'delta-cosim[live]'")


def cmd_serve(args) -> None:
    """Serve the folder it is started in until Ctrl-C (or SIGTERM): then the run going is stopped, its process
    waited for, and the server closed."""
    from ...common.errors import ScenarioError
    from .gate import new_token
    from .runs import Runs
    from .server import WILDCARDS, make_server, url_host

    _needs_bokeh()
    if not 0 <= args.port <= 65535:
        raise ScenarioError(f"port {args.port} must be 0-65535", argument="port")
    root = Path.cwd()
    runs = Runs(root, args.fmu_dir)
    token = new_token()
    try:
        server, port = make_server(root, runs, token, args.host, args.port)
    except OSError as exc:
        raise ScenarioError(f"cannot listen on {args.host}:{args.port}: {exc.strerror or exc}",
                            argument="port") from None
    if args.host not in LOCAL:
        print(f"delta-cosim: warning: serving on {args.host}, not only this machine: anyone who reaches it with "
              f"the token can run and download what is under {root}", file=sys.stderr, flush=True)
    shown = "127.0.0.1" if args.host in WILDCARDS else url_host(args.host)
    url = f"http://{shown}:{port}/?token={token}"
    print(url, flush=True)
    print(f"delta-cosim: serving {root} (Ctrl-C stops)", file=sys.stderr, flush=True)
    server.start()
    if not args.no_browser:
        import webbrowser

        server.io_loop.add_callback(lambda: webbrowser.open(url))
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        print("delta-cosim: stopping the server", file=sys.stderr, flush=True)
    finally:
        runs.shutdown()
        server.stop()
        server.io_loop.close(all_fds=True)

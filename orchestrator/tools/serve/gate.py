"""What guards ``serve``: the access token on every request, and the folder nothing may leave.

* The token is made once per server (:func:`new_token`, 256 bits from :mod:`secrets`). A request carries it in the
  query (``?token=...``, the URL the command prints) or in the cookie set from it (:func:`cookie_name`; as Jupyter
  does): the page's scripts, styles and websocket then send the cookie. :func:`admits` compares in constant time.
* A path the page names (a scenario, an FMU, a file to download) must lie under the folder ``serve`` was
  started in: :func:`under` resolves it (``..`` and symbolic links included) and refuses it otherwise.
"""
from __future__ import annotations

import hmac
import secrets
from pathlib import Path

COOKIE = "delta_cosim_token"
"""The cookie's name, followed by the port (:func:`cookie_name`): cookies ignore ports, so two servers on one machine
keep one each."""


def cookie_name(port: int) -> str:
    return f"{COOKIE}_{port}"


class OutsideFolder(ValueError):
    """A path the page named that is not under the served folder; the text names it."""


def new_token() -> str:
    return secrets.token_urlsafe(32)


def admits(token: str, query_token, cookie_token) -> bool:
    """Whether a request with ``query_token`` (its ``?token=``, or None) or ``cookie_token`` (its cookie, or None)
    holds ``token``."""
    return any(given is not None and hmac.compare_digest(str(given).encode(), token.encode())
               for given in (query_token, cookie_token))


def under(root: Path, name) -> Path:
    """``name`` (relative to ``root``, or absolute) as a resolved path under ``root``; OutsideFolder otherwise."""
    root = Path(root).resolve()
    text = str(name)
    if not text or "\x00" in text:
        raise OutsideFolder(f"{text!r} is not a path under {root}")
    path = (root / text).resolve()
    if path != root and root not in path.parents:
        raise OutsideFolder(f"{text!r} is outside {root}: only files under the folder serve was started in "
                            f"can be chosen or downloaded")
    return path

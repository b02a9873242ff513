"""Who may talk to the server (docs/protocol.md, "Access").

Every request needs the session's token (cookie ``envpaint_token`` or
``envpaint_token_PORT``, header ``X-Envpaint-Token`` or ``?token=``) and a Host header
naming this server (127.0.0.1:PORT or localhost:PORT: a DNS-rebinding page sends its own
name). Requests that a browser marks as coming from another origin (``Origin``,
``Sec-Fetch-Site``) are refused even with the cookie, which the browser would send along:
another local site on another port is the same *site* for SameSite. A WebSocket needs an
``Origin`` of this server. Everything else is 403.
"""

from __future__ import annotations

import hmac
import ipaddress
from collections.abc import Awaitable, Callable

from aiohttp import web

COOKIE = "envpaint_token"
HEADER = "X-Envpaint-Token"
_SAFE_FETCH_SITES = ("same-origin", "none")  # "none": the user opened the URL
_HEADERS = {
    "Referrer-Policy": "no-referrer",  # the page's URL holds the token
    "X-Content-Type-Options": "nosniff",
    "X-Frame-Options": "DENY",
    "Content-Security-Policy": "frame-ancestors 'none'",
    "Cross-Origin-Resource-Policy": "same-origin",
}


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _authority(host: str, port: int) -> str:
    return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"


class Access:
    """The token and the names this server answers to, once its port is known."""

    def __init__(self, token: str, host: str = "127.0.0.1") -> None:
        self.token = token
        self.host = host
        self.hosts: frozenset[str] = frozenset()
        self.origins: frozenset[str] = frozenset()
        self.cookies: tuple[str, ...] = (COOKIE,)

    def bind(self, port: int) -> None:
        # Cookies ignore ports: a second designer on another port would overwrite
        # envpaint_token, so each server also sets (and prefers) one named after its port.
        self.cookies = (f"{COOKIE}_{port}", COOKIE)
        names = {"127.0.0.1", "localhost"}
        wildcard = self.host in ("0.0.0.0", "::", "")
        if not wildcard:
            names.add(self.host)
        self.hosts = frozenset(_authority(n, port) for n in names)
        self.origins = frozenset(f"http://{h}" for h in self.hosts)

    def token_ok(self, request: web.Request) -> bool:
        expected = self.token.encode()
        given_cookies = [request.cookies.get(name) for name in self.cookies]
        for given in (request.headers.get(HEADER), *given_cookies, request.query.get("token")):
            if given is not None and hmac.compare_digest(given.encode("utf-8", "replace"),
                                                         expected):
                return True
        return False

    def problem(self, request: web.Request) -> str | None:
        """Why the request is refused, or None."""
        if request.headers.get("Host") not in self.hosts:
            return "unknown Host"
        origin = request.headers.get("Origin")
        if origin is not None and origin not in self.origins:
            return "foreign Origin"
        if request.headers.get("Sec-Fetch-Site", "none") not in _SAFE_FETCH_SITES:
            return "cross-site request"
        if not self.token_ok(request):
            return "missing or wrong token"
        if request.path == "/ws" and origin is None:
            return "a WebSocket needs an Origin"
        return None

    def middleware(self) -> Callable[..., Awaitable[web.StreamResponse]]:
        @web.middleware
        async def guard(request: web.Request,
                        handler: Callable[[web.Request], Awaitable[web.StreamResponse]]
                        ) -> web.StreamResponse:
            problem = self.problem(request)
            if problem is not None:
                return web.Response(status=403, text=f"forbidden: {problem}\n",
                                    headers=_HEADERS)
            response = await handler(request)
            if not response.prepared:
                response.headers.update(_HEADERS)
            return response

        return guard

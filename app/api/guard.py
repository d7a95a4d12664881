"""Cross-site and DNS-rebinding guard: the Host, Origin and Content-Type of every request.

A pure ASGI middleware in front of every route:

- ``Host``: a request whose ``Host`` names another host than the address the connection came
  in on, ``localhost``, ``127.0.0.1``, ``[::1]`` or one of ``allowed_hosts``
  (``MOUNTOPT_ALLOWED_HOSTS``) gets 421. This stops DNS rebinding: a page of
  ``evil.example`` whose name was re-pointed at 127.0.0.1 sends ``Host: evil.example``.
- ``Origin``: a state-changing request (POST, PUT, PATCH, DELETE) whose ``Origin`` is
  neither the server's own (the origin of its ``Host``) nor one of ``allowed_origins``
  (``MOUNTOPT_ALLOWED_ORIGINS``) gets 403; so does one without ``Origin`` that a browser
  marks ``Sec-Fetch-Site: cross-site``. Browsers send ``Origin`` with every such request;
  clients without one (curl, scripts) are not browsers and are not refused.
- ``Content-Type``: a state-changing request with a body must send it as JSON
  (``application/json`` or ``application/*+json``), else 415. Without this a cross-site
  ``<form>`` or a ``text/plain`` fetch (neither needs a CORS preflight) could reach a JSON
  route.
"""

from __future__ import annotations

from collections.abc import Iterable
from urllib.parse import urlsplit

from .errors import error_response

LOCAL_HOSTS = frozenset({"localhost", "127.0.0.1", "::1"})
UNSAFE_METHODS = frozenset({"POST", "PUT", "PATCH", "DELETE"})
DEFAULT_PORTS = {"http": 80, "https": 443, "ws": 80, "wss": 443}


def _host_port(netloc: str, scheme: str) -> tuple[str, int | None] | None:
    """``"Example.org:8000"`` -> ``("example.org", 8000)``; ``"[::1]"`` -> ``("::1", 80)``; None if malformed."""
    try:
        parts = urlsplit(f"//{netloc}")
        host, port = parts.hostname, parts.port
    except ValueError:
        return None
    if not host or parts.username is not None or parts.path or parts.query:
        return None
    return host.lower(), port if port is not None else DEFAULT_PORTS.get(scheme)


def _host_matches(host: str, patterns: Iterable[str]) -> bool:
    for pattern in patterns:
        if pattern == "*" or host == pattern or (pattern.startswith("*.") and host.endswith(pattern[1:])):
            return True
    return False


def normalise_host(pattern: str) -> str:
    """A configured host as compared: lower case, IPv6 without brackets."""
    return pattern.strip().lower().removeprefix("[").removesuffix("]")


def normalise_origin(origin: str) -> str:
    return origin.strip().lower().rstrip("/")


class CrossSiteGuard:
    """Pure ASGI: 421 for a foreign Host, 403 for a foreign Origin, 415 for a non-JSON body."""

    def __init__(self, app, *, allowed_hosts: Iterable[str] = (), allowed_origins: Iterable[str] = ()):  # noqa: ANN001
        self.app = app
        self.hosts = LOCAL_HOSTS | {normalise_host(h) for h in allowed_hosts if h.strip()}
        self.origins = frozenset(normalise_origin(o) for o in allowed_origins if o.strip())

    async def __call__(self, scope, receive, send):  # noqa: ANN001
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers: dict[bytes, bytes] = {}
        for name, value in scope.get("headers", ()):
            headers.setdefault(name, value)
        problem = self._problem(scope, headers)
        if problem is not None:
            status, line = problem
            return await error_response(status, [line])(scope, receive, send)
        return await self.app(scope, receive, send)

    def _problem(self, scope, headers: dict[bytes, bytes]) -> tuple[int, str] | None:  # noqa: ANN001
        scheme = scope.get("scheme", "http")
        raw_host = headers.get(b"host", b"").decode("latin-1")
        own = None
        if raw_host:
            own = _host_port(raw_host, scheme)
            server = (scope.get("server") or (None, None))[0]
            bound = {normalise_host(server)} if server else set()
            if own is None or not (own[0] in bound or _host_matches(own[0], self.hosts)):
                return 421, (
                    f"(Host): this server does not answer for the host {raw_host[:200]!r} (allowed: the "
                    "address it listens on, localhost, 127.0.0.1, [::1] and MOUNTOPT_ALLOWED_HOSTS)"
                )
        if scope["method"] not in UNSAFE_METHODS:
            return None
        origin = headers.get(b"origin")
        if origin is not None:
            text = origin.decode("latin-1")
            if not self._origin_allowed(text, raw_host):
                return 403, (
                    f"(Origin): a {scope['method']} from the origin {text[:200]!r} is refused: only the "
                    "server's own origin and MOUNTOPT_ALLOWED_ORIGINS may change anything"
                )
        elif headers.get(b"sec-fetch-site", b"").lower() == b"cross-site":
            return 403, "(Origin): a cross-site request may not change anything"
        if self._has_body(headers):
            ctype = headers.get(b"content-type", b"").decode("latin-1").split(";")[0].strip().lower()
            major, _, minor = ctype.partition("/")
            if not (ctype == "application/json" or (major == "application" and minor.endswith("+json"))):
                shown = ctype or "none"
                return 415, (f"(Content-Type): the body must be sent as application/json (got {shown[:100]!r})")
        return None

    def _origin_allowed(self, origin: str, raw_host: str) -> bool:
        """The configured origins, or the origin of this request's own Host (the port that
        Host leaves out is the default of the Origin's scheme: a TLS proxy in front)."""
        if normalise_origin(origin) in self.origins:
            return True
        try:
            parts = urlsplit(origin.strip())
        except ValueError:
            return False
        if parts.scheme not in ("http", "https") or parts.path not in ("", "/"):
            return False
        theirs = _host_port(parts.netloc, parts.scheme)
        own = _host_port(raw_host, parts.scheme) if raw_host else None
        return own is not None and theirs is not None and theirs == own

    @staticmethod
    def _has_body(headers: dict[bytes, bytes]) -> bool:
        length = headers.get(b"content-length")
        if length is not None:
            return length.strip() not in (b"0", b"")
        return b"transfer-encoding" in headers

"""Access control: which role a request needs, who the caller is, and the middleware that checks it.

One policy for the whole app, decided by method and path before any route runs,
so routes added later are covered without doing anything:

- every non-GET request (``POST``, ``PUT``, ``PATCH``, ``DELETE``, ...) needs a
  token; its role must reach the one :data:`WRITE_POLICY` names for the path
  (``editor`` for the catalogue, ``planner`` for layouts, plans and simulation,
  ``admin`` for tokens, ``viewer`` for exports, which write nothing), and
  :data:`DEFAULT_WRITE_ROLE` for any path it does not name;
- reads are open unless ``SNIFFPATH_READ_ACCESS=token`` (then ``/api`` reads need a
  viewer token), except the paths of :data:`READ_POLICY` (tokens: admin);
- ``/api/health`` is always open (load balancers and compose call it).

A token is ``Authorization: Bearer <token>``, or the ``sniffpath_token`` cookie for
pages. A cookie travels with cross-site requests too, so a write authenticated by
the cookie must carry an ``Origin`` of this very host (CSRF).

Tokens are the bootstrap ones of ``SNIFFPATH_API_TOKENS`` (compared in constant
time) and the stored ones of ``sniffpath token create`` (hashed in the database).
Routes keep their own role dependencies (:mod:`server.deps`) as a second check.
"""

from __future__ import annotations

import hmac
import json
from dataclasses import dataclass
from http.cookies import SimpleCookie
from typing import Any

from anyio import to_thread
from starlette.types import ASGIApp, Receive, Scope, Send

from db.engine import Database
from sniffpath.settings import ROLES, Settings, role_rank

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
COOKIE_NAME = "sniffpath_token"
OPEN_PATHS = frozenset({"/api/health"})

WRITE_POLICY: tuple[tuple[str, str], ...] = (
    ("/api/tokens", "admin"),
    ("/api/fitting-types", "editor"),
    ("/api/sensor-profiles", "editor"),
    ("/api/layouts", "planner"),
    ("/api/plans", "planner"),
    ("/api/plan-jobs", "planner"),
    ("/api/simulate", "planner"),
    ("/api/exports", "viewer"),
)
"""(path prefix, least role) for non-GET requests; the first matching prefix wins."""

READ_POLICY: tuple[tuple[str, str], ...] = (("/api/tokens", "admin"),)
"""(path prefix, least role) for reads that need more than the open default."""

DEFAULT_WRITE_ROLE = "planner"
"""Least role of a non-GET request to a path :data:`WRITE_POLICY` does not name."""


@dataclass(frozen=True)
class Principal:
    """Who is calling: the role of their token (the token itself is not kept)."""

    role: str

    def may(self, role: str) -> bool:
        """True if this principal's role reaches ``role``."""
        return role_rank(self.role) >= role_rank(role)


def _under(path: str, prefix: str) -> bool:
    return path == prefix or path.startswith(prefix + "/")


def required_role(method: str, path: str, settings: Settings) -> str | None:
    """The least role a request needs, or None when it needs no token."""
    if path in OPEN_PATHS or method.upper() == "OPTIONS":
        return None  # OPTIONS: CORS preflights carry no credentials
    policy = READ_POLICY if method.upper() in SAFE_METHODS else WRITE_POLICY
    for prefix, role in policy:
        if _under(path, prefix):
            return role
    if method.upper() not in SAFE_METHODS:
        return DEFAULT_WRITE_ROLE
    if settings.read_access == "token" and _under(path, "/api"):
        return ROLES[0]
    return None


def role_of_bootstrap_token(token: str, settings: Settings) -> str | None:
    """The role of a ``SNIFFPATH_API_TOKENS`` token, or None; compares every entry in constant time."""
    role = None
    for known, known_role in settings.token_roles().items():
        if hmac.compare_digest(known.encode(), token.encode()):
            role = known_role
    return role


def resolve_role(token: str, settings: Settings, database: Database | None) -> str | None:
    """The role of ``token`` (bootstrap first, then stored), or None if it is unknown, revoked or expired."""
    role = role_of_bootstrap_token(token, settings)
    if role is None and database is not None:
        from db.tokens import role_of_stored_token

        role = role_of_stored_token(database, token)
    return role


def _headers(scope: Scope) -> dict[str, str]:
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}


def credentials_from(headers: dict[str, str]) -> tuple[str | None, bool]:
    """(token, came from the cookie) of a request; (None, False) without one."""
    auth = headers.get("authorization", "")
    scheme, _, value = auth.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip(), False
    if "cookie" in headers:
        cookie: SimpleCookie = SimpleCookie()
        try:
            cookie.load(headers["cookie"])
        except Exception:  # a malformed Cookie header is no credential, not an error
            return None, False
        if COOKIE_NAME in cookie and cookie[COOKIE_NAME].value:
            return cookie[COOKIE_NAME].value, True
    return None, False


def _same_origin(headers: dict[str, str], scheme: str) -> bool:
    origin = headers.get("origin")
    return origin is not None and origin == f"{scheme}://{headers.get('host', '')}"


async def refuse(send: Send, code: int, message: str, path: str = "authorization") -> None:
    """Send the server's error shape ``{"detail": [{"path", "message"}]}`` with ``code``."""
    body = json.dumps({"detail": [{"path": path, "message": message}]}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]
    if code == 401:
        headers.append((b"www-authenticate", b"Bearer"))
    await send({"type": "http.response.start", "status": code, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class AccessControlMiddleware:
    """Checks :func:`required_role` for every HTTP request; puts the :class:`Principal` in ``request.state``."""

    def __init__(self, app: ASGIApp, settings: Settings, database: Database | None) -> None:
        self.app = app
        self.settings = settings
        self.database = database

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "websocket":
            await self._websocket(scope, receive, send)
            return
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        method, path = scope["method"], scope["path"]
        needed = required_role(method, path, self.settings)
        headers = _headers(scope)
        token, from_cookie = credentials_from(headers)
        if needed is None and token is None:
            await self.app(scope, receive, send)
            return
        what = "writes" if method.upper() not in SAFE_METHODS else "this request"
        if token is None:
            await refuse(send, 401, f"{what} need an API token ({needed} or above): Authorization: Bearer <token>")
            return
        role = await to_thread.run_sync(resolve_role, token, self.settings, self.database)
        if role is None:
            if needed is None:  # an open read with a stale token: serve it as anonymous
                await self.app(scope, receive, send)
                return
            await refuse(send, 401, "unknown, revoked or expired API token")
            return
        if from_cookie and method.upper() not in SAFE_METHODS and not _same_origin(headers, scope.get("scheme", "http")):
            await refuse(send, 403, "a write authenticated by cookie must come from this site's own pages (Origin)")
            return
        principal = Principal(role)
        if needed is not None and not principal.may(needed):
            await refuse(send, 403, f"a {role} token may not do this; it needs a {needed} token or above")
            return
        state: dict[str, Any] = scope.setdefault("state", {})
        state["principal"] = principal
        await self.app(scope, receive, send)

    async def _websocket(self, scope: Scope, receive: Receive, send: Send) -> None:
        """A websocket is a read: with ``SNIFFPATH_READ_ACCESS=token`` the API's streams and the viewer's relay need
        a viewer token (the ``Authorization`` header, or the page's cookie from this site's own pages only: a
        browser sends the cookie on a handshake from any site). Refused before the handshake completes (HTTP 403).
        The pages, the viewer's included, mirror their token into that cookie (``web/static/common.js``)."""
        if self.settings.read_access != "token" or not (_under(scope["path"], "/api") or _under(scope["path"], "/viewer")):
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        token, from_cookie = credentials_from(headers)
        role = None if token is None else await to_thread.run_sync(resolve_role, token, self.settings, self.database)
        if role is None or (from_cookie and not _same_origin(headers, "https" if scope.get("scheme") == "wss" else "http")):
            if (await receive())["type"] == "websocket.connect":
                await send({"type": "websocket.close", "code": 1008, "reason": "this stream needs a viewer token or above"})
            return
        state: dict[str, Any] = scope.setdefault("state", {})
        state["principal"] = Principal(role)
        await self.app(scope, receive, send)

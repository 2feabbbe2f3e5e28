"""Request limits: body size, component and pose counts, request time.

All are settings (``SNIFFPATH_MAX_UPLOAD_BYTES``, ``SNIFFPATH_MAX_COMPONENTS``,
``SNIFFPATH_MAX_POSES``, ``SNIFFPATH_REQUEST_TIMEOUT_S``). A request over a limit
gets a 413 (503 for time) in the server's error shape before the route does any
work, so nothing is written:

- :class:`BodyLimitMiddleware` refuses a body whose ``Content-Length`` is too
  large at once, and stops reading a streamed one as soon as it passes the limit;
  a JSON body is parsed once and refused if it holds a layout with too many
  ``components`` or a plan with too many ``poses`` (at the top level or under
  ``layout`` / ``plan``), so every route that takes JSON is covered;
- routes that take files (a layout upload) call :func:`check_counts` on the
  parsed document, and :func:`check_pose_count` on a plan they computed;
- :class:`TimeoutMiddleware` answers 503 when a request takes longer than the
  limit. The route's database transaction commits or rolls back as a whole
  either way (``db.engine.Database.writing``), so nothing is half-written.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import Iterator
from typing import Any

from fastapi import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.security import refuse
from sniffpath.settings import Settings

COUNTED: tuple[tuple[str, str], ...] = (("components", "max_components"), ("poses", "max_poses"))
"""(list key, settings field): the lists whose length is limited."""

NESTED_KEYS = ("layout", "plan")
"""Documents that embed a layout or a plan one level down (a plan embeds its layout)."""


class LimitExceeded(HTTPException):
    """413 with the server's error shape: ``path`` names what is too large."""

    def __init__(self, path: str, message: str) -> None:
        super().__init__(413, detail=[{"path": path, "message": message}])
        self.path = path
        self.message = message


def _lists(data: Any, prefix: str = "", depth: int = 0) -> Iterator[tuple[str, str, int]]:
    """(path, key, length) of every counted list in ``data`` and its nested documents."""
    if not isinstance(data, dict) or depth > 2:
        return
    for key, _ in COUNTED:
        value = data.get(key)
        if isinstance(value, list):
            yield f"{prefix}{key}", key, len(value)
    for key in NESTED_KEYS:
        yield from _lists(data.get(key), f"{prefix}{key}.", depth + 1)


def check_counts(data: Any, settings: Settings) -> None:
    """Raise :class:`LimitExceeded` if a layout or plan in ``data`` has more components or poses than allowed."""
    limits = {key: int(getattr(settings, field)) for key, field in COUNTED}
    for path, key, length in _lists(data):
        if length > limits[key]:
            setting = "SNIFFPATH_" + dict(COUNTED)[key].upper()
            raise LimitExceeded(path, f"{length:,} {key}, over the limit of {limits[key]:,} ({setting})")


def check_pose_count(n_poses: int, settings: Settings, path: str = "poses") -> None:
    """Raise :class:`LimitExceeded` if a computed plan has more poses than ``SNIFFPATH_MAX_POSES``."""
    if n_poses > settings.max_poses:
        raise LimitExceeded(path, f"{n_poses:,} poses, over the limit of {settings.max_poses:,} (SNIFFPATH_MAX_POSES)")


class _TooLargeError(Exception):
    """Raised from ``receive`` when a streamed body passes the limit."""


def _header(scope: Scope, name: bytes) -> str | None:
    for key, value in scope.get("headers", []):
        if key.lower() == name:
            return str(value.decode("latin-1"))
    return None


class BodyLimitMiddleware:
    """Refuses bodies over ``max_upload_bytes`` and JSON documents over the count limits (413)."""

    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app = app
        self.settings = settings

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.settings.max_upload_bytes
        too_large = f"the request body is over the limit of {limit:,} bytes (SNIFFPATH_MAX_UPLOAD_BYTES)"
        length = _header(scope, b"content-length")
        if length is not None and length.isdigit() and int(length) > limit:
            await refuse(send, 413, too_large, path="body")
            return
        content_type = (_header(scope, b"content-type") or "").split(";")[0].strip().lower()
        if content_type == "application/json" or content_type.endswith("+json"):
            await self._json(scope, receive, send, limit, too_large)
            return

        received = 0
        started = exceeded = False

        async def counting_receive() -> Message:
            nonlocal received, exceeded
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    exceeded = True
                    raise _TooLargeError
            return message

        async def tracking_send(message: Message) -> None:
            nonlocal started
            if exceeded and not started:
                return  # the app answers the aborted read (FastAPI: 400); ours is the 413 below
            started = started or message["type"] == "http.response.start"
            await send(message)

        with contextlib.suppress(_TooLargeError):
            await self.app(scope, counting_receive, tracking_send)
        if exceeded and not started:
            await refuse(send, 413, too_large, path="body")

    async def _json(self, scope: Scope, receive: Receive, send: Send, limit: int, too_large: str) -> None:
        chunks: list[bytes] = []
        size = 0
        more = True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > limit:
                await refuse(send, 413, too_large, path="body")
                return
            chunks.append(chunk)
            more = message.get("more_body", False)
        body = b"".join(chunks)
        try:
            data = json.loads(body) if body else None
        except (ValueError, RecursionError):
            data = None  # malformed JSON: the route's own validation says where
        try:
            check_counts(data, self.settings)
        except LimitExceeded as exc:
            await refuse(send, 413, exc.message, path=exc.path)
            return
        replayed = False

        async def replay() -> Message:
            nonlocal replayed
            if not replayed:
                replayed = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()  # after the body: wait for the disconnect, as the server would

        await self.app(scope, replay, send)


class TimeoutMiddleware:
    """Answers 503 when a request takes longer than ``request_timeout_s`` (and stops waiting for it)."""

    def __init__(self, app: ASGIApp, settings: Settings) -> None:
        self.app = app
        self.timeout_s = settings.request_timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        started = False

        async def tracking_send(message: Message) -> None:
            nonlocal started
            started = started or message["type"] == "http.response.start"
            await send(message)

        try:
            await asyncio.wait_for(self.app(scope, receive, tracking_send), self.timeout_s)
        except TimeoutError:
            if not started:
                message = f"the request took longer than the limit of {self.timeout_s:g} s (SNIFFPATH_REQUEST_TIMEOUT_S); try a smaller input"
                await refuse(send, 503, message, path="")

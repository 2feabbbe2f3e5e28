"""``/viewer``: the guidance viewer on the app's own port — viser's page, and its websocket relayed.

- ``GET /viewer/`` answers viser's built client page (the file viser itself
  serves); ``GET /viewer/plans/ID/`` the same page opening stored plan ID
  (``/viewer/?plan=ID`` redirects there);
- ``WS /viewer`` and ``WS /viewer/plans/ID`` (subprotocol ``viser-v<version>``; viser's
  client opens its websocket on its page's path) are relayed byte for byte to the
  viser server of :class:`web.viewer.ViewerHub`, bound to 127.0.0.1 on a port of its
  own (``server.get_port()``). The relay tells the hub which plan its browser asked
  for (:meth:`web.viewer.ViewerHub.expect_client`), so every tab opens its own plan.

The hub starts on the first request and stops with the app.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading

import websockets
from fastapi import APIRouter, FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.concurrency import run_in_threadpool

from server.schemas.common import MAX_INT, RowId
from web.viewer import VISER_INDEX, ViewerHub

router = APIRouter(include_in_schema=False)

MAX_MESSAGE_BYTES = 50 * 1024 * 1024
ANNOUNCE_TIMEOUT_S = 20.0
"""How long a relay waits for viser to announce its browser before letting the next one through."""
_start_lock = threading.Lock()


def hub_of(app: FastAPI) -> ViewerHub:
    """The app's viewer hub, started on first use."""
    with _start_lock:
        hub: ViewerHub | None = getattr(app.state, "viewer_hub", None)
        if hub is None:
            hub = ViewerHub(app.state.database)
            app.state.viewer_hub = hub
        return hub


def stop_viewer(app: FastAPI) -> None:
    """Stop the app's viewer hub, if it was started."""
    hub: ViewerHub | None = getattr(app.state, "viewer_hub", None)
    if hub is not None:
        hub.stop()
        app.state.viewer_hub = None


@router.get("/viewer")
def viewer_redirect(plan: int | None = None) -> RedirectResponse:
    return RedirectResponse(_page_of(plan))


def _page_of(plan: int | None) -> str:
    return f"/viewer/plans/{plan}/" if plan is not None and 0 < plan <= MAX_INT else "/viewer/"


_page_cache: dict[str, str] = {}


TOKEN_SCRIPT = '<script src="/static/common.js"></script>'
"""Put into viser's page ahead of its own scripts: it keeps a ``#token=`` of the address and mirrors the
token into the cookie that the viewer's websocket handshake carries (its client cannot send a header)."""


async def _page(request: Request) -> Response:
    await run_in_threadpool(hub_of, request.app)
    if "page" not in _page_cache:
        page = VISER_INDEX.read_text(encoding="utf-8")
        _page_cache["page"] = page.replace("<head>", "<head>" + TOKEN_SCRIPT, 1) if "<head>" in page else TOKEN_SCRIPT + page
    return HTMLResponse(_page_cache["page"])


@router.get("/viewer/")
async def viewer_page(request: Request, plan: int | None = None) -> Response:
    """viser's client page; ``?plan=ID`` redirects to the page of that stored plan."""
    if plan is not None:
        return RedirectResponse(_page_of(plan))
    return await _page(request)


@router.get("/viewer/plans/{plan_id}")
def viewer_plan_redirect(plan_id: RowId) -> RedirectResponse:
    return RedirectResponse(_page_of(plan_id))


@router.get("/viewer/plans/{plan_id}/")
async def viewer_plan_page(request: Request, plan_id: RowId) -> Response:
    """viser's client page, opening stored plan ``plan_id``."""
    return await _page(request)


@router.websocket("/viewer")
async def viewer_socket(websocket: WebSocket) -> None:
    """Relay one browser's viser websocket to the loopback viser server."""
    await _relay(websocket, None)


@router.websocket("/viewer/plans/{plan_id}")
async def viewer_plan_socket(websocket: WebSocket, plan_id: int) -> None:
    """Relay one browser's viser websocket, for a browser that asked for stored plan ``plan_id``."""
    await _relay(websocket, plan_id if 0 < plan_id <= MAX_INT else None)


async def _relay(websocket: WebSocket, plan_id: int | None) -> None:
    hub = await run_in_threadpool(hub_of, websocket.app)
    offered = [p.strip() for p in websocket.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
    protocol = next((p for p in offered if p.startswith("viser-v")), None)
    tasks: list[asyncio.Task[None]] = []
    async with hub.connect_gate:  # one browser at a time until viser announces it: then its client is this one
        claim = hub.expect_client(plan_id)
        try:
            try:
                upstream = await websockets.connect(
                    f"ws://127.0.0.1:{hub.port}/",
                    subprotocols=[websockets.Subprotocol(protocol)] if protocol else None,
                    max_size=MAX_MESSAGE_BYTES,
                    compression=None,
                    open_timeout=10,
                )
            except (OSError, websockets.WebSocketException):
                await websocket.close(code=1011)
                return
            await websocket.accept(subprotocol=upstream.subprotocol)
            tasks = [asyncio.create_task(_downstream(upstream, websocket)), asyncio.create_task(_upstream(websocket, upstream))]
            announced = asyncio.create_task(claim.announced.wait())
            await asyncio.wait([announced, *tasks], timeout=ANNOUNCE_TIMEOUT_S, return_when=asyncio.FIRST_COMPLETED)
            announced.cancel()
        finally:
            hub.forget(claim)
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect, websockets.WebSocketException, RuntimeError):
                await task
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await websocket.close()


async def _downstream(upstream: websockets.ClientConnection, websocket: WebSocket) -> None:
    async for message in upstream:
        if isinstance(message, bytes):
            await websocket.send_bytes(message)
        else:
            await websocket.send_text(message)


async def _upstream(websocket: WebSocket, upstream: websockets.ClientConnection) -> None:
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return
        if message.get("bytes") is not None:
            await upstream.send(message["bytes"])
        elif message.get("text") is not None:
            await upstream.send(message["text"])


def install_viewer(app: FastAPI) -> None:
    """Add the viewer routes to ``app`` (the hub itself starts on the first request)."""
    app.include_router(router)

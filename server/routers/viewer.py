"""``/viewer``: the guidance viewer on the app's own port — viser's page, and its websocket relayed.

- ``GET /viewer/`` (``?plan=ID`` to open a stored plan) answers viser's built client
  page (the file viser itself serves) and remembers the plan in a cookie;
- ``WS /viewer`` (subprotocol ``viser-v<version>``) is relayed byte for byte to the
  viser server of :class:`web.viewer.ViewerHub`, bound to 127.0.0.1 on a port of its
  own (``server.get_port()``), with the plan as the upstream query.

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

from web.viewer import VISER_INDEX, ViewerHub

router = APIRouter(include_in_schema=False)

PLAN_COOKIE = "sniffpath_viewer_plan"
MAX_MESSAGE_BYTES = 50 * 1024 * 1024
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
def viewer_redirect(request: Request) -> RedirectResponse:
    query = f"?{request.url.query}" if request.url.query else ""
    return RedirectResponse(f"/viewer/{query}")


_page_cache: dict[str, str] = {}


@router.get("/viewer/")
async def viewer_page(request: Request, plan: int | None = None) -> Response:
    """viser's client page; ``?plan=ID`` opens that stored plan."""
    await run_in_threadpool(hub_of, request.app)
    if "page" not in _page_cache:
        _page_cache["page"] = VISER_INDEX.read_text(encoding="utf-8")
    response = HTMLResponse(_page_cache["page"])
    if plan is not None and plan > 0:
        response.set_cookie(PLAN_COOKIE, str(plan), path="/viewer", samesite="strict", httponly=True)
    else:
        response.delete_cookie(PLAN_COOKIE, path="/viewer")
    return response


@router.websocket("/viewer")
async def viewer_socket(websocket: WebSocket) -> None:
    """Relay one browser's viser websocket to the loopback viser server."""
    hub = await run_in_threadpool(hub_of, websocket.app)
    offered = [p.strip() for p in websocket.headers.get("sec-websocket-protocol", "").split(",") if p.strip()]
    protocol = next((p for p in offered if p.startswith("viser-v")), None)
    plan = websocket.cookies.get(PLAN_COOKIE, "")
    query = f"?plan={int(plan)}" if plan.isdigit() else ""
    upstream_url = f"ws://127.0.0.1:{hub.port}/{query}"
    try:
        upstream = await websockets.connect(
            upstream_url,
            subprotocols=[websockets.Subprotocol(protocol)] if protocol else None,
            max_size=MAX_MESSAGE_BYTES,
            compression=None,
            open_timeout=10,
        )
    except (OSError, websockets.WebSocketException):
        await websocket.close(code=1011)
        return
    await websocket.accept(subprotocol=upstream.subprotocol)

    async def downstream() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(message)

    async def upstream_pump() -> None:
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                return
            if message.get("bytes") is not None:
                await upstream.send(message["bytes"])
            elif message.get("text") is not None:
                await upstream.send(message["text"])

    tasks = [asyncio.create_task(downstream()), asyncio.create_task(upstream_pump())]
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


def install_viewer(app: FastAPI) -> None:
    """Add the viewer routes to ``app`` (the hub itself starts on the first request)."""
    app.include_router(router)

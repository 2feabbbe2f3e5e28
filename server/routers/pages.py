"""Browser pages (``web/static``) and API docs that work offline.

- ``GET /`` the planning page (upload, plan, verify, export), ``GET /editor`` the
  fitting-database editor, ``/static/...`` their scripts and styles;
- ``GET /docs`` Swagger UI and ``GET /redoc`` ReDoc, their assets served from this
  app (``/docs/assets/...``, the files the ``fastapi-offline`` package ships), so
  the docs load without internet; FastAPI's own CDN-backed pages are switched off
  in :func:`server.app.create_app`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from fastapi import APIRouter, FastAPI, HTTPException, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import FileResponse, HTMLResponse
from fastapi.staticfiles import StaticFiles

STATIC = Path(__file__).resolve().parents[2] / "web" / "static"
"""The pages' files: plain HTML, vanilla JS and CSS, no build step."""

DOC_ASSETS = ("swagger-ui-bundle.js", "swagger-ui.css", "redoc.standalone.js", "favicon.png")

router = APIRouter(include_in_schema=False)


def _doc_assets() -> Path:
    return Path(str(resources.files("fastapi_offline") / "static"))


@router.get("/")
def index_page() -> FileResponse:
    """The planning page."""
    return FileResponse(STATIC / "index.html", media_type="text/html")


@router.get("/editor")
def editor_page() -> FileResponse:
    """The fitting-database editor."""
    return FileResponse(STATIC / "editor.html", media_type="text/html")


@router.get("/docs")
def swagger_docs(request: Request) -> HTMLResponse:
    """Swagger UI with local assets."""
    return get_swagger_ui_html(
        openapi_url=request.app.openapi_url or "/openapi.json",
        title="SniffPath API",
        swagger_js_url="/docs/assets/swagger-ui-bundle.js",
        swagger_css_url="/docs/assets/swagger-ui.css",
        swagger_favicon_url="/docs/assets/favicon.png",
    )


@router.get("/redoc")
def redoc_docs(request: Request) -> HTMLResponse:
    """ReDoc with local assets (no web fonts)."""
    return get_redoc_html(
        openapi_url=request.app.openapi_url or "/openapi.json",
        title="SniffPath API",
        redoc_js_url="/docs/assets/redoc.standalone.js",
        redoc_favicon_url="/docs/assets/favicon.png",
        with_google_fonts=False,
    )


@router.get("/docs/assets/{name}")
def doc_asset(name: str) -> FileResponse:
    """One of the docs' vendored files."""
    if name not in DOC_ASSETS:
        raise HTTPException(404, detail=[{"path": "name", "message": f"no such asset {name!r}"}])
    return FileResponse(_doc_assets() / name)


def install_pages(app: FastAPI) -> None:
    """Mount the pages, the static files and the offline docs on ``app``."""
    app.include_router(router)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

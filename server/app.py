"""The FastAPI application factory: ``create_app(settings)``.

Routers live in :mod:`server.routers` (one per resource) and are mounted under
``/api``; other issues add theirs in :data:`API_ROUTERS`. The app opens its
database on creation (no migration: run ``sniffpath db upgrade``) and closes the
connection pool on shutdown.
"""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI

from db.engine import connect
from server.errors import install_error_handlers
from server.hardening import install_hardening
from server.routers import exports, fitting_types, layouts, meshes, plan_jobs, plans, sealing_features, sensor_profiles, simulate
from server.routers.pages import install_pages
from server.routers.viewer import install_viewer, stop_viewer
from sniffpath import __version__
from sniffpath.settings import Settings, get_settings

API_ROUTERS: tuple[APIRouter, ...] = (
    fitting_types.router,
    sealing_features.router,
    meshes.router,
    sensor_profiles.router,
    exports.router,
    layouts.router,
    plans.router,
    plan_jobs.router,
    simulate.router,
)


def create_app(settings: Settings | None = None) -> FastAPI:
    """A SniffPath API app for ``settings`` (default: from the environment)."""
    settings = settings or get_settings()
    database = connect(settings.database_url)

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        yield
        stop_viewer(app)
        plan_jobs.stop_jobs(app)
        database.dispose()

    app = FastAPI(
        title="SniffPath",
        version=__version__,
        description="Feature database and inspection planning for tracer-gas sniffing of hydrogen piping. Lengths in mm.",
        lifespan=lifespan,
        docs_url=None,  # /docs and /redoc are served with local assets (server.routers.pages)
        redoc_url=None,
    )
    app.state.settings = settings
    app.state.database = database
    install_error_handlers(app)
    install_hardening(app, settings, database)  # access control, limits, CORS, health (docs/hardening.md)
    api = APIRouter(prefix="/api")
    for router in API_ROUTERS:
        api.include_router(router)
    app.include_router(api)
    install_pages(app)
    install_viewer(app)
    return app

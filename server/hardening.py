"""Deployment hardening of the app, in one call: :func:`install_hardening`.

- access control for every request (:mod:`server.security`);
- body size, count and time limits (:mod:`server.limits`);
- CORS only when ``SNIFFPATH_CORS_ORIGINS`` names origins (closed by default: no
  CORS middleware, so browsers refuse cross-site reads);
- a last-resort exception handler: a real bug is logged with an id and answered
  with a 500 in the server's error shape, without internals;
- ``GET /api/health`` and the admin ``/api/tokens`` routes.

Middleware order, outermost first: CORS, timeout, access control, body limits,
then the routes; so a refusal of any of them still carries CORS headers, and an
unauthenticated upload is refused before its body is read.
"""

from __future__ import annotations

import logging
import uuid

from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse

from db.engine import Database
from server import health
from server.limits import BodyLimitMiddleware, TimeoutMiddleware
from server.routers import tokens
from server.security import AccessControlMiddleware
from sniffpath.settings import Settings

log = logging.getLogger("sniffpath.server")


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    # Bad input never gets here (it is a 4xx from the handlers of server.errors);
    # this is a bug: log it with an id the user can quote, and say nothing internal.
    incident = uuid.uuid4().hex[:12]
    log.error("unexpected error %s in %s %s", incident, request.method, request.url.path, exc_info=exc)
    message = f"internal error (incident {incident}); it has been logged, nothing was changed"
    return JSONResponse({"detail": [{"path": "", "message": message}]}, status_code=500)


def install_hardening(app: FastAPI, settings: Settings, database: Database | None) -> None:
    """Add the middleware, the generic exception handler and the health and token routes to ``app``."""
    app.add_exception_handler(Exception, _unexpected)
    # add_middleware puts each new one outside the ones before it: innermost first.
    app.add_middleware(BodyLimitMiddleware, settings=settings)
    app.add_middleware(AccessControlMiddleware, settings=settings, database=database)
    app.add_middleware(TimeoutMiddleware, settings=settings)
    origins = settings.origins()
    if origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=origins,
            allow_methods=["GET", "POST", "PUT", "PATCH", "DELETE"],
            allow_headers=["Authorization", "Content-Type"],
        )
    app.include_router(health.router, prefix="/api")
    app.include_router(tokens.router, prefix="/api")

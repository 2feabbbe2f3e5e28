"""``GET /api/health``: 200 when the database answers and its schema is at the newest migration, else 503.

Open (no token), cheap (one ``SELECT`` of Alembic's version table), and what the
compose file's healthcheck and a load balancer call. The body says why it is
unhealthy, so a 503 in a log is enough to act on.
"""

from __future__ import annotations

from typing import Any, Literal

from alembic.runtime.migration import MigrationContext
from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.exc import SQLAlchemyError

from db.engine import Database
from db.migrate import head_revision
from sniffpath import __version__

router = APIRouter(tags=["health"])


class HealthPublic(BaseModel):
    """The server's state: ``ok`` only if the database is reachable and migrated to ``head``."""

    status: Literal["ok", "unavailable"]
    database: Literal["ok", "unreachable", "not migrated"]
    revision: str | None
    head: str
    version: str
    message: str


def health_of(database: Database) -> HealthPublic:
    """Check ``database``: reachable, and at the newest revision."""
    head = head_revision()
    try:
        with database.engine.connect() as conn:
            revision = MigrationContext.configure(conn).get_current_revision()
    except SQLAlchemyError as exc:
        cause = getattr(exc, "orig", None) or exc  # the driver's own message says most
        reason = (str(cause).splitlines() or ["database error"])[0]
        return HealthPublic(
            status="unavailable", database="unreachable", revision=None, head=head, version=__version__, message=reason
        )
    if revision != head:
        message = f"schema at {revision or 'no revision'}, not {head}; run `sniffpath db upgrade`"
        return HealthPublic(
            status="unavailable", database="not migrated", revision=revision, head=head, version=__version__, message=message
        )
    return HealthPublic(status="ok", database="ok", revision=revision, head=head, version=__version__, message="ready")


@router.get(
    "/health",
    response_model=HealthPublic,
    responses={503: {"model": HealthPublic, "description": "Database unreachable or not migrated to head."}},
)
def health(request: Request) -> Any:
    """Health of the server and its database (200 ok, 503 unavailable)."""
    result = health_of(request.app.state.database)
    if result.status != "ok":
        return JSONResponse(result.model_dump(), status_code=503)
    return result

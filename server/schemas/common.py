"""Bodies shared by every resource: the problem list of an error response."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Path
from pydantic import BaseModel, ConfigDict, Field

MAX_INT = 2**31 - 1
"""Ids and versions are 32-bit integers in the database; larger numbers cannot exist."""

NAME_PATTERN = r"^[^\x00-\x1f\x7f]+$"
"""Names and ids: no control characters (PostgreSQL refuses NUL; nobody means a tab in a part number)."""

RowId = Annotated[int, Path(ge=1, le=MAX_INT, description="Database id.")]
Version = Annotated[int, Field(ge=1, le=MAX_INT, description="The version this change is based on (from the last GET).")]

API_UNITS = "mm"
"""Length unit of every API body."""


class StrictBody(BaseModel):
    """A request body that refuses unknown fields (typos should not pass silently)."""

    model_config = ConfigDict(extra="forbid")


class ProblemOut(BaseModel):
    """One problem: where (a field path such as ``sealing_features[0].params.radius``) and why."""

    path: str
    message: str


class ErrorBody(BaseModel):
    """The body of every 4xx answer."""

    detail: list[ProblemOut]


ERROR_RESPONSES: dict[int | str, dict[str, Any]] = {
    401: {"model": ErrorBody, "description": "Missing or unknown API token."},
    403: {"model": ErrorBody, "description": "The token's role may not write."},
    404: {"model": ErrorBody, "description": "No such resource."},
    409: {"model": ErrorBody, "description": "Name taken, stale version, or in use by stored layouts/plans; nothing changed."},
    422: {"model": ErrorBody, "description": "Invalid input; each problem names the field path."},
}

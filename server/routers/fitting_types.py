"""``/api/fitting-types``: the fitting-type registry with its product data."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request, Response, status

from db import fitting_types as repo
from server.deps import DatabaseDep, EditorDep
from server.schemas.common import ERROR_RESPONSES, MAX_INT, RowId
from server.schemas.fitting_types import (
    FittingTypeCreate,
    FittingTypePublic,
    FittingTypeSummaryPublic,
    FittingTypeUpdate,
    apply_update,
    fitting_type_from_create,
    fitting_type_public,
    summary_public,
)

router = APIRouter(prefix="/fitting-types", tags=["fitting types"], responses=ERROR_RESPONSES)

VersionQuery = Annotated[int, Query(ge=1, le=MAX_INT, description="The version the deletion is based on (from the last GET).")]


def public(request: Request, stored: repo.StoredFittingType) -> FittingTypePublic:
    """The API form, with the mesh URL of this server."""
    return fitting_type_public(stored, str(request.url_for("get_mesh", type_id=stored.id)))


@router.get("")
def list_fitting_types(db: DatabaseDep, name: str | None = None) -> list[FittingTypeSummaryPublic]:
    """All fitting types (registry data), sorted by name; ``?name=`` filters to one."""
    return [summary_public(s) for s in repo.list_fitting_types(db) if name is None or s.name == name]


@router.post("", status_code=status.HTTP_201_CREATED)
def create_fitting_type(body: FittingTypeCreate, db: DatabaseDep, _: EditorDep, request: Request) -> FittingTypePublic:
    """Create a fitting type (version 1)."""
    return public(request, repo.create_fitting_type(db, fitting_type_from_create(body)))


@router.get("/{type_id}")
def get_fitting_type(type_id: RowId, db: DatabaseDep, request: Request) -> FittingTypePublic:
    """One fitting type with ports, body and sealing features (mm)."""
    return public(request, repo.get_fitting_type(db, type_id))


@router.patch("/{type_id}")
def update_fitting_type(
    type_id: RowId, body: FittingTypeUpdate, db: DatabaseDep, _: EditorDep, request: Request
) -> FittingTypePublic:
    """Change a fitting type; refused with 409 if ``version`` is not the stored one."""
    return public(request, repo.update_fitting_type(db, type_id, body.version, lambda current: apply_update(current, body)))


@router.delete("/{type_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_fitting_type(type_id: RowId, version: VersionQuery, db: DatabaseDep, _: EditorDep) -> Response:
    """Delete a fitting type; 409 naming them if stored layouts or plans use it."""
    repo.delete_fitting_type(db, type_id, version)
    return Response(status_code=status.HTTP_204_NO_CONTENT)

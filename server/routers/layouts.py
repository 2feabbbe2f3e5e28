"""``/api/layouts``: upload (JSON or YAML, multipart ``file`` or the raw body), list, get and delete stored layouts.

An upload is parsed and validated as ``sniffpath.layout/1`` (:func:`planner.layout_io.load_layout_bytes`)
and its fitting types are checked against the feature database; every problem is a
422 naming the field path (``components[3].axis``). The stored document is the
validated layout in file form, in the file's own units.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response, UploadFile, status
from starlette.datastructures import UploadFile as StarletteUploadFile

from db import documents as repo
from planner.errors import InputError, Problem
from planner.layout_io import MAX_LAYOUT_BYTES, load_layout_bytes
from planner.model import check_fitting_types, resolve_layout
from server.deps import DatabaseDep, PlannerDep
from server.schemas.common import ERROR_RESPONSES, RowId
from server.schemas.layouts import LayoutPublic, LayoutSummaryPublic, layout_public, layout_summary
from web.catalog import catalog_of

router = APIRouter(prefix="/layouts", tags=["layouts"], responses=ERROR_RESPONSES)

_UPLOAD_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {
            "multipart/form-data": {
                "schema": {"type": "object", "properties": {"file": {"type": "string", "format": "binary"}}, "required": ["file"]}
            },
            "application/json": {"schema": {"type": "object", "description": "a sniffpath.layout/1 document"}},
            "application/yaml": {"schema": {"type": "string", "description": "a sniffpath.layout/1 document in YAML"}},
        },
    }
}


async def _upload(request: Request) -> tuple[bytes, str | None]:
    """The uploaded bytes and a file name (for JSON/YAML detection): multipart ``file`` or the raw body."""
    content_type = request.headers.get("content-type", "")
    if content_type.startswith("multipart/form-data"):
        form = await request.form(max_files=1, max_fields=10)
        file = form.get("file")
        if not isinstance(file, StarletteUploadFile | UploadFile):
            raise InputError([Problem("file", "a multipart upload needs a 'file' part with the layout")])
        data = await file.read(MAX_LAYOUT_BYTES + 1)
        return data, file.filename
    data = await request.body()
    kind = content_type.split(";")[0].strip().lower()
    name = "upload.json" if kind.endswith("json") else "upload.yaml" if "yaml" in kind else None
    return data, name


@router.post("", status_code=status.HTTP_201_CREATED, openapi_extra=_UPLOAD_BODY)
async def upload_layout(
    request: Request,
    db: DatabaseDep,
    _: PlannerDep,
    name: Annotated[str | None, Query(max_length=200, description="Stored name (default: the layout's own name)")] = None,
) -> LayoutPublic:
    """Validate and store a layout file (JSON or YAML, as a multipart ``file`` or the raw request body)."""
    data, filename = await _upload(request)
    if not data.strip():
        raise InputError([Problem("file", "the upload is empty")])
    layout_file = load_layout_bytes(data, filename)
    check_fitting_types(resolve_layout(layout_file), catalog_of(db))
    document = layout_file.model_dump(mode="json", exclude_none=True)
    return layout_public(repo.create_layout(db, name or layout_file.name, document))


@router.get("")
def list_layouts(db: DatabaseDep) -> list[LayoutSummaryPublic]:
    """All stored layouts, oldest first (without their documents)."""
    return [layout_summary(s) for s in repo.list_layouts(db)]


@router.get("/{layout_id}")
def get_layout(layout_id: RowId, db: DatabaseDep) -> LayoutPublic:
    """One stored layout with its document."""
    return layout_public(repo.get_layout(db, layout_id))


@router.delete("/{layout_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_layout(layout_id: RowId, db: DatabaseDep, _: PlannerDep) -> Response:
    """Delete a stored layout (plans made from it keep their own copy)."""
    repo.delete_layout(db, layout_id)
    return Response(status_code=status.HTTP_204_NO_CONTENT)

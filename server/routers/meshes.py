"""``/api/fitting-types/{type_id}/mesh``: a fitting type's body as an uploaded STL, OBJ or GLB mesh.

An upload must load with trimesh and be watertight, and every sealing feature must
lie inside its bounds; otherwise it is refused with the reason (422, path ``file``
or the feature's) and nothing changes. A mesh replaces a parametric body.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated

from fastapi import APIRouter, File, Form, Query, Request, Response, UploadFile, status
from fastapi.exceptions import HTTPException

from db import fitting_types as repo
from db.errors import NotFoundError
from db.mesh import DEFAULT_MESH_UNITS, mesh_in_metres
from planner.catalog import FittingType, MeshBody
from server.deps import DatabaseDep, EditorDep, SettingsDep
from server.routers.fitting_types import public
from server.schemas.common import ERROR_RESPONSES, MAX_INT, RowId
from server.schemas.fitting_types import FittingTypePublic
from server.schemas.meshes import MEDIA_TYPES, MeshFormat, MeshUnits, mesh_format

router = APIRouter(prefix="/fitting-types/{type_id}/mesh", tags=["meshes"], responses=ERROR_RESPONSES)


@router.get("", name="get_mesh", response_class=Response, responses={200: {"content": {t: {} for t in MEDIA_TYPES.values()}}})
def get_mesh(type_id: RowId, db: DatabaseDep) -> Response:
    """The mesh file (metres, component frame)."""
    stored = repo.get_fitting_type(db, type_id)
    body = stored.fitting_type.body
    if not isinstance(body, MeshBody):
        raise NotFoundError(f"mesh of fitting type {stored.fitting_type.name!r}; its body is", "parametric" if body else "none")
    filename = f"fitting-type-{type_id}.{body.file_format}"
    return Response(
        body.data,
        media_type=MEDIA_TYPES[body.file_format],
        headers={
            "Content-Disposition": f'attachment; filename="{filename}"',
            "ETag": f'"{stored.mesh.sha256 if stored.mesh else ""}"',
        },
    )


@router.put("")
def upload_mesh(
    type_id: RowId,
    file: Annotated[UploadFile, File(description="STL, OBJ or GLB file.")],
    version: Annotated[int, Form(ge=1, le=MAX_INT, description="The fitting type's version this upload is based on.")],
    db: DatabaseDep,
    settings: SettingsDep,
    _: EditorDep,
    request: Request,
    format: Annotated[MeshFormat | None, Form(description="Mesh format; default: the file name's extension.")] = None,
    units: Annotated[MeshUnits | None, Form(description="Length unit of the file; default mm for STL/OBJ, m for GLB.")] = None,
) -> FittingTypePublic:
    """Store a mesh as the fitting type's body (replacing any body)."""
    file_format = mesh_format(file.filename, format)
    data = file.file.read(settings.max_mesh_bytes + 1)
    if len(data) > settings.max_mesh_bytes:
        raise HTTPException(
            status.HTTP_413_CONTENT_TOO_LARGE,
            detail=[{"path": "file", "message": f"larger than the limit of {settings.max_mesh_bytes} bytes"}],
        )
    metres = mesh_in_metres(data, file_format, units or DEFAULT_MESH_UNITS[file_format])

    def change(current: FittingType) -> FittingType:
        return dataclasses.replace(current, body=MeshBody(file_format, metres))

    return public(request, repo.update_fitting_type(db, type_id, version, change))


@router.delete("", status_code=status.HTTP_204_NO_CONTENT)
def delete_mesh(
    type_id: RowId,
    version: Annotated[int, Query(ge=1, le=MAX_INT, description="The fitting type's version.")],
    db: DatabaseDep,
    _: EditorDep,
) -> Response:
    """Remove the mesh (the fitting type is left without a body)."""

    def change(current: FittingType) -> FittingType:
        if not isinstance(current.body, MeshBody):
            raise NotFoundError(f"mesh of fitting type {current.name!r}", type_id)
        return dataclasses.replace(current, body=None)

    repo.update_fitting_type(db, type_id, version, change)
    return Response(status_code=status.HTTP_204_NO_CONTENT)

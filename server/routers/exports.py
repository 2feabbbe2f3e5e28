"""``POST /api/exports/{format}``: a plan JSON body in, the exported file out.

The router's own prefix is ``/exports``; :mod:`server.app` mounts it under ``/api``.
Fitting bodies for ``glb`` come from the app's database (``app.state.database``)
when it has one, else from the built-in seed catalogue.

The body is a ``sniffpath.plan/1`` document; the response is the file with its
media type and a ``Content-Disposition: attachment`` name built from the layout
name. Query parameters mirror :func:`planner.exports.export_plan` (``frame``,
``units``, ``base``, ``tool_offset``, ``acceleration``, ``blend_radius``). The ROS
formats' speed sidecar is a second request with ``part=sidecar``.

Errors have the server's one shape, ``{"detail": [{"path": ..., "message": ...}]}``
(as ``server/errors.py`` renders an InputError): 404 for an unknown format, listing
the known ones; 422 for a bad plan or option, with the field path.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body, Depends, HTTPException, Path, Query, Request
from fastapi.responses import Response

from planner.catalog import FeatureCatalog
from planner.errors import InputError, Problem
from planner.exports import FORMATS, ExportResult, export_plan
from planner.plan import plan_from_dict

router = APIRouter(prefix="/exports", tags=["exports"])

UrPose = Annotated[
    str | None,
    Query(description="x,y,z,rx,ry,rz in metres and radians (UR pose); urscript only", examples=["0.5,0,0,0,0,1.5708"]),
]


def _ur_pose(text: str | None, name: str) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError([Problem(name, f"expected x,y,z,rx,ry,rz (numbers), got {text!r}")]) from None
    return values


def _filename(layout_name: str, suffix: str) -> str:
    stem = re.sub(r"[^a-z0-9]+", "-", layout_name.lower()).strip("-")[:60] or "sniffpath-plan"
    return f"{stem}{suffix}"


def _catalog(request: Request) -> FeatureCatalog | None:
    """The database's catalogue if the app has a database; None means the built-in one."""
    database = getattr(request.app.state, "database", None)
    if database is None:
        return None
    from db.catalog import DatabaseCatalog

    return DatabaseCatalog(database.read_sessions)


CatalogDep = Annotated[FeatureCatalog | None, Depends(_catalog)]


def _unprocessable(exc: InputError) -> HTTPException:
    return HTTPException(status_code=422, detail=exc.as_dicts())


@dataclass(frozen=True)
class ExportQuery:
    """The export options, declared once for both export routes (this one and a stored plan's download)."""

    frame: str
    units: Literal["m", "mm"]
    base: str | None
    tool_offset: str | None
    acceleration: float | None
    blend_radius: float
    part: Literal["main", "sidecar"]


def export_query(
    frame: Annotated[str, Query(description="'world' or a component id of the plan's layout")] = "world",
    units: Annotated[Literal["m", "mm"], Query(description="csv only")] = "m",
    base: UrPose = None,
    tool_offset: UrPose = None,
    acceleration: Annotated[float | None, Query(gt=0, description="urscript: movel a, m/s^2")] = None,
    blend_radius: Annotated[float, Query(ge=0, description="urscript: movel r, m")] = 0.0,
    part: Annotated[Literal["main", "sidecar"], Query(description="ROS formats: 'sidecar' returns the per-pose speeds")] = "main",
) -> ExportQuery:
    return ExportQuery(frame, units, base, tool_offset, acceleration, blend_radius, part)


ExportQueryDep = Annotated[ExportQuery, Depends(export_query)]


@router.post(
    "/{format}",
    summary="Export a plan",
    response_class=Response,
    responses={
        200: {"description": "The exported file", "content": {"application/octet-stream": {}}},
        404: {"description": "Unknown format"},
        422: {"description": "Bad plan or option, with the field paths"},
    },
)
def export(
    fmt: Annotated[str, Path(alias="format", description="one of " + ", ".join(FORMATS))],
    plan: Annotated[dict[str, Any], Body(description="A sniffpath.plan/1 document")],
    catalog: CatalogDep,
    query: ExportQueryDep,
) -> Response:
    """Export the plan in the body as ``fmt`` (one of :data:`planner.exports.FORMATS`)."""
    return render(fmt, plan, catalog, query)


def render(fmt: str, plan: dict[str, Any], catalog: FeatureCatalog | None, query: ExportQuery) -> Response:
    """The export response of a plan document: the file, or 404/422 naming what was wrong."""
    if fmt not in FORMATS:
        message = f"unknown export format {fmt!r}; known: {', '.join(FORMATS)}"
        raise HTTPException(status_code=404, detail=[{"path": "format", "message": message}])
    try:
        parsed = plan_from_dict(plan, "body")
        extra: dict[str, Any] = {}
        if fmt == "glb":
            extra = {"catalog": catalog}
        if fmt == "urscript":
            extra = {"acceleration_m_s2": query.acceleration, "blend_radius_m": query.blend_radius}
        result: ExportResult = export_plan(
            parsed,
            fmt,
            frame=query.frame,
            units=query.units,
            base=_ur_pose(query.base, "base"),
            tool_offset=_ur_pose(query.tool_offset, "tool_offset"),
            **extra,
        )
    except InputError as exc:
        raise _unprocessable(exc) from None
    if query.part == "sidecar":
        if result.sidecar is None or result.sidecar_suffix is None:
            raise HTTPException(status_code=404, detail=[{"path": "part", "message": f"format {fmt} has no sidecar"}])
        body, media_type, suffix = result.sidecar, result.sidecar_media_type or "application/yaml", result.sidecar_suffix
        suffix = result.filename_suffix.rsplit(".", 1)[0] + suffix
    else:
        body, media_type, suffix = result.data, result.media_type, result.filename_suffix
    name = _filename(parsed.layout_name, suffix)
    return Response(content=body, media_type=media_type, headers={"Content-Disposition": f'attachment; filename="{name}"'})

"""Fitting-type bodies (registry data, parametric body, sealing features), lengths in millimetres.

Meshes are uploaded separately (``PUT .../mesh``); a fitting type's public body
shows a mesh's metadata, not its bytes.
"""

from __future__ import annotations

import dataclasses
from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field

from db.mesh import MeshInfo
from db.records import FittingTypeSummary, StoredFittingType
from planner.catalog import BodySection, FittingType, ParametricBody, Port, SealingFeature
from planner.catalog_file import ParametricBodyIn, PortIn, SealingFeatureIn
from planner.errors import InputError, Problem
from planner.layout import FiniteFloat
from server.schemas.common import API_UNITS, NAME_PATTERN, StrictBody, Version
from server.schemas.sealing_features import SealingFeatureOut, feature_out, sealing_feature
from sniffpath.conventions import length_from_m, m_from_length

FittingKind = Literal["union", "elbow", "tee", "cross", "reducer", "valve", "other"]
Name = Annotated[str, Field(min_length=1, max_length=200, pattern=NAME_PATTERN)]
TubeOd = Annotated[FiniteFloat, Field(gt=0, description="Tube outer diameter, mm.")]


class FittingTypeCreate(StrictBody):
    """A new fitting type (lengths in mm, component frame: main tube axis along +x)."""

    name: Name
    manufacturer: str = ""
    kind: FittingKind
    tube_od: TubeOd
    approximate: bool = Field(False, description="True if the dimensions are not from the manufacturer's drawing.")
    notes: str = ""
    ports: list[PortIn] = Field(default_factory=list)
    body: ParametricBodyIn | None = Field(None, description="Parametric body; upload a mesh with PUT .../mesh instead.")
    sealing_features: list[SealingFeatureIn] = Field(default_factory=list)


class FittingTypeUpdate(StrictBody):
    """Changes to a fitting type: omitted fields stay; ``body: null`` removes the body; lists replace."""

    version: Version
    name: Name | None = None
    manufacturer: str | None = None
    kind: FittingKind | None = None
    tube_od: TubeOd | None = None
    approximate: bool | None = None
    notes: str | None = None
    ports: list[PortIn] | None = None
    body: ParametricBodyIn | None = None
    sealing_features: list[SealingFeatureIn] | None = None


class PortOut(BaseModel):
    name: str
    position: list[float]
    direction: list[float]


class SectionOut(BaseModel):
    shape: str
    start: list[float]
    end: list[float]
    radius: float


class ParametricBodyOut(BaseModel):
    kind: Literal["parametric"] = "parametric"
    sections: list[SectionOut]


class MeshBodyOut(BaseModel):
    """A stored mesh: its bytes are at ``url``."""

    kind: Literal["mesh"] = "mesh"
    format: str
    size_bytes: int
    sha256: str
    bounds: list[list[float]] = Field(description="[[min x, y, z], [max x, y, z]] in mm.")
    url: str


class FittingTypePublic(BaseModel):
    """A stored fitting type."""

    id: int
    version: int
    created_at: datetime
    updated_at: datetime
    units: Literal["mm"] = "mm"
    name: str
    manufacturer: str
    kind: str
    tube_od: float
    approximate: bool
    notes: str
    ports: list[PortOut]
    body: ParametricBodyOut | MeshBodyOut | None
    sealing_features: list[SealingFeatureOut]


class FittingTypeSummaryPublic(BaseModel):
    """A line of the fitting-type list."""

    id: int
    version: int
    name: str
    manufacturer: str
    kind: str
    tube_od: float
    approximate: bool
    body_kind: str | None
    n_sealing_features: int
    updated_at: datetime


def _mm(v: tuple[float, float, float] | list[float]) -> list[float]:
    return [round(float(x), 9) for x in length_from_m(v, API_UNITS)]


def _m(v: list[float]) -> tuple[float, float, float]:
    a = m_from_length(v, API_UNITS)
    return (float(a[0]), float(a[1]), float(a[2]))


def ports_from(ports: list[PortIn]) -> tuple[Port, ...]:
    return tuple(Port(p.name, _m(p.position), (p.direction[0], p.direction[1], p.direction[2])) for p in ports)


def body_from(body: ParametricBodyIn | None) -> ParametricBody | None:
    if body is None:
        return None
    return ParametricBody(
        tuple(BodySection(s.shape, _m(s.start), _m(s.end), float(m_from_length(s.radius, API_UNITS))) for s in body.sections)
    )


def features_from(features: list[SealingFeatureIn]) -> tuple[SealingFeature, ...]:
    """Core features; all primitive problems at once, at ``sealing_features[k].params.<name>``."""
    out: list[SealingFeature] = []
    problems: list[Problem] = []
    for k, f in enumerate(features):
        try:
            out.append(sealing_feature(f.id, f.kind, f.params, f.leak_share, f.label, f"sealing_features[{k}]."))
        except InputError as exc:
            problems += exc.problems
    if problems:
        raise InputError(problems)
    return tuple(out)


def fitting_type_from_create(body: FittingTypeCreate) -> FittingType:
    """The core fitting type (metres) of a create body."""
    return FittingType(
        name=body.name,
        kind=body.kind,
        tube_od_m=float(m_from_length(body.tube_od, API_UNITS)),
        manufacturer=body.manufacturer,
        ports=ports_from(body.ports),
        body=body_from(body.body),
        sealing_features=features_from(body.sealing_features),
        approximate=body.approximate,
        notes=body.notes,
    )


def apply_update(current: FittingType, body: FittingTypeUpdate) -> FittingType:
    """``current`` with the fields ``body`` sets; untouched fields keep their exact stored values."""
    sent = body.model_fields_set
    changes: dict[str, Any] = {}
    for field in ("name", "manufacturer", "kind", "approximate", "notes"):
        value = getattr(body, field)
        if field in sent and value is not None:
            changes[field] = value
    if "tube_od" in sent and body.tube_od is not None:
        changes["tube_od_m"] = float(m_from_length(body.tube_od, API_UNITS))
    if "ports" in sent and body.ports is not None:
        changes["ports"] = ports_from(body.ports)
    if "body" in sent:
        changes["body"] = body_from(body.body)
    if "sealing_features" in sent and body.sealing_features is not None:
        changes["sealing_features"] = features_from(body.sealing_features)
    return dataclasses.replace(current, **changes)


def _body_out(ft: FittingType, mesh: MeshInfo | None, url: str) -> ParametricBodyOut | MeshBodyOut | None:
    if isinstance(ft.body, ParametricBody):
        return ParametricBodyOut(
            sections=[
                SectionOut(
                    shape=s.shape, start=_mm(s.start_m), end=_mm(s.end_m), radius=float(length_from_m(s.radius_m, API_UNITS))
                )
                for s in ft.body.sections
            ]
        )
    if mesh is not None:
        return MeshBodyOut(
            format=mesh.file_format,
            size_bytes=mesh.size_bytes,
            sha256=mesh.sha256,
            bounds=[_mm(mesh.bounds_m[0]), _mm(mesh.bounds_m[1])],
            url=url,
        )
    return None


def fitting_type_public(stored: StoredFittingType, mesh_url: str) -> FittingTypePublic:
    """The API form of a stored fitting type."""
    ft = stored.fitting_type
    return FittingTypePublic(
        id=stored.id,
        version=stored.version,
        created_at=stored.created_at,
        updated_at=stored.updated_at,
        name=ft.name,
        manufacturer=ft.manufacturer,
        kind=ft.kind,
        tube_od=float(length_from_m(ft.tube_od_m, API_UNITS)),
        approximate=ft.approximate,
        notes=ft.notes,
        ports=[PortOut(name=p.name, position=_mm(p.position_m), direction=list(p.direction)) for p in ft.ports],
        body=_body_out(ft, stored.mesh, mesh_url),
        sealing_features=[feature_out(f) for f in ft.sealing_features],
    )


def summary_public(s: FittingTypeSummary) -> FittingTypeSummaryPublic:
    """The API form of a list line."""
    return FittingTypeSummaryPublic(
        id=s.id,
        version=s.version,
        name=s.name,
        manufacturer=s.manufacturer,
        kind=s.kind,
        tube_od=float(length_from_m(s.tube_od_m, API_UNITS)),
        approximate=s.approximate,
        body_kind=s.body_kind,
        n_sealing_features=s.n_sealing_features,
        updated_at=s.updated_at,
    )

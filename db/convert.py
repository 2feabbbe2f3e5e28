"""Rows <-> core objects: the only place that knows how a FittingType is spread over tables.

Stored primitive parameters are metres; reading them goes through
:func:`planner.catalog.primitive_from`, so a row that no longer validates fails
loudly instead of reaching the planner.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from db.mesh import MeshInfo
from db.models import BodyRow, FittingTypeRow, PortRow, SealingFeatureRow, SensorProfileRow
from planner.catalog import BodySection, FittingType, MeshBody, ParametricBody, Port, SealingFeature, primitive_from
from simulator.sensor import SensorProfile


def vec3(values: Any) -> tuple[float, float, float]:
    """A stored JSON vector as a float triple."""
    return (float(values[0]), float(values[1]), float(values[2]))


def _section_to_json(s: BodySection) -> dict[str, Any]:
    return {"shape": s.shape, "start_m": list(s.start_m), "end_m": list(s.end_m), "radius_m": s.radius_m}


def _section_from_json(d: dict[str, Any]) -> BodySection:
    return BodySection(str(d["shape"]), vec3(d["start_m"]), vec3(d["end_m"]), float(d["radius_m"]))


def body_from_row(row: BodyRow | None) -> ParametricBody | MeshBody | None:
    """The core body of a body row (mesh bytes are loaded)."""
    if row is None:
        return None
    if row.kind == "parametric":
        return ParametricBody(tuple(_section_from_json(d) for d in row.sections or []))
    assert row.mesh_format is not None and row.mesh_data is not None, f"mesh body row of type {row.fitting_type_id} without data"
    return MeshBody(row.mesh_format, bytes(row.mesh_data))


def mesh_info_from_row(row: BodyRow | None) -> MeshInfo | None:
    """What the API shows of a stored mesh, or None if the body is not a mesh."""
    if row is None or row.kind != "mesh" or row.mesh_bounds_m is None:
        return None
    lo, hi = row.mesh_bounds_m
    return MeshInfo(
        file_format=row.mesh_format or "",
        size_bytes=len(row.mesh_data or b""),
        sha256=row.mesh_sha256 or "",
        bounds_m=(vec3(lo), vec3(hi)),
    )


def fitting_type_from_row(row: FittingTypeRow) -> FittingType:
    """The core :class:`FittingType` of a registry row and its product data."""
    return FittingType(
        name=row.name,
        kind=row.kind,
        tube_od_m=row.tube_od_m,
        manufacturer=row.manufacturer,
        ports=tuple(Port(p.name, vec3(p.position_m), vec3(p.direction)) for p in row.ports),
        body=body_from_row(row.body),
        sealing_features=tuple(
            SealingFeature(f.feature_id, primitive_from(f.kind, f.params, "m"), f.leak_share, f.label)
            for f in row.sealing_features
        ),
        approximate=row.approximate,
        notes=row.notes,
    )


def write_fitting_type(session: Session, row: FittingTypeRow, ft: FittingType, mesh: MeshInfo | None) -> None:
    """Make ``row`` and its children describe ``ft`` (``mesh`` describes ``ft.body`` if it is a mesh).

    Children are replaced, flushing the deletes first: SQLAlchemy inserts before it
    deletes within a flush, which would trip the (type, name) unique constraints.
    """
    row.name = ft.name
    row.manufacturer = ft.manufacturer
    row.kind = ft.kind
    row.tube_od_m = float(ft.tube_od_m)
    row.approximate = ft.approximate
    row.notes = ft.notes
    body_changed = body_from_row(row.body) != ft.body
    row.ports.clear()
    row.sealing_features.clear()
    if body_changed:
        row.body = None
    session.flush()
    row.ports.extend(
        PortRow(ordinal=i, name=p.name, position_m=list(p.position_m), direction=list(p.direction))
        for i, p in enumerate(ft.ports)
    )
    row.sealing_features.extend(
        SealingFeatureRow(
            ordinal=k,
            feature_id=f.id,
            kind=f.primitive.kind,
            params=f.primitive.to_params("m"),
            leak_share=float(f.leak_share),
            label=f.label,
        )
        for k, f in enumerate(ft.sealing_features)
    )
    if body_changed:
        row.body = _body_row(ft.body, mesh)


def _body_row(body: ParametricBody | MeshBody | None, mesh: MeshInfo | None) -> BodyRow | None:
    if body is None:
        return None
    if isinstance(body, ParametricBody):
        return BodyRow(kind="parametric", sections=[_section_to_json(s) for s in body.sections])
    assert mesh is not None, "a mesh body needs its MeshInfo"
    return BodyRow(
        kind="mesh",
        mesh_format=body.file_format,
        mesh_data=body.data,
        mesh_sha256=mesh.sha256,
        mesh_bounds_m=[list(mesh.bounds_m[0]), list(mesh.bounds_m[1])],
    )


def sensor_profile_from_row(row: SensorProfileRow) -> SensorProfile:
    """The core :class:`SensorProfile` of a row."""
    return SensorProfile(row.name, row.t90_s, row.delay_s, row.aspirated_flow_sccm, row.threshold_ppm, row.output_unit)


def write_sensor_profile(row: SensorProfileRow, profile: SensorProfile) -> None:
    """Make ``row`` describe ``profile``."""
    row.name = profile.name
    row.t90_s = float(profile.t90_s)
    row.delay_s = float(profile.delay_s)
    row.aspirated_flow_sccm = float(profile.aspirated_flow_sccm)
    row.threshold_ppm = float(profile.threshold_ppm)
    row.output_unit = profile.output_unit

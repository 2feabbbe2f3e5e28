"""The catalogue exchange file ``sniffpath.catalog/1``: a whole fitting library as one JSON file.

Labs share fitting libraries with it (``sniffpath db export`` / ``db import``), the
seed data is one, and :func:`catalog_from_file` turns one into an
:class:`planner.catalog.InMemoryCatalog`. Lengths are in the file's ``units``
("mm" default); everything is converted to metres once, here.
"""

from __future__ import annotations

import base64
import binascii
import json
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from planner.catalog import (
    FITTING_KINDS,
    BodySection,
    FittingType,
    InMemoryCatalog,
    MeshBody,
    ParametricBody,
    Port,
    SealingFeature,
    primitive_from,
)
from planner.errors import InputError, Problem, problems_from_validation_error
from planner.layout import FiniteFloat, Vec3, _unit
from simulator.sensor import SensorProfile
from sniffpath.conventions import length_from_m, m_from_length

CATALOG_FORMAT = "sniffpath.catalog/1"
MESH_FORMATS = ("stl", "obj", "glb")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PortIn(_Strict):
    name: Annotated[str, Field(min_length=1)]
    position: Vec3
    direction: Vec3

    @field_validator("direction")
    @classmethod
    def _unit_dir(cls, v: list[float]) -> list[float]:
        return _unit(v, "direction")


class SectionIn(_Strict):
    shape: Literal["cylinder", "hex"]
    start: Vec3
    end: Vec3
    radius: Annotated[FiniteFloat, Field(gt=0)] = Field(description="Cylinder radius, or half the width across flats of a hex.")


class ParametricBodyIn(_Strict):
    kind: Literal["parametric"]
    sections: list[SectionIn] = Field(min_length=1)


class MeshBodyIn(_Strict):
    kind: Literal["mesh"]
    format: Literal["stl", "obj", "glb"]
    data_base64: str

    @field_validator("data_base64")
    @classmethod
    def _b64(cls, v: str) -> str:
        try:
            base64.b64decode(v, validate=True)
        except (binascii.Error, ValueError):
            raise ValueError("not valid base64") from None
        return v


class SealingFeatureIn(_Strict):
    id: Annotated[str, Field(min_length=1, max_length=100)]
    kind: Annotated[str, Field(min_length=1)]
    label: str = ""
    leak_share: Annotated[FiniteFloat, Field(ge=0, le=1)] = 1.0
    params: dict[str, Any]


class FittingTypeIn(_Strict):
    name: Annotated[str, Field(min_length=1, max_length=200)]
    manufacturer: str = ""
    kind: Literal["union", "elbow", "tee", "cross", "reducer", "valve", "other"]
    tube_od: Annotated[FiniteFloat, Field(gt=0)]
    approximate: bool = False
    notes: str = ""
    ports: list[PortIn] = Field(default_factory=list)
    body: Annotated[ParametricBodyIn | MeshBodyIn, Field(discriminator="kind")] | None = None
    sealing_features: list[SealingFeatureIn] = Field(default_factory=list)

    @model_validator(mode="after")
    def _unique_feature_ids(self) -> FittingTypeIn:
        seen: set[str] = set()
        for f in self.sealing_features:
            if f.id in seen:
                raise ValueError(f"sealing feature id {f.id!r} is used twice")
            seen.add(f.id)
        return self


class SensorProfileIn(_Strict):
    name: Annotated[str, Field(min_length=1, max_length=100)]
    t90_s: Annotated[FiniteFloat, Field(ge=0)]
    delay_s: Annotated[FiniteFloat, Field(ge=0)]
    aspirated_flow_sccm: Annotated[FiniteFloat, Field(ge=0)]
    threshold_ppm: Annotated[FiniteFloat, Field(gt=0)]
    output_unit: str = "ppm"


class CatalogFile(_Strict):
    format: Literal["sniffpath.catalog/1"]
    units: Literal["mm", "m"] = "mm"
    fitting_types: list[FittingTypeIn] = Field(default_factory=list)
    sensor_profiles: list[SensorProfileIn] = Field(default_factory=list)


assert set(FITTING_KINDS) == {"union", "elbow", "tee", "cross", "reducer", "valve", "other"}


def _vec_m(v: list[float], units: str) -> tuple[float, float, float]:
    a = m_from_length(v, units)
    return (float(a[0]), float(a[1]), float(a[2]))


def fitting_type_from_in(ft: FittingTypeIn, units: str, path: str = "") -> FittingType:
    """Core :class:`FittingType` from its file form; InputError names the bad parameter."""
    features = []
    problems = []
    for k, f in enumerate(ft.sealing_features):
        try:
            prim = primitive_from(f.kind, f.params, units)
        except ValueError as exc:
            problems.append(Problem(f"{path}sealing_features[{k}].params", str(exc)))
            continue
        features.append(SealingFeature(f.id, prim, f.leak_share, f.label))
    if problems:
        raise InputError(problems)
    body: ParametricBody | MeshBody | None
    if isinstance(ft.body, ParametricBodyIn):
        body = ParametricBody(
            tuple(
                BodySection(s.shape, _vec_m(s.start, units), _vec_m(s.end, units), float(m_from_length(s.radius, units)))
                for s in ft.body.sections
            )
        )
    elif isinstance(ft.body, MeshBodyIn):
        body = MeshBody(ft.body.format, base64.b64decode(ft.body.data_base64))
    else:
        body = None
    return FittingType(
        name=ft.name,
        kind=ft.kind,
        tube_od_m=float(m_from_length(ft.tube_od, units)),
        manufacturer=ft.manufacturer,
        ports=tuple(Port(p.name, _vec_m(p.position, units), (p.direction[0], p.direction[1], p.direction[2])) for p in ft.ports),
        body=body,
        sealing_features=tuple(features),
        approximate=ft.approximate,
        notes=ft.notes,
    )


def fitting_type_to_dict(ft: FittingType, units: str = "mm") -> dict[str, Any]:
    """The file form of a core :class:`FittingType`, lengths in ``units``."""

    def vec(v: tuple[float, float, float]) -> list[float]:
        return [round(float(x), 9) for x in length_from_m(v, units)]

    body: dict[str, Any] | None = None
    if isinstance(ft.body, ParametricBody):
        body = {
            "kind": "parametric",
            "sections": [
                {
                    "shape": s.shape,
                    "start": vec(s.start_m),
                    "end": vec(s.end_m),
                    "radius": float(length_from_m(s.radius_m, units)),
                }
                for s in ft.body.sections
            ],
        }
    elif isinstance(ft.body, MeshBody):
        body = {"kind": "mesh", "format": ft.body.file_format, "data_base64": base64.b64encode(ft.body.data).decode()}
    return {
        "name": ft.name,
        "manufacturer": ft.manufacturer,
        "kind": ft.kind,
        "tube_od": float(length_from_m(ft.tube_od_m, units)),
        "approximate": ft.approximate,
        "notes": ft.notes,
        "ports": [{"name": p.name, "position": vec(p.position_m), "direction": list(p.direction)} for p in ft.ports],
        "body": body,
        "sealing_features": [
            {
                "id": f.id,
                "kind": f.primitive.kind,
                "label": f.label,
                "leak_share": f.leak_share,
                "params": f.primitive.to_params(units),
            }
            for f in ft.sealing_features
        ],
    }


def sensor_profile_from_in(s: SensorProfileIn) -> SensorProfile:
    return SensorProfile(s.name, s.t90_s, s.delay_s, s.aspirated_flow_sccm, s.threshold_ppm, s.output_unit)


def sensor_profile_to_dict(s: SensorProfile) -> dict[str, Any]:
    return {
        "name": s.name,
        "t90_s": s.t90_s,
        "delay_s": s.delay_s,
        "aspirated_flow_sccm": s.aspirated_flow_sccm,
        "threshold_ppm": s.threshold_ppm,
        "output_unit": s.output_unit,
    }


def parse_catalog(data: Any, source: str | None = None) -> tuple[list[FittingType], list[SensorProfile]]:
    """Validate catalogue data (already parsed JSON) into core objects; all problems at once."""
    try:
        cat = CatalogFile.model_validate(data)
    except ValidationError as exc:
        raise InputError(problems_from_validation_error(exc, union_tags=frozenset({"parametric", "mesh"})), source) from None
    problems: list[Problem] = []
    fittings: list[FittingType] = []
    names: dict[str, int] = {}
    for i, ft in enumerate(cat.fitting_types):
        if ft.name in names:
            problems.append(
                Problem(f"fitting_types[{i}].name", f"duplicate name {ft.name!r} (first at fitting_types[{names[ft.name]}])")
            )
            continue
        names[ft.name] = i
        try:
            fittings.append(fitting_type_from_in(ft, cat.units, f"fitting_types[{i}]."))
        except InputError as exc:
            problems += exc.problems
    sensors = []
    snames: dict[str, int] = {}
    for i, s in enumerate(cat.sensor_profiles):
        if s.name in snames:
            problems.append(Problem(f"sensor_profiles[{i}].name", f"duplicate name {s.name!r}"))
            continue
        snames[s.name] = i
        sensors.append(sensor_profile_from_in(s))
    if problems:
        raise InputError(problems, source)
    return fittings, sensors


def catalog_to_dict(fittings: list[FittingType], sensors: list[SensorProfile], units: str = "mm") -> dict[str, Any]:
    return {
        "format": CATALOG_FORMAT,
        "units": units,
        "fitting_types": [fitting_type_to_dict(f, units) for f in fittings],
        "sensor_profiles": [sensor_profile_to_dict(s) for s in sensors],
    }


def catalog_from_file(path: str | Path) -> InMemoryCatalog:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError([Problem("", "no such file")], str(p)) from None
    except json.JSONDecodeError as exc:
        raise InputError([Problem("", f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}")], str(p)) from None
    fittings, sensors = parse_catalog(data, str(p))
    return InMemoryCatalog(fittings, sensors)


def seed_catalog_data() -> dict[str, Any]:
    """The seed catalogue shipped with SniffPath (HyLok 1/4 inch union, elbow, tee; the paper's sensors)."""
    text = resources.files("sniffpath.data").joinpath("seed_catalog.json").read_text(encoding="utf-8")
    data: dict[str, Any] = json.loads(text)
    return data


def builtin_catalog() -> InMemoryCatalog:
    """The seed catalogue as an in-memory catalog (no database needed)."""
    fittings, sensors = parse_catalog(seed_catalog_data(), "seed_catalog.json")
    return InMemoryCatalog(fittings, sensors)

"""Sealing-feature bodies: a generic primitive ``kind`` with typed ``params`` (millimetres)."""

from __future__ import annotations

import re
from typing import Annotated, Any

from pydantic import BaseModel, Field

from db.records import StoredFittingType
from planner.catalog import PRIMITIVE_KINDS, SealingFeature, primitive_from
from planner.errors import InputError, Problem
from planner.layout import FiniteFloat
from server.schemas.common import API_UNITS, NAME_PATTERN, StrictBody, Version

FeatureId = Annotated[str, Field(min_length=1, max_length=100, pattern=NAME_PATTERN)]
LeakShare = Annotated[FiniteFloat, Field(ge=0, le=1, description="Fraction of the fitting's leak assumed to leave here.")]
PRIMITIVE_PARAMS_DOC = "Primitive parameters in mm; a circle takes centre [x, y, z], radius > 0 and a unit axis [x, y, z]."

_PARAM_MESSAGE = re.compile(r"^(\w+): (.*)$", re.DOTALL)


class SealingFeatureCreate(StrictBody):
    """A new sealing feature; ``version`` is the fitting type's version the client read."""

    version: Version
    id: FeatureId
    kind: str = Field("circle", description=f"Primitive kind; known: {', '.join(sorted(PRIMITIVE_KINDS))}.")
    label: str = ""
    leak_share: LeakShare = 1.0
    params: dict[str, Any] = Field(description=PRIMITIVE_PARAMS_DOC)


class SealingFeatureUpdate(StrictBody):
    """Changes to a sealing feature; omitted fields stay as they are."""

    version: Version
    kind: str | None = None
    label: str | None = None
    leak_share: LeakShare | None = None
    params: dict[str, Any] | None = Field(None, description=PRIMITIVE_PARAMS_DOC)


class SealingFeaturePublic(BaseModel):
    """A stored sealing feature, with the fitting type's version after the last change."""

    id: str
    kind: str
    label: str
    leak_share: float
    params: dict[str, Any]
    fitting_type_id: int
    fitting_type_version: int


class SealingFeatureOut(BaseModel):
    """A sealing feature inside a fitting type's body."""

    id: str
    kind: str
    label: str
    leak_share: float
    params: dict[str, Any]


def primitive_problems(exc: ValueError, path: str) -> list[Problem]:
    """Split a primitive's ``"radius: must be > 0; axis: ..."`` message into problems at ``<path>params.<name>``."""
    problems = []
    for part in str(exc).split("; "):
        match = _PARAM_MESSAGE.match(part)
        if match is None:
            problems.append(Problem(f"{path}params", part))
        elif match.group(1) == "kind":
            problems.append(Problem(f"{path}kind", match.group(2)))
        else:
            problems.append(Problem(f"{path}params.{match.group(1)}", match.group(2)))
    return problems


def sealing_feature(
    feature_id: str, kind: str, params: dict[str, Any], leak_share: float, label: str, path: str = ""
) -> SealingFeature:
    """The core feature from API fields (mm); InputError at ``<path>params.<name>`` if the primitive is invalid."""
    try:
        primitive = primitive_from(kind, params, API_UNITS)
    except ValueError as exc:
        raise InputError(primitive_problems(exc, path)) from None
    return SealingFeature(feature_id, primitive, float(leak_share), label)


def feature_out(feature: SealingFeature) -> SealingFeatureOut:
    """The API form of a core feature."""
    return SealingFeatureOut(
        id=feature.id,
        kind=feature.primitive.kind,
        label=feature.label,
        leak_share=feature.leak_share,
        params=feature.primitive.to_params(API_UNITS),
    )


def feature_public(stored: StoredFittingType, feature_id: str) -> SealingFeaturePublic:
    """The API form of one feature of a stored fitting type."""
    out = feature_out(stored.fitting_type.feature(feature_id))
    return SealingFeaturePublic(**out.model_dump(), fitting_type_id=stored.id, fitting_type_version=stored.version)

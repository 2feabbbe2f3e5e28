"""Sensor-profile bodies (paper Table sensor_specs)."""

from __future__ import annotations

import dataclasses
from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, Field

from db.records import StoredSensorProfile
from planner.errors import InputError, Problem
from planner.layout import FiniteFloat
from server.schemas.common import NAME_PATTERN, StrictBody, Version
from simulator.sensor import SensorProfile

NonNegative = Annotated[FiniteFloat, Field(ge=0)]
Positive = Annotated[FiniteFloat, Field(gt=0)]
ProfileName = Annotated[str, Field(min_length=1, max_length=100, pattern=NAME_PATTERN)]


class SensorProfileCreate(StrictBody):
    """A new sensor profile: T90 and transport delay D in s, aspirated flow in sccm, threshold in ppm H2."""

    name: ProfileName
    t90_s: NonNegative
    delay_s: NonNegative
    aspirated_flow_sccm: NonNegative
    threshold_ppm: Positive
    output_unit: str = "ppm"


class SensorProfileUpdate(StrictBody):
    """Changes to a sensor profile; omitted fields stay as they are."""

    version: Version
    name: ProfileName | None = None
    t90_s: NonNegative | None = None
    delay_s: NonNegative | None = None
    aspirated_flow_sccm: NonNegative | None = None
    threshold_ppm: Positive | None = None
    output_unit: str | None = None


class SensorProfilePublic(BaseModel):
    """A stored sensor profile."""

    id: int
    version: int
    created_at: datetime
    updated_at: datetime
    name: str
    t90_s: float
    delay_s: float
    aspirated_flow_sccm: float
    threshold_ppm: float
    output_unit: str


def _checked(make: Any) -> SensorProfile:
    # SensorProfile checks its own invariants with ValueError("field: reason").
    try:
        profile: SensorProfile = make()
    except ValueError as exc:
        field, _, message = str(exc).partition(": ")
        raise InputError([Problem(field if message else "", message or str(exc))]) from None
    return profile


def profile_from_create(body: SensorProfileCreate) -> SensorProfile:
    """The core profile of a create body."""
    return _checked(lambda: SensorProfile(**body.model_dump()))


def apply_update(current: SensorProfile, body: SensorProfileUpdate) -> SensorProfile:
    """``current`` with the fields ``body`` sets."""
    changes = {k: v for k, v in body.model_dump(exclude={"version"}).items() if k in body.model_fields_set and v is not None}
    return _checked(lambda: dataclasses.replace(current, **changes))


def profile_public(stored: StoredSensorProfile) -> SensorProfilePublic:
    """The API form of a stored profile."""
    p = stored.profile
    return SensorProfilePublic(
        id=stored.id,
        version=stored.version,
        created_at=stored.created_at,
        updated_at=stored.updated_at,
        name=p.name,
        t90_s=p.t90_s,
        delay_s=p.delay_s,
        aspirated_flow_sccm=p.aspirated_flow_sccm,
        threshold_ppm=p.threshold_ppm,
        output_unit=p.output_unit,
    )

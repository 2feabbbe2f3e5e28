"""Simulator-service bodies (metres, seconds, ppm H2, mln/min forming gas; world frame of the layout).

A leak is given explicitly (``kind: "explicit"``: where, which way, what, round
which solid body) or placed on a stored layout or plan (``kind: "placed"``: a
sealing feature of a fitting, or a fraction along a pipe, and an outflow angle
round the component axis, 0° nearest world up).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from planner.layout import FiniteFloat, Vec3
from server.schemas.common import MAX_INT, StrictBody

Positive = Annotated[FiniteFloat, Field(gt=0)]


class CylinderIn(StrictBody):
    """A solid cylinder round the leak (an obstacle for the gas)."""

    start_m: Vec3
    end_m: Vec3
    radius_m: Positive


class ExplicitLeakIn(StrictBody):
    """A leak given by its geometry in the world frame."""

    kind: Literal["explicit"] = "explicit"
    position_m: Vec3 = Field(description="The orifice (hole, slit centre) or the centre of the sealing circle (gap).")
    outflow: Vec3 = Field(description="Unit outflow direction (gap: the dominant radial direction).")
    axis: Vec3 = Field(description="Unit component axis at the leak.")
    geometry: Literal["hole", "slit", "gap"] = "hole"
    rate_mln_min: Positive = 20.0
    radius_m: Positive | None = Field(None, description="gap: the sealing-circle radius.")
    body: list[CylinderIn] = Field(default_factory=list, max_length=64)


class PlacedLeakIn(StrictBody):
    """A leak placed on a component of a stored layout (``layout_id``) or of a stored plan's layout (``plan_id``)."""

    kind: Literal["placed"]
    layout_id: Annotated[int, Field(ge=1, le=MAX_INT)] | None = None
    plan_id: Annotated[int, Field(ge=1, le=MAX_INT)] | None = None
    component_id: str
    feature_id: str | None = Field(None, description="Fittings: the sealing feature (default: the first).")
    along: Annotated[FiniteFloat, Field(ge=0, le=1)] = Field(0.5, description="Pipes: 0 first axis point .. 1 last.")
    direction_deg: FiniteFloat = 0.0
    geometry: Literal["hole", "slit", "gap"] | None = Field(None, description="Default: gap on a fitting, hole on a pipe.")
    rate_mln_min: Positive = 20.0

    @model_validator(mode="after")
    def _one_source(self) -> PlacedLeakIn:
        if (self.layout_id is None) == (self.plan_id is None):
            raise ValueError("give exactly one of layout_id and plan_id")
        return self


LeakIn = Annotated[ExplicitLeakIn | PlacedLeakIn, Field(discriminator="kind")]


class PoseIn(StrictBody):
    """A probe pose: when it is reached, the tip position, optionally the probe axis (default: surface-normal)."""

    t_s: FiniteFloat
    position_m: Vec3
    direction: Vec3 | None = Field(None, description="Unit probe axis (handle to tip).")


class PassIn(StrictBody):
    """One pass of the probe along ``poses`` past ``leak``, sensed by ``sensor``."""

    sensor: Annotated[str, Field(min_length=1, max_length=100)] = "XXS-H2"
    leak: LeakIn
    poses: list[PoseIn] = Field(min_length=1, max_length=200_000)
    dt_s: Annotated[FiniteFloat, Field(ge=0.001, le=1.0)] = 0.01
    tail_s: Annotated[FiniteFloat, Field(ge=0, le=600)] | None = Field(
        None, description="Hold after the last pose (default D + 5 tau)."
    )
    max_samples: Annotated[int, Field(ge=2, le=100_000)] = 2000


class PassPublic(BaseModel):
    """The pass: the registered peak and where, and the series (every ``stride``-th sample of ``dt_s``)."""

    sensor: str
    threshold_ppm: float
    peak_ppm: float
    peak_t_s: float
    detected: bool
    sm_kons: float = Field(description="peak / threshold")
    peak_position_m: list[float]
    source_position_m: list[float]
    dt_s: float
    stride: int
    t_s: list[float]
    c_tip_ppm: list[float]
    reading_ppm: list[float]


class StreamStart(StrictBody):
    """The first message on ``/api/simulate/stream``: which sensor, and the leak (none: clean air)."""

    sensor: Annotated[str, Field(min_length=1, max_length=100)] = "XXS-H2"
    leak: LeakIn | None = None


class StreamPose(StrictBody):
    """A timestamped probe pose on the stream (``reset: true`` restarts the sensor)."""

    t_s: FiniteFloat
    position_m: Vec3
    direction: Vec3 | None = None

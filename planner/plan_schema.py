"""The JSON Schema of the plan file ``sniffpath.plan/1`` (``sniffpath schema plan``).

:func:`planner.plan.plan_to_dict` writes this shape; the models here only describe
and check it (tests validate every written plan against the schema).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Vec3 = list[float]


class _Open(BaseModel):
    model_config = ConfigDict(extra="forbid")


class OrderEntry(_Open):
    component_id: str
    entry: Vec3 = Field(min_length=3, max_length=3, description="Where the component's inspection starts, m, world frame.")
    exit: Vec3 = Field(min_length=3, max_length=3, description="Where it ends, m, world frame.")


class SegmentEntry(_Open):
    index: int = Field(ge=0)
    component_id: str | None = Field(description="None for transit moves between components.")
    feature_id: str | None = Field(description="The sealing feature a loop encircles, if any.")
    topology: Literal["horizontal_pipe", "vertical_pipe", "horizontal_fitting", "vertical_fitting", "transition"] | None
    kind: Literal["straight", "plunging", "loop", "transit", "dwell"]
    v_max_m_s: float = Field(ge=0, description="Admissible speed of the segment, m/s (0 for a dwell).")
    length_m: float = Field(ge=0)
    duration_s: float = Field(ge=0)
    pose_start: int = Field(ge=0, description="First pose of the segment.")
    pose_stop: int = Field(ge=0, description="One past its last pose.")


class PoseEntry(_Open):
    position: Vec3 = Field(min_length=3, max_length=3, description="Probe tip, m, world frame.")
    wxyz: list[float] = Field(
        min_length=4, max_length=4, description="Orientation of the probe frame (+z = pointing), scalar first."
    )
    v_m_s: float = Field(ge=0, description="Speed of the move that arrives at this pose (0: a dwell).")
    t_s: float = Field(ge=0, description="Time of arrival from the start.")
    segment: int = Field(ge=0)
    component_id: str | None
    feature_id: str | None


class Totals(_Open):
    inspection_length_m: float
    transit_length_m: float
    duration_s: float
    poses: float


class PlanFile(_Open):
    """A planned inspection trajectory (``sniffpath.plan/1``): metres, seconds, quaternions wxyz."""

    model_config = ConfigDict(extra="forbid", title="SniffPath plan")

    format: Literal["sniffpath.plan/1"]
    units: Literal["m"]
    quaternion_order: Literal["wxyz"]
    layout_name: str
    sensor: str
    min_rate_mln_min: float = Field(gt=0)
    strategy: str
    order: list[OrderEntry]
    segments: list[SegmentEntry]
    poses: list[PoseEntry]
    totals: Totals
    warnings: list[str]
    layout: dict[str, Any] | None = Field(description="The planned layout (sniffpath.layout/1), so the plan file stands alone.")


def plan_json_schema() -> dict[str, Any]:
    return PlanFile.model_json_schema()

"""Plan bodies: the options of ``POST /api/plans`` and what ``/api/plans`` answers.

A stored plan's document is the native ``sniffpath.plan/1`` form (metres, wxyz,
see :func:`planner.plan.plan_to_dict`).
"""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field

from db.documents import plan_summary_of
from db.records import StoredDocument, StoredPlanSummary
from planner.layout import FiniteFloat
from server.schemas.common import MAX_INT, NAME_PATTERN, ProblemOut, StrictBody


class PlanCreate(StrictBody):
    """Plan a stored layout: the sensor profile, the minimum leak rate to detect and the visiting order."""

    layout_id: Annotated[int, Field(ge=1, le=MAX_INT, description="A stored layout (GET /api/layouts).")]
    sensor: Annotated[str, Field(min_length=1, max_length=100, description="A sensor profile name.")] = "XXS-H2"
    min_rate_mln_min: Annotated[
        FiniteFloat, Field(gt=0, le=10_000, description="Smallest leak to detect, mln/min forming gas.")
    ] = 20.0
    strategy: Annotated[str | None, Field(description="nearest | bottom_up | manual; default: the layout's own strategy.")] = None
    name: Annotated[str | None, Field(min_length=1, max_length=200, pattern=NAME_PATTERN)] = None
    repair: Annotated[
        bool,
        Field(description="Verify the plan and repair what misses the margin (slower segments, dwells); false: a draft."),
    ] = True


class PlanSummaryPublic(BaseModel):
    """A stored plan without its poses."""

    id: int
    name: str
    created_at: datetime
    layout_name: str
    sensor: str
    min_rate_mln_min: float
    strategy: str
    poses: int
    segments: int
    duration_s: float
    inspection_length_m: float
    transit_length_m: float
    warnings: list[str]
    fitting_types: list[str]


class PlanPublic(PlanSummaryPublic):
    """A stored plan with its ``sniffpath.plan/1`` document."""

    plan: dict[str, Any]


def plan_summary(stored: StoredDocument | StoredPlanSummary) -> PlanSummaryPublic:
    """A list line: from the stored summary, or computed from the document where the record has it."""
    summary = stored.summary if isinstance(stored, StoredPlanSummary) else plan_summary_of(stored.document)
    return PlanSummaryPublic(
        id=stored.id, name=stored.name, created_at=stored.created_at, fitting_types=sorted(stored.fitting_types), **summary
    )


def plan_public(stored: StoredDocument) -> PlanPublic:
    return PlanPublic(**plan_summary(stored).model_dump(), plan=stored.document)


class PlanJobPublic(BaseModel):
    """A planning job: its state, the pipeline's progress lines and, when done, the stored plan."""

    id: str
    status: Literal["queued", "running", "done", "failed"]
    url: str = Field(description="Poll this address for the job's state.")
    layout_id: int
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    elapsed_s: float = Field(description="Seconds since it started (until it finished), 0 while queued.")
    progress: list[str] = Field(description="The pipeline's stages so far, oldest first.")
    plan_id: int | None = Field(description="The stored plan, once done.")
    plan_url: str | None
    plan: PlanSummaryPublic | None = Field(description="The stored plan's summary, once done.")
    error: list[ProblemOut] = Field(description="Why it failed (field paths as for POST /api/plans); empty otherwise.")

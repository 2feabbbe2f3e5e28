"""``/api/plans``: plan a stored layout, list, get and delete plans, verify them, export them in every format.

``POST /api/plans`` runs :func:`planner.pipeline.plan_layout` on a stored layout
with the chosen sensor, minimum leak rate and strategy, and stores the plan
(``sniffpath.plan/1``). ``POST /api/plans/{id}/verify`` simulates the worst-case
leak ensemble against it and against the straight-only baseline
(:func:`planner.verify.verify_plan`); plans never change, so the report is kept
per app. ``GET /api/plans/{id}/exports/{format}`` is the download of
``POST /api/exports/{format}`` for a stored plan, with the same query options.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Annotated, Any

from fastapi import APIRouter, Path, Request, Response, status

from db import documents as repo
from db.engine import Database
from db.records import StoredDocument
from planner.exports import FORMATS
from planner.layout_io import layout_from_data
from planner.plan import plan_from_dict, plan_to_dict
from server.deps import DatabaseDep, PlannerDep, SettingsDep
from server.limits import check_pose_count
from server.routers import exports as export_router
from server.schemas.common import ERROR_RESPONSES, RowId
from server.schemas.plans import PlanCreate, PlanPublic, PlanSummaryPublic, plan_public, plan_summary
from sniffpath.settings import Settings
from web.catalog import catalog_of

router = APIRouter(prefix="/plans", tags=["plans"], responses=ERROR_RESPONSES)

_verify_lock = threading.Lock()


@router.post("", status_code=status.HTTP_201_CREATED)
def create_plan(body: PlanCreate, db: DatabaseDep, settings: SettingsDep, _: PlannerDep) -> PlanPublic:
    """Plan a stored layout within the request and store the plan (a large plant: ``POST /api/plan-jobs``)."""
    return plan_public(plan_and_store(body, db, settings))


def check_plan_request(body: PlanCreate, db: Database) -> tuple[StoredDocument, Any]:
    """The stored layout and the planning options of ``body``: 404 / 422 with the field path before any planning."""
    from planner.pipeline import PlanOptions, check_options, sensor_from

    stored_layout = repo.get_layout(db, body.layout_id)
    options = PlanOptions(sensor=body.sensor, min_rate_mln_min=body.min_rate_mln_min, strategy=body.strategy, repair=body.repair)
    check_options(options)
    sensor_from(catalog_of(db), body.sensor)
    return stored_layout, options


def plan_and_store(
    body: PlanCreate, db: Database, settings: Settings, progress: Callable[[str], None] | None = None
) -> StoredDocument:
    """Plan the stored layout of ``body``; the plan is stored only if planning succeeded and is within the limits."""
    from planner.pipeline import plan_layout

    stored_layout, options = check_plan_request(body, db)
    layout_file = layout_from_data(stored_layout.document, f"layout {body.layout_id}")
    plan = plan_layout(layout_file, catalog_of(db), options, progress=progress or (lambda _: None))
    check_pose_count(plan.n_poses, settings)
    name = body.name or f"{stored_layout.name} — {plan.sensor}, {plan.min_rate_mln_min:g} mln/min"
    return repo.create_plan(db, name, plan_to_dict(plan))


@router.get("")
def list_plans(db: DatabaseDep) -> list[PlanSummaryPublic]:
    """All stored plans, oldest first (without their poses)."""
    return [plan_summary(s) for s in repo.list_plans(db)]


@router.get("/{plan_id}")
def get_plan(plan_id: RowId, db: DatabaseDep) -> PlanPublic:
    """One stored plan with its ``sniffpath.plan/1`` document."""
    return plan_public(repo.get_plan(db, plan_id))


@router.delete("/{plan_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_plan(plan_id: RowId, db: DatabaseDep, request: Request, _: PlannerDep) -> Response:
    """Delete a stored plan."""
    repo.delete_plan(db, plan_id)
    _reports(request).pop(plan_id, None)
    return Response(status_code=status.HTTP_204_NO_CONTENT)


def _reports(request: Request) -> dict[int, dict[str, Any]]:
    reports: dict[int, dict[str, Any]] | None = getattr(request.app.state, "verification_reports", None)
    if reports is None:
        reports = {}
        request.app.state.verification_reports = reports
    return reports


@router.post("/{plan_id}/verify")
def verify_plan(plan_id: RowId, db: DatabaseDep, request: Request) -> dict[str, Any]:
    """Simulate the worst-case leak ensemble against the plan and the straight-only baseline.

    The answer: ``verified``, per sealing feature / pipe run ``worst_sm_kons``,
    ``worst_direction_deg``, ``detection_probability``, and ``baseline_straight``
    with the same for the plain straight scan at the plan's speeds.
    """
    from planner.verify import verify_plan as verify

    reports = _reports(request)
    if plan_id in reports:
        return reports[plan_id]
    stored = repo.get_plan(db, plan_id)
    plan = plan_from_dict(stored.document, f"plan {plan_id}")
    with _verify_lock:  # one verification at a time: it is CPU-bound
        if plan_id not in reports:
            reports[plan_id] = verify(plan, catalog_of(db)).to_dict()
    return reports[plan_id]


@router.get(
    "/{plan_id}/exports/{format}",
    summary="Download a stored plan in an export format",
    response_class=Response,
    responses={200: {"description": "The exported file", "content": {"application/octet-stream": {}}}},
)
def export_plan(
    plan_id: RowId,
    fmt: Annotated[str, Path(alias="format", description="one of " + ", ".join(FORMATS))],
    db: DatabaseDep,
    query: export_router.ExportQueryDep,
) -> Response:
    """The stored plan exported as ``format`` (a ``Content-Disposition: attachment`` download)."""
    return export_router.render(fmt, repo.get_plan(db, plan_id).document, catalog_of(db), query)

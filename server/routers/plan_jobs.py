"""``/api/plan-jobs``: plan a stored layout in the background and follow its progress.

``POST /api/plan-jobs`` takes the body of ``POST /api/plans``, checks it at once
(unknown layout 404, bad options 422 with the field path, as ``POST /api/plans``)
and answers 202 with the job and its address (``Location``);
``GET /api/plan-jobs/{id}`` reports ``queued`` / ``running`` (with the pipeline's
progress lines) / ``done`` (with the stored plan's id and summary) / ``failed``
(with the problems; nothing was stored). ``POST /api/plans`` still plans within
the request, for scripts and small layouts. Jobs run one at a time on the app's
own thread (:mod:`server.jobs`).
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated

from fastapi import APIRouter, FastAPI, HTTPException, Path, Request, Response, status

from server.deps import DatabaseDep, PlannerDep, SettingsDep
from server.jobs import Job, JobRegistry, TooManyJobsError
from server.routers.plans import check_plan_request, plan_and_store
from server.schemas.common import ERROR_RESPONSES, ProblemOut
from server.schemas.plans import PlanCreate, PlanJobPublic, plan_summary

router = APIRouter(prefix="/plan-jobs", tags=["plans"], responses=ERROR_RESPONSES)

JobId = Annotated[str, Path(pattern=r"^[0-9a-f]{32}$", description="A job id from POST /api/plan-jobs.")]


def jobs_of(app: FastAPI) -> JobRegistry:
    """The app's job registry (made on first use)."""
    registry: JobRegistry | None = getattr(app.state, "plan_jobs", None)
    if registry is None:
        registry = JobRegistry()
        app.state.plan_jobs = registry
    return registry


def stop_jobs(app: FastAPI) -> None:
    """Stop the app's job thread, if it was started."""
    registry: JobRegistry | None = getattr(app.state, "plan_jobs", None)
    if registry is not None:
        registry.shutdown()


def _at(t: float | None) -> datetime | None:
    return datetime.fromtimestamp(t, UTC) if t is not None else None


def job_public(job: Job) -> PlanJobPublic:
    result = job.result
    end = job.finished_at if job.finished_at is not None else datetime.now(UTC).timestamp()
    return PlanJobPublic(
        id=job.id,
        status=job.status,
        url=f"/api/plan-jobs/{job.id}",
        layout_id=int(job.request["layout_id"]),
        created_at=_at(job.created_at) or datetime.now(UTC),
        started_at=_at(job.started_at),
        finished_at=_at(job.finished_at),
        elapsed_s=round(end - job.started_at, 2) if job.started_at is not None else 0.0,
        progress=job.progress,
        plan_id=result.id if result is not None else None,
        plan_url=f"/api/plans/{result.id}" if result is not None else None,
        plan=result,
        error=[ProblemOut(**p) for p in job.problems],
    )


@router.post("", status_code=status.HTTP_202_ACCEPTED, responses={503: {"description": "Too many jobs waiting."}})
def create_plan_job(
    body: PlanCreate, db: DatabaseDep, settings: SettingsDep, request: Request, response: Response, _: PlannerDep
) -> PlanJobPublic:
    """Start planning a stored layout in the background: 202 with the job; poll its ``url``."""
    check_plan_request(body, db)
    try:
        job = jobs_of(request.app).submit(
            body.model_dump(), lambda progress: plan_summary(plan_and_store(body, db, settings, progress))
        )
    except TooManyJobsError as exc:
        raise HTTPException(503, detail=[{"path": "", "message": str(exc)}]) from exc
    response.headers["Location"] = f"/api/plan-jobs/{job.id}"
    return job_public(job)


@router.get("")
def list_plan_jobs(request: Request) -> list[PlanJobPublic]:
    """The jobs this server remembers (since it started), oldest first."""
    return [job_public(j) for j in jobs_of(request.app).all()]


@router.get("/{job_id}")
def get_plan_job(job_id: JobId, request: Request) -> PlanJobPublic:
    """One job's state and progress."""
    job = jobs_of(request.app).snapshot(job_id)
    if job is None:
        raise HTTPException(
            404,
            detail=[{"path": "job_id", "message": f"no planning job {job_id!r} (jobs are forgotten when the server restarts)"}],
        )
    return job_public(job)

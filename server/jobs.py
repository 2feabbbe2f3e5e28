"""Planning jobs: ``POST /api/plan-jobs`` plans in the background, ``GET /api/plan-jobs/{id}`` reports progress.

Planning a plant of thousands of fittings takes a minute or more, longer than a
request should; a job runs it on the app's own worker thread (one at a time:
planning is CPU-bound) and keeps, in memory, its state, the pipeline's progress
lines and, when done, the stored plan's summary. The plan is written through
:mod:`db.documents` only when planning succeeded, so a failed job leaves the
database as it was. Jobs live as long as the server process (the newest
:data:`KEEP_FINISHED` finished ones are kept); a restart forgets them, not
their plans.
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, Literal

from fastapi import HTTPException

from planner.errors import InputError

log = logging.getLogger(__name__)

JobStatus = Literal["queued", "running", "done", "failed"]
KEEP_FINISHED = 100
"""Finished jobs remembered (oldest forgotten first)."""
MAX_WAITING = 16
"""Queued or running jobs at most; more are refused (503) until some finish."""
MAX_PROGRESS_LINES = 200


class TooManyJobsError(Exception):
    """:data:`MAX_WAITING` jobs are already queued or running."""


@dataclass
class Job:
    """One planning job; read it through :meth:`JobRegistry.snapshot`."""

    id: str
    request: dict[str, Any]
    status: JobStatus = "queued"
    progress: list[str] = field(default_factory=list)
    created_at: float = field(default_factory=time.time)
    started_at: float | None = None
    finished_at: float | None = None
    result: Any = None
    """What the work returned (the stored plan's summary), once done."""
    problems: list[dict[str, str]] = field(default_factory=list)
    """``[{path, message}]`` why it failed."""


Work = Callable[[Callable[[str], None]], Any]
"""A job's work: called with a progress callback, returns the result."""


class JobRegistry:
    """The app's jobs and the one thread that runs them."""

    def __init__(self) -> None:
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sniffpath-plan-job")

    def submit(self, request: dict[str, Any], work: Work) -> Job:
        """Queue ``work``; the job's copy is returned (raises :class:`TooManyJobsError`)."""
        with self._lock:
            waiting = sum(1 for j in self._jobs.values() if j.status in ("queued", "running"))
            if waiting >= MAX_WAITING:
                raise TooManyJobsError(f"{waiting} planning jobs are queued or running; try again when one has finished")
            job = Job(secrets.token_hex(16), request)
            self._jobs[job.id] = job
            self._forget_old()
            snapshot = self._copy(job)
        self._executor.submit(self._run, job.id, work)
        return snapshot

    def snapshot(self, job_id: str) -> Job | None:
        """A consistent copy of job ``job_id``, or None."""
        with self._lock:
            job = self._jobs.get(job_id)
            return self._copy(job) if job is not None else None

    def all(self) -> list[Job]:
        """Copies of every remembered job, oldest first."""
        with self._lock:
            return [self._copy(j) for j in self._jobs.values()]

    def shutdown(self) -> None:
        """Stop taking jobs; queued ones are dropped, a running one finishes in its thread."""
        self._executor.shutdown(wait=False, cancel_futures=True)

    def _run(self, job_id: str, work: Work) -> None:
        with self._lock:
            job = self._jobs[job_id]
            job.status, job.started_at = "running", time.time()

        def progress(line: str) -> None:
            with self._lock:
                if len(job.progress) < MAX_PROGRESS_LINES:
                    job.progress.append(f"{time.time() - (job.started_at or job.created_at):6.1f} s  {line}")

        try:
            result = work(progress)
        except InputError as exc:
            self._finish(job, "failed", None, exc.as_dicts())
        except HTTPException as exc:  # a limit (413) or a missing row found on the way
            detail = exc.detail if isinstance(exc.detail, list) else [{"path": "", "message": str(exc.detail)}]
            self._finish(job, "failed", None, [dict(d) for d in detail])
        except Exception as exc:  # the job reports it; the server goes on
            log.exception("planning job %s failed", job_id)
            self._finish(job, "failed", None, [{"path": "", "message": f"planning failed: {type(exc).__name__}: {exc}"}])
        else:
            self._finish(job, "done", result, [])

    def _finish(self, job: Job, status: JobStatus, result: Any, problems: list[dict[str, str]]) -> None:
        with self._lock:
            job.status, job.result, job.problems, job.finished_at = status, result, problems, time.time()

    def _forget_old(self) -> None:
        finished = [j.id for j in self._jobs.values() if j.status in ("done", "failed")]
        for job_id in finished[: max(0, len(finished) - KEEP_FINISHED)]:
            del self._jobs[job_id]

    @staticmethod
    def _copy(job: Job) -> Job:
        return Job(
            job.id,
            dict(job.request),
            job.status,
            list(job.progress),
            job.created_at,
            job.started_at,
            job.finished_at,
            job.result,
            [dict(p) for p in job.problems],
        )

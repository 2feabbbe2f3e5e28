"""``/api/plan-jobs``: plan in the background with progress; bad input refused at once; a failed job reports why and stores nothing."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import pytest

from db.engine import Database
from tests.conftest import EXAMPLES
from tests.db_fixtures import EDITOR, dump_database


def _upload(client: Any) -> int:
    r = client.post("/api/layouts", files={"file": ("bend.yaml", (EXAMPLES / "paper-bend.yaml").read_bytes())}, headers=EDITOR)
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _finished(client: Any, url: str) -> dict[str, Any]:
    """Poll the job until it has finished (bounded by count, not asserted on time)."""
    for _ in range(3000):
        job = client.get(url).json()
        if job["status"] in ("done", "failed"):
            return dict(job)
        time.sleep(0.1)
    raise AssertionError(f"job {url} did not finish: {job}")


def test_a_job_plans_in_the_background_reports_progress_and_stores_the_plan(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    layout_id = _upload(client)
    r = client.post("/api/plan-jobs", json={"layout_id": layout_id, "sensor": "ASM-310", "strategy": "bottom_up"}, headers=EDITOR)
    assert r.status_code == 202, r.text
    job = r.json()
    assert r.headers["location"] == job["url"] == f"/api/plan-jobs/{job['id']}"
    assert job["status"] in ("queued", "running", "done") and job["layout_id"] == layout_id
    done = _finished(client, job["url"])
    assert done["status"] == "done" and done["error"] == []
    assert len(done["progress"]) >= 2 and any("poses" in line for line in done["progress"])
    assert done["plan"]["sensor"] == "ASM-310" and done["plan"]["strategy"] == "bottom_up" and done["plan"]["poses"] > 10
    stored = client.get(done["plan_url"]).json()
    assert stored["id"] == done["plan_id"] and len(stored["plan"]["poses"]) == done["plan"]["poses"]
    assert [p["id"] for p in client.get("/api/plans").json()] == [done["plan_id"]]
    assert [j["id"] for j in client.get("/api/plan-jobs").json()] == [job["id"]]


def test_bad_requests_are_refused_at_once_with_the_field(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    layout_id = _upload(client)
    r = client.post("/api/plan-jobs", json={"layout_id": layout_id, "strategy": "zigzag"}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "strategy"
    r = client.post("/api/plan-jobs", json={"layout_id": layout_id, "sensor": "Sniffy"}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "sensor" and "known: ASM-310, XXS-H2" in r.text
    r = client.post("/api/plan-jobs", json={"layout_id": layout_id, "min_rate_mln_min": -1}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "min_rate_mln_min"
    assert client.post("/api/plan-jobs", json={"layout_id": 999}, headers=EDITOR).status_code == 404
    assert client.post("/api/plan-jobs", json={"layout_id": layout_id}).status_code == 401
    assert client.get("/api/plan-jobs").json() == []
    r = client.get("/api/plan-jobs/" + "0" * 32)
    assert r.status_code == 404 and r.json()["detail"][0]["path"] == "job_id"
    r = client.get("/api/plan-jobs/nope")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "path.job_id"


def test_a_failed_job_says_why_and_leaves_the_database_unchanged(
    make_api_client: Callable[..., Any], seeded_database: Database
) -> None:
    client = make_api_client(max_poses=10)
    layout_id = _upload(client)
    before = dump_database(seeded_database)
    r = client.post("/api/plan-jobs", json={"layout_id": layout_id}, headers=EDITOR)
    assert r.status_code == 202, r.text
    failed = _finished(client, r.json()["url"])
    assert failed["status"] == "failed" and failed["plan_id"] is None and failed["plan"] is None
    assert failed["error"][0]["path"] == "poses" and "SNIFFPATH_MAX_POSES" in failed["error"][0]["message"]
    assert dump_database(seeded_database) == before
    # The same limit refuses the plan within a request too (413), storing nothing.
    r = client.post("/api/plans", json={"layout_id": layout_id}, headers=EDITOR)
    assert r.status_code == 413 and r.json()["detail"][0]["path"] == "poses"
    assert dump_database(seeded_database) == before


def test_an_unexpected_failure_is_reported_by_the_job_not_a_500(
    make_api_client: Callable[..., Any], seeded_database: Database, monkeypatch: pytest.MonkeyPatch
) -> None:
    import planner.pipeline

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("the planner fell over")

    client = make_api_client()
    layout_id = _upload(client)
    before = dump_database(seeded_database)
    monkeypatch.setattr(planner.pipeline, "plan_layout", broken)
    r = client.post("/api/plan-jobs", json={"layout_id": layout_id}, headers=EDITOR)
    assert r.status_code == 202
    failed = _finished(client, r.json()["url"])
    assert failed["status"] == "failed"
    assert failed["error"] == [{"path": "", "message": "planning failed: RuntimeError: the planner fell over"}]
    assert dump_database(seeded_database) == before

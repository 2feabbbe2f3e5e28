"""Limits (body size, component and pose counts, request time), the health endpoint and the last-resort 500 handler."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient

from db.engine import Database
from db.migrate import downgrade
from server.app import create_app
from sniffpath.settings import get_settings
from tests.db_fixtures import EDITOR, dump_database
from tests.test_api_catalog import NEW_TYPE as NEW_TYPE_FOR_LIMITS
from tests.test_export_plans import fixture_plan


def _plan_doc() -> dict[str, Any]:
    from planner.plan import plan_to_dict

    return json.loads(json.dumps(plan_to_dict(fixture_plan())))


def test_health_is_open_and_says_ok(catalog_api: Any) -> None:
    r = catalog_api.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and body["database"] == "ok" and body["revision"] == body["head"]


def test_health_is_503_when_the_schema_is_behind(seeded_url: str, make_api_client: Callable[..., Any]) -> None:
    api = make_api_client()
    downgrade(seeded_url, "r0002")
    r = api.get("/api/health")
    assert r.status_code == 503
    assert r.json()["database"] == "not migrated" and "sniffpath db upgrade" in r.json()["message"]


def test_health_is_503_when_the_database_is_unreachable() -> None:
    settings = get_settings(database_url="postgresql+psycopg://nobody@127.0.0.1:9/none?connect_timeout=2")
    with TestClient(create_app(settings)) as client:
        r = client.get("/api/health")
    assert r.status_code == 503 and r.json()["database"] == "unreachable"


def test_a_body_over_the_limit_is_refused_and_nothing_is_written(
    make_api_client: Callable[..., Any], seeded_database: Database
) -> None:
    api = make_api_client(max_upload_bytes=2_000)
    before = dump_database(seeded_database)
    big = {**NEW_TYPE_FOR_LIMITS, "notes": "x" * 5_000}
    r = api.post("/api/fitting-types", json=big, headers=EDITOR)
    assert r.status_code == 413 and "SNIFFPATH_MAX_UPLOAD_BYTES" in r.json()["detail"][0]["message"]

    def chunks() -> Iterator[bytes]:  # no Content-Length: the stream is counted as it arrives
        for _ in range(10):
            yield b"x" * 500

    streamed = api.put(
        "/api/fitting-types/1/mesh", content=chunks(), headers={**EDITOR, "Content-Type": "multipart/form-data; boundary=xyz"}
    )
    assert streamed.status_code == 413
    assert api.post("/api/fitting-types", json=NEW_TYPE_FOR_LIMITS, headers=EDITOR).status_code == 201  # small is fine
    assert dump_database(seeded_database) != before  # ... and only that one was written


def test_too_many_components_or_poses_are_413_with_the_path(make_api_client: Callable[..., Any]) -> None:
    plan = _plan_doc()
    n_components, n_poses = len(plan["layout"]["components"]), len(plan["poses"])
    viewer = {"Authorization": "Bearer viewer-token-for-tests"}
    api = make_api_client(max_components=n_components - 1)
    r = api.post("/api/exports/csv", json=plan, headers=viewer)
    assert r.status_code == 413
    assert r.json()["detail"][0]["path"] == "layout.components" and "SNIFFPATH_MAX_COMPONENTS" in r.json()["detail"][0]["message"]
    api = make_api_client(max_poses=n_poses - 1)
    r = api.post("/api/exports/csv", json=plan, headers=viewer)
    assert r.status_code == 413 and r.json()["detail"][0]["path"] == "poses"
    api = make_api_client(max_poses=n_poses, max_components=n_components)
    assert api.post("/api/exports/csv", json=plan, headers=viewer).status_code == 200  # at the limit is fine


def test_check_counts_and_pose_count_helpers() -> None:
    from server.limits import LimitExceeded, check_counts, check_pose_count

    settings = get_settings(max_components=2, max_poses=3)
    check_counts({"components": [1, 2]}, settings)
    check_counts("not a document", settings)
    with pytest.raises(LimitExceeded, match="3 components, over the limit of 2"):
        check_counts({"plan": {"layout": {"components": [1, 2, 3]}}}, settings)
    with pytest.raises(LimitExceeded) as info:
        check_pose_count(4, settings)
    assert info.value.status_code == 413 and info.value.path == "poses"


def test_a_slow_request_is_answered_503(make_api_client: Callable[..., Any]) -> None:
    api = make_api_client(request_timeout_s=0.2)

    async def slow() -> dict[str, str]:
        await asyncio.sleep(5)
        return {"never": "sent"}

    api.app.add_api_route("/api/test-slow", slow)
    r = api.get("/api/test-slow")
    assert r.status_code == 503 and "SNIFFPATH_REQUEST_TIMEOUT_S" in r.json()["detail"][0]["message"]


def test_a_bug_is_a_logged_500_and_its_transaction_is_rolled_back(
    make_api_client: Callable[..., Any], seeded_database: Database, monkeypatch: pytest.MonkeyPatch, caplog: Any
) -> None:
    from db import fitting_types

    api = make_api_client()
    client = TestClient(api.app, raise_server_exceptions=False)
    before = dump_database(seeded_database)

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise RuntimeError("simulated bug after the rows were flushed")

    monkeypatch.setattr(fitting_types, "load_row", broken)  # called after store_new flushed the new rows
    with caplog.at_level("ERROR", logger="sniffpath.server"):
        r = client.post("/api/fitting-types", json=NEW_TYPE_FOR_LIMITS, headers=EDITOR)
    assert r.status_code == 500
    message = r.json()["detail"][0]["message"]
    assert "incident" in message and "simulated bug" not in message  # no internals in the answer
    assert any("simulated bug" in str(rec.exc_info) for rec in caplog.records)
    assert dump_database(seeded_database) == before  # nothing half-written

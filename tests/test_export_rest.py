"""``POST /api/exports/{format}``: the router on a bare FastAPI app, and mounted in ``server.app``."""

from __future__ import annotations

import json

import pytest
import yaml
from fastapi import FastAPI
from fastapi.testclient import TestClient

from db.engine import Database
from planner.exports import FORMATS, export_plan
from planner.plan import plan_from_dict, plan_to_dict
from server.routers.exports import router
from tests.test_export_plans import fixture_plan


@pytest.fixture(scope="module")
def client() -> TestClient:
    app = FastAPI()
    app.include_router(router, prefix="/api")  # as server.app mounts it
    return TestClient(app)


@pytest.fixture(scope="module")
def plan_doc() -> dict[str, object]:
    return json.loads(json.dumps(plan_to_dict(fixture_plan())))


@pytest.mark.parametrize("fmt", FORMATS)
def test_every_format_is_a_download(client: TestClient, plan_doc: dict[str, object], fmt: str) -> None:
    r = client.post(f"/api/exports/{fmt}", json=plan_doc)
    assert r.status_code == 200, r.text
    expected = export_plan(plan_from_dict(plan_doc), fmt)
    assert r.content == expected.data
    assert r.headers["content-type"].split(";")[0] == expected.media_type.split(";")[0]
    assert r.headers["content-disposition"] == (
        f'attachment; filename="paper-validation-case-1-two-horizontal-pipes-and-a-union{expected.filename_suffix}"'
    )


def test_options_and_sidecar(client: TestClient, plan_doc: dict[str, object]) -> None:
    r = client.post("/api/exports/ros-path", params={"frame": "union", "part": "sidecar"}, json=plan_doc)
    assert r.status_code == 200, r.text
    assert r.headers["content-disposition"].endswith('.path.speeds.yaml"')
    side = yaml.safe_load(r.content)
    assert side["frame_id"] == "union" and side["poses"] == 25
    r = client.post("/api/exports/csv", params={"units": "mm"}, json=plan_doc)
    assert r.text.startswith("index,time_s,x_mm")
    r = client.post(
        "/api/exports/urscript",
        params={"base": "0.5,0,0,0,0,0", "tool_offset": "0,0,0.15,0,0,0", "blend_radius": 0.001},
        json=plan_doc,
    )
    assert r.status_code == 200 and "set_tcp(p[0.0, 0.0, 0.15" in r.text and ", r=0.001)" in r.text


def test_errors_name_the_problem(client: TestClient, plan_doc: dict[str, object]) -> None:
    r = client.post("/api/exports/pdf", json=plan_doc)
    assert r.status_code == 404 and "known: json, csv" in r.json()["detail"][0]["message"]
    r = client.post("/api/exports/csv", params={"frame": "nope"}, json=plan_doc)
    assert r.status_code == 422
    assert r.json()["detail"][0]["path"] == "frame"
    r = client.post("/api/exports/csv", json={"format": "x"})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "format"
    r = client.post("/api/exports/csv", params={"part": "sidecar"}, json=plan_doc)
    assert r.status_code == 404
    r = client.post("/api/exports/urscript", params={"base": "1,2"}, json=plan_doc)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "base"


def test_mounted_in_the_app_with_bodies_from_the_database(seeded_database: Database, plan_doc: dict[str, object]) -> None:
    app_module = pytest.importorskip("server.app", reason="server/app.py is not there yet")
    from sniffpath.settings import get_settings

    # Every non-GET request needs a token (docs/hardening.md); exports need a viewer one.
    settings = get_settings(database_url=seeded_database.url, api_tokens="export-viewer-token:viewer")
    with TestClient(app_module.create_app(settings), headers={"Authorization": "Bearer export-viewer-token"}) as client:
        assert client.post("/api/exports/csv", json=plan_doc, headers={"Authorization": ""}).status_code == 401
        r = client.post("/api/exports/glb", params={"frame": "union"}, json=plan_doc)
        assert r.status_code == 200, r.text
        assert r.content[:4] == b"glTF"
        # A layout naming a type the database does not hold is refused with the field path.
        bad = json.loads(json.dumps(plan_doc))
        bad["layout"]["components"][1]["fitting_type"] = "Not In The Database"
        r = client.post("/api/exports/glb", json=bad)
        assert r.status_code == 422
        assert "unknown fitting type 'Not In The Database'" in r.json()["detail"][0]["message"]

"""REST API of the feature database: reads, writes, validation with field paths, versions, tokens, transactions."""

from __future__ import annotations

import json
from typing import Any

import pytest

from db.documents import create_layout, create_plan
from db.engine import Database
from planner.catalog_file import seed_catalog_data
from planner.examples import paper_bend
from tests.db_fixtures import EDITOR, VIEWER, dump_database

UNION = "HyLok CUA-4-STEL"

NEW_TYPE: dict[str, Any] = {
    "name": "Test CUA-8",
    "manufacturer": "Test",
    "kind": "union",
    "tube_od": 12.7,
    "ports": [
        {"name": "a", "position": [-30, 0, 0], "direction": [-1, 0, 0]},
        {"name": "b", "position": [30, 0, 0], "direction": [1, 0, 0]},
    ],
    "body": {"kind": "parametric", "sections": [{"shape": "hex", "start": [-30, 0, 0], "end": [30, 0, 0], "radius": 11}]},
    "sealing_features": [
        {
            "id": "nut_a_tube",
            "kind": "circle",
            "leak_share": 0.5,
            "params": {"centre": [-30, 0, 0], "radius": 6.5, "axis": [1, 0, 0]},
        }
    ],
}


def _type_id(api: Any, name: str) -> tuple[int, int]:
    (line,) = api.get("/api/fitting-types", params={"name": name}).json()
    return line["id"], line["version"]


def test_reads_are_open_and_in_millimetres(catalog_api: Any) -> None:
    listing = catalog_api.get("/api/fitting-types")
    assert listing.status_code == 200
    seed = {ft["name"]: ft for ft in seed_catalog_data()["fitting_types"]}
    assert [ft["name"] for ft in listing.json()] == sorted(seed)
    type_id, _ = _type_id(catalog_api, UNION)
    union = catalog_api.get(f"/api/fitting-types/{type_id}").json()
    assert union["units"] == "mm" and union["tube_od"] == pytest.approx(6.35) and union["version"] == 1
    assert [f["id"] for f in union["sealing_features"]] == [f["id"] for f in seed[UNION]["sealing_features"]]
    first = union["sealing_features"][0]["params"]
    assert first["centre"] == pytest.approx([-22.6, 0, 0]) and first["radius"] == pytest.approx(3.4)
    profiles = catalog_api.get("/api/sensor-profiles").json()
    assert {p["name"]: p["t90_s"] for p in profiles} == {"ASM-310": pytest.approx(0.0152, abs=1e-4), "XXS-H2": 7.9}


def test_create_get_update_delete_a_fitting_type(catalog_api: Any) -> None:
    created = catalog_api.post("/api/fitting-types", json=NEW_TYPE, headers=EDITOR)
    assert created.status_code == 201, created.text
    body = created.json()
    assert body["version"] == 1 and body["sealing_features"][0]["params"]["radius"] == pytest.approx(6.5)
    assert catalog_api.get(f"/api/fitting-types/{body['id']}").json() == body

    updated = catalog_api.patch(f"/api/fitting-types/{body['id']}", json={"version": 1, "notes": "measured"}, headers=EDITOR)
    assert updated.status_code == 200 and updated.json()["version"] == 2 and updated.json()["notes"] == "measured"
    assert updated.json()["sealing_features"] == body["sealing_features"]  # untouched fields keep their values

    assert catalog_api.delete(f"/api/fitting-types/{body['id']}", params={"version": 2}, headers=EDITOR).status_code == 204
    assert catalog_api.get(f"/api/fitting-types/{body['id']}").status_code == 404


def test_writes_need_an_editor_token(catalog_api: Any) -> None:
    no_token = catalog_api.post("/api/fitting-types", json=NEW_TYPE)
    assert no_token.status_code == 401 and no_token.headers["www-authenticate"] == "Bearer"
    assert no_token.json()["detail"][0]["path"] == "authorization"
    assert catalog_api.post("/api/fitting-types", json=NEW_TYPE, headers={"Authorization": "Bearer nope"}).status_code == 401
    viewer = catalog_api.post("/api/fitting-types", json=NEW_TYPE, headers=VIEWER)
    assert viewer.status_code == 403 and "editor" in viewer.json()["detail"][0]["message"]
    assert catalog_api.get("/api/fitting-types", headers=VIEWER).status_code == 200


def test_without_configured_tokens_the_api_is_read_only(make_api_client: Any, seeded_database: Database) -> None:
    client = make_api_client(api_tokens="")
    assert client.get("/api/fitting-types").status_code == 200
    assert client.post("/api/fitting-types", json=NEW_TYPE, headers=EDITOR).status_code == 401


def _with_feature(**params: Any) -> dict[str, Any]:
    feature = {"id": "f", "kind": "circle", "params": {"centre": [0, 0, 0], "radius": 3, "axis": [1, 0, 0], **params}}
    return {**NEW_TYPE, "sealing_features": [feature]}


@pytest.mark.parametrize(
    ("body", "path", "message"),
    [
        (_with_feature(radius=0), "sealing_features[0].params.radius", "must be > 0"),
        (_with_feature(axis=[1, 1, 0]), "sealing_features[0].params.axis", "norm"),
        (_with_feature(centre=[500, 0, 0]), "sealing_features[0].params.centre", "outside the part's bounds"),
        (_with_feature(diameter=3), "sealing_features[0].params.diameter", "unknown parameter"),
        (
            {**NEW_TYPE, "sealing_features": [{"id": "f", "kind": "blob", "params": {}}]},
            "sealing_features[0].kind",
            "unknown sealing primitive",
        ),
        ({**NEW_TYPE, "tube_od": 0}, "tube_od", "must be > 0"),
        ({**NEW_TYPE, "kind": "spigot"}, "kind", "must be"),
        ({**NEW_TYPE, "colour": "red"}, "colour", "unknown field"),
        (
            {**NEW_TYPE, "ports": [{"name": "a", "position": [0, 0, 0], "direction": [0, 0, 0]}]},
            "ports[0].direction",
            "zero vector",
        ),
        ({**NEW_TYPE, "name": UNION}, "name", "already exists"),
        ({**NEW_TYPE, "name": "CUA\u00004"}, "name", "control characters"),
    ],
)
def test_invalid_fitting_types_are_refused_with_the_field_path(
    catalog_api: Any, seeded_database: Database, body: dict[str, Any], path: str, message: str
) -> None:
    before = dump_database(seeded_database)
    response = catalog_api.post("/api/fitting-types", json=body, headers=EDITOR)
    assert response.status_code == (409 if message == "already exists" else 422), response.text
    problems = response.json()["detail"]
    assert any(p["path"] == path and message in p["message"] for p in problems), problems
    assert dump_database(seeded_database) == before


def test_malformed_json_is_a_422_not_a_500(catalog_api: Any) -> None:
    response = catalog_api.post("/api/fitting-types", content=b"{oops", headers={**EDITOR, "Content-Type": "application/json"})
    assert response.status_code == 422
    assert response.json()["detail"][0]["message"].startswith("malformed JSON")


def test_a_stale_version_is_refused_and_changes_nothing(catalog_api: Any, seeded_database: Database) -> None:
    type_id, version = _type_id(catalog_api, UNION)
    assert (
        catalog_api.patch(
            f"/api/fitting-types/{type_id}", json={"version": version, "notes": "first"}, headers=EDITOR
        ).status_code
        == 200
    )
    before = dump_database(seeded_database)
    stale = catalog_api.patch(f"/api/fitting-types/{type_id}", json={"version": version, "notes": "second"}, headers=EDITOR)
    assert stale.status_code == 409
    assert stale.json()["current_version"] == version + 1 and stale.json()["detail"][0]["path"] == "version"
    assert dump_database(seeded_database) == before
    assert catalog_api.get(f"/api/fitting-types/{type_id}").json()["notes"] == "first"


def test_deleting_a_used_type_is_refused_naming_layouts_and_plans(catalog_api: Any, seeded_database: Database) -> None:
    layout = create_layout(seeded_database, "bend demo", paper_bend())
    plan = create_plan(seeded_database, "bend plan", {"format": "sniffpath.plan/1", "layout": paper_bend()})
    type_id, version = _type_id(catalog_api, layout.fitting_types[0])
    before = dump_database(seeded_database)
    refused = catalog_api.delete(f"/api/fitting-types/{type_id}", params={"version": version}, headers=EDITOR)
    assert refused.status_code == 409
    assert refused.json()["used_by"] == {
        "layouts": [{"id": layout.id, "name": "bend demo"}],
        "plans": [{"id": plan.id, "name": "bend plan"}],
    }
    assert "bend demo" in refused.json()["detail"][0]["message"]
    assert dump_database(seeded_database) == before


def test_sealing_features_have_their_own_endpoints(catalog_api: Any) -> None:
    type_id, version = _type_id(catalog_api, UNION)
    base = f"/api/fitting-types/{type_id}/sealing-features"
    feature = {
        "id": "body_seam",
        "kind": "circle",
        "label": "check",
        "leak_share": 0.0,
        "params": {"centre": [0, 0, 0], "radius": 6, "axis": [1, 0, 0]},
    }
    created = catalog_api.post(base, json={"version": version, **feature}, headers=EDITOR)
    assert created.status_code == 201, created.text
    assert created.json()["fitting_type_version"] == version + 1
    assert [f["id"] for f in catalog_api.get(base).json()][-1] == "body_seam"

    bad = catalog_api.patch(
        f"{base}/body_seam",
        json={"version": version + 1, "params": {"centre": [0, 0, 0], "radius": -2, "axis": [1, 0, 0]}},
        headers=EDITOR,
    )
    assert bad.status_code == 422 and bad.json()["detail"] == [{"path": "params.radius", "message": "must be > 0, got -2"}]
    outside = catalog_api.patch(
        f"{base}/body_seam",
        json={"version": version + 1, "params": {"centre": [0, 90, 0], "radius": 2, "axis": [1, 0, 0]}},
        headers=EDITOR,
    )
    assert outside.status_code == 422 and outside.json()["detail"][0]["path"] == "params.centre"

    moved = catalog_api.patch(f"{base}/body_seam", json={"version": version + 1, "label": "body seam"}, headers=EDITOR)
    assert (
        moved.status_code == 200 and moved.json()["label"] == "body seam" and moved.json()["params"] == created.json()["params"]
    )
    duplicate = catalog_api.post(base, json={"version": version + 2, **feature}, headers=EDITOR)
    assert duplicate.status_code == 409 and duplicate.json()["detail"][0]["path"] == "id"
    assert catalog_api.delete(f"{base}/body_seam", params={"version": version + 2}, headers=EDITOR).status_code == 204
    assert catalog_api.get(f"{base}/body_seam").status_code == 404
    assert catalog_api.get(f"/api/fitting-types/{type_id}").json()["version"] == version + 3


def test_sensor_profiles_crud_and_validation(catalog_api: Any, seeded_database: Database) -> None:
    profile = {
        "name": "TCD-1",
        "t90_s": 2.0,
        "delay_s": 0.5,
        "aspirated_flow_sccm": 200,
        "threshold_ppm": 10,
        "output_unit": "ppm",
    }
    created = catalog_api.post("/api/sensor-profiles", json=profile, headers=EDITOR)
    assert created.status_code == 201 and created.json()["version"] == 1
    pid = created.json()["id"]
    before = dump_database(seeded_database)
    zero = catalog_api.patch(f"/api/sensor-profiles/{pid}", json={"version": 1, "threshold_ppm": 0}, headers=EDITOR)
    assert zero.status_code == 422 and zero.json()["detail"][0]["path"] == "threshold_ppm"
    taken = catalog_api.patch(f"/api/sensor-profiles/{pid}", json={"version": 1, "name": "XXS-H2"}, headers=EDITOR)
    assert taken.status_code == 409 and taken.json()["detail"][0]["path"] == "name"
    assert dump_database(seeded_database) == before
    faster = catalog_api.patch(f"/api/sensor-profiles/{pid}", json={"version": 1, "t90_s": 1.5}, headers=EDITOR)
    assert faster.status_code == 200 and faster.json()["t90_s"] == 1.5 and faster.json()["version"] == 2
    assert catalog_api.patch(f"/api/sensor-profiles/{pid}", json={"version": 1, "t90_s": 9}, headers=EDITOR).status_code == 409
    assert catalog_api.delete(f"/api/sensor-profiles/{pid}", params={"version": 2}, headers=EDITOR).status_code == 204
    assert catalog_api.get(f"/api/sensor-profiles/{pid}").status_code == 404


def test_failed_requests_leave_the_database_exactly_as_before(catalog_api: Any, seeded_database: Database) -> None:
    type_id, version = _type_id(catalog_api, UNION)
    layout = create_layout(seeded_database, "bend demo", paper_bend())
    used_id, used_version = _type_id(catalog_api, layout.fitting_types[0])
    features = catalog_api.get(f"/api/fitting-types/{type_id}").json()["sealing_features"]
    broken = [*features[:-1], {**features[-1], "params": {**features[-1]["params"], "radius": -1}}]
    before = dump_database(seeded_database)
    failures = [
        catalog_api.patch(f"/api/fitting-types/{type_id}", json={"version": version, "sealing_features": broken}, headers=EDITOR),
        catalog_api.patch(f"/api/fitting-types/{type_id}", json={"version": version, "name": "HyLok CUT-4-STEL"}, headers=EDITOR),
        catalog_api.patch(f"/api/fitting-types/{type_id}", json={"version": version + 5, "notes": "x"}, headers=EDITOR),
        catalog_api.patch(
            f"/api/fitting-types/{type_id}",
            json={
                "version": version,
                "body": {
                    "kind": "parametric",
                    "sections": [{"shape": "cylinder", "start": [0, 0, 0], "end": [1, 0, 0], "radius": 1}],
                },
            },
            headers=EDITOR,
        ),
        catalog_api.patch(f"/api/fitting-types/{used_id}", json={"version": used_version, "name": "renamed"}, headers=EDITOR),
        catalog_api.delete(f"/api/fitting-types/{used_id}", params={"version": used_version}, headers=EDITOR),
        catalog_api.delete(f"/api/fitting-types/{type_id}/sealing-features/nope", params={"version": version}, headers=EDITOR),
        catalog_api.patch(f"/api/fitting-types/{type_id}", json={"version": version, "notes": "x"}, headers=VIEWER),
        catalog_api.patch("/api/fitting-types/99999", json={"version": 1, "notes": "x"}, headers=EDITOR),
        catalog_api.post(
            "/api/sensor-profiles",
            json={"name": "ASM-310", "t90_s": 1, "delay_s": 1, "aspirated_flow_sccm": 1, "threshold_ppm": 1},
            headers=EDITOR,
        ),
        catalog_api.post("/api/fitting-types", json={**NEW_TYPE, "name": "nul\u0000name"}, headers=EDITOR),
    ]
    codes = [r.status_code for r in failures]
    assert all(400 <= c < 500 for c in codes), [(r.status_code, r.text) for r in failures]
    assert codes == [422, 409, 409, 422, 409, 409, 404, 403, 404, 409, 422]
    assert dump_database(seeded_database) == before
    for response in failures:
        assert isinstance(response.json()["detail"], list) and all(
            {"path", "message"} <= set(p) for p in response.json()["detail"]
        )


def test_openapi_lists_the_catalog_resources(catalog_api: Any) -> None:
    paths = catalog_api.get("/openapi.json").json()["paths"]
    for path in (
        "/api/fitting-types",
        "/api/fitting-types/{type_id}",
        "/api/fitting-types/{type_id}/sealing-features/{feature_id}",
        "/api/fitting-types/{type_id}/mesh",
        "/api/sensor-profiles/{profile_id}",
    ):
        assert path in paths
    assert json.dumps(paths["/api/fitting-types"]["post"]["responses"]["422"]).count("ErrorBody") >= 1

"""``/api/plans``: plan a stored layout with options, get, list, delete, verify, and download every export format."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from planner.exports import FORMATS
from tests.conftest import EXAMPLES
from tests.db_fixtures import EDITOR


@pytest.fixture
def client_and_layout(make_api_client: Callable[..., Any]) -> tuple[Any, int]:
    client = make_api_client()
    r = client.post("/api/layouts", files={"file": ("bend.yaml", (EXAMPLES / "paper-bend.yaml").read_bytes())}, headers=EDITOR)
    assert r.status_code == 201, r.text
    return client, int(r.json()["id"])


def test_plan_with_options_get_list_delete(client_and_layout: tuple[Any, int]) -> None:
    client, layout_id = client_and_layout
    r = client.post(
        "/api/plans",
        json={"layout_id": layout_id, "sensor": "ASM-310", "min_rate_mln_min": 50, "strategy": "bottom_up"},
        headers=EDITOR,
    )
    assert r.status_code == 201, r.text
    plan = r.json()
    assert (plan["sensor"], plan["min_rate_mln_min"], plan["strategy"]) == ("ASM-310", 50.0, "bottom_up")
    assert plan["poses"] == len(plan["plan"]["poses"]) > 10
    assert plan["plan"]["format"] == "sniffpath.plan/1" and plan["plan"]["layout"]["name"].startswith("paper validation case 2")
    kinds = {s["kind"] for s in plan["plan"]["segments"]}
    assert {"transit", "straight"} <= kinds
    assert client.get(f"/api/plans/{plan['id']}").json()["plan"] == plan["plan"]
    assert [p["id"] for p in client.get("/api/plans").json()] == [plan["id"]]
    assert client.delete(f"/api/plans/{plan['id']}", headers=EDITOR).status_code == 204
    assert client.get("/api/plans").json() == []


def test_bad_options_are_422_with_the_field(client_and_layout: tuple[Any, int]) -> None:
    client, layout_id = client_and_layout
    r = client.post("/api/plans", json={"layout_id": layout_id, "strategy": "zigzag"}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "strategy"
    r = client.post("/api/plans", json={"layout_id": layout_id, "sensor": "Sniffy"}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "sensor" and "known: ASM-310, XXS-H2" in r.text
    r = client.post("/api/plans", json={"layout_id": layout_id, "min_rate_mln_min": 0}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "min_rate_mln_min"
    assert client.post("/api/plans", json={"layout_id": 999}, headers=EDITOR).status_code == 404
    assert client.get("/api/plans").json() == []


def test_every_export_format_downloads(client_and_layout: tuple[Any, int]) -> None:
    client, layout_id = client_and_layout
    plan_id = client.post("/api/plans", json={"layout_id": layout_id}, headers=EDITOR).json()["id"]
    for fmt in FORMATS:
        r = client.get(f"/api/plans/{plan_id}/exports/{fmt}")
        assert r.status_code == 200, (fmt, r.text)
        assert r.headers["content-disposition"].startswith('attachment; filename="paper-validation-case-2-pipe-bend-demonstrator')
        assert len(r.content) > 100
    assert client.get(f"/api/plans/{plan_id}/exports/csv", params={"units": "mm"}).text.startswith("index,time_s,x_mm")
    r = client.get(f"/api/plans/{plan_id}/exports/pdf")
    assert r.status_code == 404 and "known: json, csv" in r.json()["detail"][0]["message"]
    r = client.get(f"/api/plans/{plan_id}/exports/csv", params={"frame": "nope"})
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "frame"


def test_verify_reports_every_feature_and_the_straight_baseline(client_and_layout: tuple[Any, int]) -> None:
    client, layout_id = client_and_layout
    plan = client.post("/api/plans", json={"layout_id": layout_id}, headers=EDITOR).json()
    r = client.post(f"/api/plans/{plan['id']}/verify", headers=EDITOR)
    assert r.status_code == 200, r.text
    report = r.json()
    assert isinstance(report["verified"], bool)
    union_features = {f["feature_id"] for f in report["features"] if f["component_id"] == "union_low"}
    assert union_features == {"nut_a_tube", "nut_a_body", "nut_b_tube", "nut_b_body"}
    for f in report["features"]:
        assert f["worst_sm_kons"] >= 0 and 0 <= f["detection_probability"] <= 1
    baseline = report["baseline_straight"]
    assert {(f["component_id"], f["feature_id"]) for f in baseline["features"]} == {
        (f["component_id"], f["feature_id"]) for f in report["features"]
    }
    assert isinstance(baseline["verified"], bool)
    assert client.post(f"/api/plans/{plan['id']}/verify", headers=EDITOR).json() == report  # kept, not recomputed


def test_plans_are_repaired_unless_asked_for_a_draft(make_api_client: Callable[..., Any], tmp_path: Any) -> None:
    """A small generated plant has a run that misses the margin at the table's speed: repair slows it."""
    import yaml

    from planner.examples import electrolyzer

    client = make_api_client()
    body = yaml.safe_dump(electrolyzer(2, seed=0)).encode()
    r = client.post("/api/layouts", files={"file": ("plant.yaml", body)}, headers=EDITOR)
    assert r.status_code == 201, r.text
    layout_id = int(r.json()["id"])
    repaired = client.post("/api/plans", json={"layout_id": layout_id}, headers=EDITOR).json()["plan"]
    draft = client.post("/api/plans", json={"layout_id": layout_id, "repair": False}, headers=EDITOR).json()["plan"]
    notes = [w for w in repaired["warnings"] if "to reach SM_kons" in w]
    assert notes and not [w for w in draft["warnings"] if "to reach SM_kons" in w]
    assert repaired["totals"]["duration_s"] > draft["totals"]["duration_s"]
    r = client.post("/api/plans", json={"layout_id": layout_id, "repair": "maybe"}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "repair"

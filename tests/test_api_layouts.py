"""``/api/layouts``: upload JSON or YAML (multipart or raw body), list, get, delete; bad files are 422s with field paths."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from tests.conftest import EXAMPLES
from tests.db_fixtures import EDITOR, VIEWER


def test_upload_multipart_yaml_and_raw_json_then_list_get_delete(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    r = client.post("/api/layouts", files={"file": ("bend.yaml", (EXAMPLES / "paper-bend.yaml").read_bytes())}, headers=EDITOR)
    assert r.status_code == 201, r.text
    bend = r.json()
    assert (bend["name"], bend["pipes"], bend["fittings"]) == ("paper validation case 2: pipe-bend demonstrator", 3, 2)
    assert bend["fitting_types"] == ["HyLok CUA-4-STEL"] and bend["document"]["format"] == "sniffpath.layout/1"

    raw = (EXAMPLES / "paper-bend.json").read_bytes()
    r = client.post(
        "/api/layouts", content=raw, params={"name": "raw bend"}, headers={**EDITOR, "Content-Type": "application/json"}
    )
    assert r.status_code == 201, r.text
    assert r.json()["name"] == "raw bend"

    listed = client.get("/api/layouts").json()
    assert [x["name"] for x in listed] == [bend["name"], "raw bend"] and "document" not in listed[0]
    assert client.get(f"/api/layouts/{bend['id']}").json()["document"] == bend["document"]

    assert client.delete(f"/api/layouts/{bend['id']}", headers=EDITOR).status_code == 204
    assert client.get(f"/api/layouts/{bend['id']}").status_code == 404
    assert [x["name"] for x in client.get("/api/layouts").json()] == ["raw bend"]


def test_bad_uploads_name_the_field_and_store_nothing(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    doc = json.loads((EXAMPLES / "paper-bend.json").read_text())
    doc["components"][0]["axis"] = [[0, 0, 0]]
    doc["components"][1]["fitting_type"] = "Nope 1"
    r = client.post("/api/layouts", files={"file": ("bad.json", json.dumps(doc).encode())}, headers=EDITOR)
    assert r.status_code == 422
    problems = r.json()["detail"]
    assert {"path": "components[0].axis", "message": "needs at least 2 points, got 1"} in problems

    del doc["components"][0]
    doc["components"][0]["fitting_type"] = "Nope 1"
    r = client.post("/api/layouts", files={"file": ("bad.json", json.dumps(doc).encode())}, headers=EDITOR)
    assert r.status_code == 422
    assert r.json()["detail"][0]["path"] == "components[0].fitting_type"
    assert "unknown fitting type 'Nope 1'; known: HyLok CUA-4-STEL" in r.json()["detail"][0]["message"]

    r = client.post("/api/layouts", files={"file": ("bad.yaml", b"format: sniffpath.layout/1\nname: [x\n")}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["message"].startswith("malformed YAML at line")
    r = client.post("/api/layouts", content=b"", headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "file"
    assert client.get("/api/layouts").json() == []


def test_writes_need_a_token_reads_do_not(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    files = {"file": ("bend.yaml", (EXAMPLES / "paper-bend.yaml").read_bytes())}
    assert client.post("/api/layouts", files=files).status_code == 401
    assert client.post("/api/layouts", files=files, headers=VIEWER).status_code == 403
    assert client.get("/api/layouts").status_code == 200

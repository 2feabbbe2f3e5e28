"""Access control: every non-GET route needs a token, roles viewer < planner < editor < admin, stored hashed tokens."""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from fastapi import routing as fastapi_routing
from fastapi.routing import APIRoute

from db.engine import Database, connect, sqlite_url
from db.migrate import downgrade, upgrade
from db.seed import seed
from db.tokens import create_token, list_tokens, revoke_token, role_of_stored_token, token_digest
from planner.errors import InputError
from server.security import DEFAULT_WRITE_ROLE, SAFE_METHODS, required_role
from sniffpath.settings import ROLES, get_settings
from tests.conftest import run_cli
from tests.db_fixtures import dump_database

TOKENS = {role: f"{role}-token-for-hardening-tests" for role in ROLES}
AUTH = {role: {"Authorization": f"Bearer {token}"} for role, token in TOKENS.items()}
ALL_TOKENS = ",".join(f"{token}:{role}" for role, token in TOKENS.items())


@pytest.fixture
def api(make_api_client: Callable[..., Any]) -> Any:
    """A client whose settings know one bootstrap token per role."""
    return make_api_client(api_tokens=ALL_TOKENS)


def _concrete(path: str) -> str:
    """A request path for a route path: every {parameter} becomes 1."""
    return re.sub(r"\{[^}]+\}", "1", path)


def all_routes(app: Any) -> list[Any]:
    """Every route of ``app``, included routers flattened (FastAPI >= 0.16x keeps them nested in app.routes)."""
    iterate = getattr(fastapi_routing, "iter_route_contexts", None)
    if iterate is None:
        return list(app.routes)
    return list(iterate(app.routes))


def _write_routes(app: Any) -> list[tuple[str, str]]:
    out = set()
    for route in all_routes(app):
        original = getattr(route, "original_route", route)
        if isinstance(original, APIRoute):
            out |= {(method, str(route.path)) for method in route.methods or () if method not in SAFE_METHODS}
    return sorted(out)


def test_every_non_get_route_needs_a_token(api: Any) -> None:
    # Enumerates the app's routes, so routes added later are checked without editing this test.
    routes = _write_routes(api.app)
    assert len(routes) >= 10, routes
    for method, path in routes:
        url = _concrete(path)
        r = api.request(method, url, json={})
        assert r.status_code == 401, (method, path, r.status_code, r.text)
        assert r.headers["www-authenticate"] == "Bearer"
        assert "API token" in r.json()["detail"][0]["message"]
        bad = api.request(method, url, json={}, headers={"Authorization": "Bearer not-a-token"})
        assert bad.status_code == 401, (method, path)
        needed = required_role(method, path, api.app.state.settings)
        assert needed in ROLES, (method, path)
        weaker = [r for r in ROLES if ROLES.index(r) < ROLES.index(needed)]
        for role in weaker:
            refused = api.request(method, url, json={}, headers=AUTH[role])
            assert refused.status_code == 403, (method, path, role, refused.text)
            assert needed in refused.json()["detail"][0]["message"]


def test_the_policy_names_the_roles_of_the_issue() -> None:
    s = get_settings()
    assert required_role("POST", "/api/fitting-types", s) == "editor"
    assert required_role("PUT", "/api/fitting-types/3/mesh", s) == "editor"
    assert required_role("DELETE", "/api/sensor-profiles/2", s) == "editor"
    assert required_role("POST", "/api/layouts", s) == "planner"
    assert required_role("POST", "/api/plans", s) == "planner"
    assert required_role("POST", "/api/tokens", s) == "admin"
    assert required_role("GET", "/api/tokens", s) == "admin"
    assert required_role("POST", "/api/something-new", s) == DEFAULT_WRITE_ROLE
    assert required_role("POST", "/api/fitting-typesX", s) == DEFAULT_WRITE_ROLE  # prefixes match whole segments
    assert required_role("GET", "/api/fitting-types", s) is None
    assert required_role("GET", "/api/health", get_settings(read_access="token")) is None
    assert required_role("GET", "/api/fitting-types", get_settings(read_access="token")) == "viewer"


def test_roles_are_ordered(api: Any) -> None:
    body = {"name": "Probe ASM", "t90_s": 1, "delay_s": 1, "aspirated_flow_sccm": 60, "threshold_ppm": 50}
    for role in ("viewer", "planner"):
        assert api.post("/api/sensor-profiles", json=body, headers=AUTH[role]).status_code == 403
    assert api.post("/api/sensor-profiles", json=body, headers=AUTH["editor"]).status_code == 201
    assert api.post("/api/sensor-profiles", json={**body, "name": "Probe 2"}, headers=AUTH["admin"]).status_code == 201
    for role in ("viewer", "planner", "editor"):
        assert api.get("/api/tokens", headers=AUTH[role]).status_code == 403
    assert api.get("/api/tokens").status_code == 401


def test_stored_tokens_over_the_api_are_hashed_and_revocable(api: Any, seeded_database: Database) -> None:
    created = api.post("/api/tokens", json={"role": "editor", "name": "QA lab"}, headers=AUTH["admin"])
    assert created.status_code == 201, created.text
    secret, token_id = created.json()["token"], created.json()["id"]
    assert secret.startswith("sp_") and len(secret) > 40
    dump = json.dumps(dump_database(seeded_database), default=str)
    assert secret not in dump and hashlib.sha256(secret.encode()).hexdigest() in dump
    listed = api.get("/api/tokens", headers=AUTH["admin"]).json()
    assert [t["name"] for t in listed] == ["QA lab"] and "token" not in listed[0]

    body = {"name": "Stored token profile", "t90_s": 1, "delay_s": 1, "aspirated_flow_sccm": 60, "threshold_ppm": 50}
    mine = {"Authorization": f"Bearer {secret}"}
    assert api.post("/api/sensor-profiles", json=body, headers=mine).status_code == 201
    assert api.delete(f"/api/tokens/{token_id}", headers=AUTH["admin"]).json()["revoked_at"] is not None
    again = api.post("/api/sensor-profiles", json={**body, "name": "after revoke"}, headers=mine)
    assert again.status_code == 401 and "revoked" in again.json()["detail"][0]["message"]
    assert api.delete("/api/tokens/999", headers=AUTH["admin"]).status_code == 404
    bad = api.post("/api/tokens", json={"role": "root"}, headers=AUTH["admin"])
    assert bad.status_code == 422 and bad.json()["detail"][0]["path"] == "role"


def test_reads_can_require_a_token(make_api_client: Callable[..., Any]) -> None:
    api = make_api_client(api_tokens=ALL_TOKENS, read_access="token")
    assert api.get("/api/fitting-types").status_code == 401
    assert api.get("/api/fitting-types", headers=AUTH["viewer"]).status_code == 200
    assert api.get("/api/health").status_code == 200


def test_a_cookie_token_writes_only_from_the_sites_own_pages(api: Any) -> None:
    body = {"name": "Cookie profile", "t90_s": 1, "delay_s": 1, "aspirated_flow_sccm": 60, "threshold_ppm": 50}
    api.cookies.set("sniffpath_token", TOKENS["editor"])
    try:
        cross = api.post("/api/sensor-profiles", json=body, headers={"Origin": "https://evil.example"})
        assert cross.status_code == 403 and "Origin" in cross.json()["detail"][0]["message"]
        assert api.post("/api/sensor-profiles", json=body).status_code == 403  # no Origin: refused too
        same = api.post("/api/sensor-profiles", json=body, headers={"Origin": "http://testserver"})
        assert same.status_code == 201, same.text
    finally:
        api.cookies.clear()


def test_token_repository(database: Database) -> None:
    record, secret = create_token(database, "planner", "robot cell 2")
    assert role_of_stored_token(database, secret) == "planner"
    assert role_of_stored_token(database, secret + "x") is None
    assert role_of_stored_token(database, "not-ours") is None
    revoke_token(database, record.id)
    first = list_tokens(database)[0].revoked_at
    assert role_of_stored_token(database, secret) is None
    assert revoke_token(database, record.id).revoked_at == first  # idempotent
    assert list_tokens(database, include_revoked=False) == []


def test_an_expired_token_is_refused_and_listed_as_inactive(database: Database) -> None:
    from datetime import timedelta

    from sqlalchemy import update

    from db.base import utc_now
    from db.models import ApiTokenRow

    record, secret = create_token(database, "planner", "contractor", lifetime=timedelta(days=30))
    assert record.expires_at is not None and timedelta(days=29.9) < record.expires_at - record.created_at <= timedelta(days=30)
    assert role_of_stored_token(database, secret) == "planner" and record.active
    lasting, forever = create_token(database, "viewer", "wall screen")
    assert lasting.expires_at is None
    with database.writing() as session:  # thirty days later
        session.execute(
            update(ApiTokenRow).where(ApiTokenRow.id == record.id).values(expires_at=utc_now() - timedelta(seconds=1))
        )
    assert role_of_stored_token(database, secret) is None
    assert role_of_stored_token(database, forever) == "viewer"
    assert [t.name for t in list_tokens(database, include_revoked=False)] == ["wall screen"]
    assert [t.active for t in list_tokens(database)] == [False, True]
    for bad in (timedelta(0), timedelta(days=-1), timedelta(days=4000)):
        with pytest.raises(InputError, match="lifetime: must be more than 0 and at most 3650 days"):
            create_token(database, "viewer", "x", lifetime=bad)


def test_token_expiry_over_the_api(api: Any, seeded_database: Database) -> None:
    from sqlalchemy import update

    from db.base import utc_now
    from db.models import ApiTokenRow

    created = api.post("/api/tokens", json={"role": "editor", "name": "audit", "expires_in_days": 1}, headers=AUTH["admin"])
    assert created.status_code == 201, created.text
    assert created.json()["expires_at"] is not None and created.json()["active"] is True
    mine = {"Authorization": f"Bearer {created.json()['token']}"}
    body = {"name": "Expiry profile", "t90_s": 1, "delay_s": 1, "aspirated_flow_sccm": 60, "threshold_ppm": 50}
    assert api.post("/api/sensor-profiles", json=body, headers=mine).status_code == 201
    with seeded_database.writing() as session:
        session.execute(update(ApiTokenRow).where(ApiTokenRow.id == created.json()["id"]).values(expires_at=utc_now()))
    late = api.post("/api/sensor-profiles", json={**body, "name": "too late"}, headers=mine)
    assert late.status_code == 401 and "expired" in late.json()["detail"][0]["message"]
    assert [t["active"] for t in api.get("/api/tokens", headers=AUTH["admin"]).json()] == [False]
    for days in (0, -2, 4000):
        bad = api.post("/api/tokens", json={"role": "viewer", "expires_in_days": days}, headers=AUTH["admin"])
        assert bad.status_code == 422 and bad.json()["detail"][0]["path"] == "expires_in_days", bad.text


def test_token_cli(tmp_path: Path) -> None:
    url = sqlite_url(tmp_path / "cli.db")
    assert run_cli("token", "--database-url", url, "list").code == 2  # no schema yet: says so
    upgrade(url)
    created = run_cli("token", "--database-url", url, "create", "--role", "admin", "--name", "ops")
    assert created.code == 0, created.stderr
    secret = created.stdout.strip()
    assert secret.startswith("sp_") and "shown only now" in created.stderr
    db = connect(url)
    try:
        assert role_of_stored_token(db, secret) == "admin"
    finally:
        db.dispose()
    listed = json.loads(run_cli("token", "--database-url", url, "list").stdout)
    assert listed[0]["role"] == "admin" and listed[0]["revoked_at"] is None and secret not in json.dumps(listed)
    assert run_cli("token", "--database-url", url, "revoke", str(listed[0]["id"])).code == 0
    assert json.loads(run_cli("token", "--database-url", url, "list", "--active").stdout) == []
    missing = run_cli("token", "--database-url", url, "revoke", "42")
    assert missing.code == 2 and "no API token with id 42" in missing.stderr
    assert run_cli("token", "--database-url", url, "create", "--role", "root").code == 2
    dated = run_cli("token", "--database-url", url, "create", "--role", "viewer", "--expires-in-days", "7")
    assert dated.code == 0 and "valid until" in dated.stderr, dated.stderr
    (listed_dated,) = [t for t in json.loads(run_cli("token", "--database-url", url, "list", "--active").stdout)]
    assert listed_dated["expires_at"] is not None and listed_dated["active"] is True
    never = run_cli("token", "--database-url", url, "create", "--role", "viewer", "--expires-in-days", "0")
    assert never.code == 2 and "--expires-in-days must be more than 0" in never.stderr


def test_r0003_keeps_existing_rows_both_ways(database_url: str) -> None:
    upgrade(database_url, "r0002")
    db = connect(database_url)
    try:
        seed(db)
        before = dump_database(db)
        upgrade(database_url, "r0003")
        after = dump_database(db)
        assert after.pop("api_tokens") == []
        assert {t: rows for t, rows in after.items() if t != "alembic_version"} == {
            t: rows for t, rows in before.items() if t != "alembic_version"
        }
        upgrade(database_url)  # a token stored by today's code goes down through every revision to r0002
        create_token(db, "viewer", "kept")
        downgrade(database_url, "r0002")
        down = dump_database(db)
        assert "api_tokens" not in down
        assert {t: r for t, r in down.items() if t != "alembic_version"} == {
            t: r for t, r in before.items() if t != "alembic_version"
        }
    finally:
        db.dispose()


def test_r0006_tokens_stored_before_it_last_until_revoked_and_survive_both_ways(database_url: str) -> None:
    from sqlalchemy import text

    from db.base import utc_now

    upgrade(database_url, "r0005")
    db = connect(database_url)
    try:
        with db.engine.begin() as conn:  # as r0005 stored it: no expires_at column yet
            conn.execute(
                text("INSERT INTO api_tokens (name, role, token_sha256, created_at) VALUES ('old', 'editor', :d, :t)"),
                {"d": token_digest("sp_" + "a" * 43), "t": utc_now()},
            )
        upgrade(database_url, "r0006")
        (old,) = list_tokens(db)
        assert old.expires_at is None and old.active
        assert role_of_stored_token(db, "sp_" + "a" * 43) == "editor"
        downgrade(database_url, "r0005")
        with db.engine.connect() as conn:
            assert conn.execute(text("SELECT name, role FROM api_tokens")).all() == [("old", "editor")]
    finally:
        db.dispose()


def test_websockets_need_a_token_where_reads_do(make_api_client: Callable[..., Any]) -> None:
    """With SNIFFPATH_READ_ACCESS=token the live-reading stream and the viewer's relay are reads like any other:
    refused at the handshake without a token, or with the page cookie from another site (the viewer's opening
    with a token is in tests/test_web_browser.py)."""
    from starlette.websockets import WebSocketDisconnect

    api = make_api_client(api_tokens=ALL_TOKENS, read_access="token")
    for path in ("/api/simulate/stream", "/viewer", "/viewer/plans/1"):
        with pytest.raises(WebSocketDisconnect) as refused, api.websocket_connect(path):
            pass
        assert refused.value.code == 1008, path
    with (
        pytest.raises(WebSocketDisconnect),
        api.websocket_connect("/api/simulate/stream", headers={"Authorization": "Bearer sp_wrong"}),
    ):
        pass

    def answers(**kwargs: Any) -> None:
        with api.websocket_connect("/api/simulate/stream", **kwargs) as ws:
            ws.send_json({"sensor": "nope"})
            assert ws.receive_json()["detail"][0]["path"] == "sensor"

    answers(headers=AUTH["viewer"])
    api.cookies.set("sniffpath_token", TOKENS["viewer"])
    try:
        answers(headers={"Origin": "http://testserver"})  # the site's own page
        with (
            pytest.raises(WebSocketDisconnect),
            api.websocket_connect("/api/simulate/stream", headers={"Origin": "https://evil.example"}),
        ):
            pass
    finally:
        api.cookies.clear()
    with make_api_client(api_tokens=ALL_TOKENS).websocket_connect("/api/simulate/stream") as ws:  # open reads: no token
        ws.send_json({"sensor": "nope"})
        assert ws.receive_json()["detail"][0]["path"] == "sensor"

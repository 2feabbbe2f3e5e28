"""Settings: one documented table generated from the class, placeholder secrets refused, CORS closed by default."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import ValidationError

from sniffpath.settings import Settings, env_name, get_settings, settings_markdown, settings_rows
from tests.conftest import ROOT, run_cli


def test_docs_settings_md_is_the_generated_table() -> None:
    # Regenerate with: sniffpath settings --markdown > docs/settings.md
    assert (ROOT / "docs" / "settings.md").read_text(encoding="utf-8") == settings_markdown()


def test_every_setting_is_documented_and_listed() -> None:
    rows = {var for var, _, _ in settings_rows()}
    assert rows == {env_name(name) for name in Settings.model_fields}
    for name, field in Settings.model_fields.items():
        assert field.description and len(field.description) > 20, f"{name} needs a description"
    out = run_cli("settings")
    assert out.code == 0 and out.stdout == settings_markdown()


def test_defaults_are_safe(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in Settings.model_fields:
        monkeypatch.delenv(env_name(name), raising=False)
    settings = get_settings()
    assert settings.origins() == []  # CORS closed
    assert settings.viewer_host == "127.0.0.1" and settings.host == "127.0.0.1"
    assert settings.read_access == "open" and settings.token_roles() == {}
    assert settings.request_timeout_s > 0 and settings.max_upload_bytes >= settings.max_mesh_bytes


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"api_tokens": "changeme:admin"}, "production token"),
        ({"api_tokens": "short-token:admin"}, "production token"),
        ({"api_tokens": "admin" * 6 + ":admin", "database_url": "postgresql+psycopg://u:changeme@db/x"}, "database password"),
        ({"database_url": "postgresql+psycopg://u:password@db/x"}, "database password"),
    ],
)
def test_production_refuses_placeholder_secrets(values: dict[str, Any], message: str) -> None:
    with pytest.raises(ValidationError, match=message):
        get_settings(environment="production", **values)
    get_settings(environment="development", **values)  # development accepts them


def test_production_accepts_real_secrets() -> None:
    token = "a" * 40
    s = get_settings(environment="production", api_tokens=f"{token}:admin", database_url="postgresql+psycopg://u:Xk29fQ7vLp@db/x")
    assert s.token_roles() == {token: "admin"}


def test_settings_check_names_the_variable(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SNIFFPATH_MAX_POSES", "-3")
    out = run_cli("settings", "--check")
    assert out.code == 2 and "SNIFFPATH_MAX_POSES" in out.stderr
    monkeypatch.setenv("SNIFFPATH_MAX_POSES", "10")
    assert run_cli("settings", "--check").code == 0


@pytest.mark.parametrize("origins", ["example.org", "https://a.example/"])
def test_malformed_origins_are_refused(origins: str) -> None:
    with pytest.raises(ValidationError, match="cors_origins"):
        get_settings(cors_origins=origins)


def test_cors_is_closed_by_default_and_opens_only_for_the_listed_origins(make_api_client: Any) -> None:
    closed = make_api_client()
    r = closed.get("/api/fitting-types", headers={"Origin": "https://evil.example"})
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    pre = closed.options(
        "/api/fitting-types", headers={"Origin": "https://evil.example", "Access-Control-Request-Method": "POST"}
    )
    assert "access-control-allow-origin" not in pre.headers

    opened = make_api_client(cors_origins="https://plant.example")
    r = opened.get("/api/fitting-types", headers={"Origin": "https://plant.example"})
    assert r.headers["access-control-allow-origin"] == "https://plant.example"
    pre = opened.options(
        "/api/fitting-types",
        headers={
            "Origin": "https://plant.example",
            "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization",
        },
    )
    assert pre.status_code == 200 and pre.headers["access-control-allow-origin"] == "https://plant.example"
    other = opened.get("/api/fitting-types", headers={"Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in other.headers

"""Settings: the database URL and API tokens come from SNIFFPATH_* variables, built on demand."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from sniffpath.settings import get_settings, parse_api_tokens


def test_defaults_and_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("SNIFFPATH_DATABASE_URL", raising=False)
    monkeypatch.delenv("SNIFFPATH_API_TOKENS", raising=False)
    assert get_settings().database_url == "sqlite:///data/sniffpath.db"
    assert get_settings().token_roles() == {}
    monkeypatch.setenv("SNIFFPATH_DATABASE_URL", "postgresql+psycopg://u@h/db")
    monkeypatch.setenv("SNIFFPATH_API_TOKENS", "tok1:editor, tok2:viewer")
    settings = get_settings()
    assert settings.database_url == "postgresql+psycopg://u@h/db"
    assert settings.token_roles() == {"tok1": "editor", "tok2": "viewer"}
    assert "tok1" not in repr(settings)  # tokens are secrets
    assert get_settings(database_url="sqlite:///x.db").database_url == "sqlite:///x.db"


@pytest.mark.parametrize(
    ("spec", "message"), [("tok1", "expected TOKEN:ROLE"), ("tok1:root", "role must be one of viewer, planner, editor, admin")]
)
def test_malformed_token_lists_are_refused(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_api_tokens(spec)
    with pytest.raises(ValidationError, match=message):
        get_settings(api_tokens=spec)


def test_production_refuses_placeholder_tokens() -> None:
    with pytest.raises(ValidationError, match="production token"):
        get_settings(environment="production", api_tokens="changeme:editor")
    strong = "x" * 32
    assert get_settings(environment="production", api_tokens=f"{strong}:editor").token_roles() == {strong: "editor"}

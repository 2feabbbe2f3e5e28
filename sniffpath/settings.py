"""Runtime settings: one pydantic-settings class, read from ``SNIFFPATH_*`` environment variables.

Build it with :func:`get_settings` when needed (never at import time), so tests and
commands can pass their own values. Names:

``SNIFFPATH_DATABASE_URL``
    SQLAlchemy URL; default ``sqlite:///data/sniffpath.db`` (relative to the working
    folder, as ``make run``'s ``data/``). PostgreSQL: ``postgresql+psycopg://user@host/db``.
``SNIFFPATH_API_TOKENS``
    Bearer tokens of the REST API with their role, ``"tok1:editor,tok2:viewer"``.
    Reads are open; writes need an ``editor`` token. Empty: the API is read-only.
``SNIFFPATH_ENVIRONMENT``
    ``development`` (default) or ``production``; production refuses short or
    placeholder tokens.
``SNIFFPATH_MAX_MESH_BYTES``
    Largest accepted mesh upload (default 50 MB).
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

ROLES: tuple[str, ...] = ("viewer", "editor")
"""API roles, weakest first; a role may do what the ones before it may."""

PLACEHOLDER_TOKENS = frozenset({"changeme", "change-me", "secret", "token", "password", "test", "editor", "viewer"})
MIN_PRODUCTION_TOKEN_LENGTH = 24


def parse_api_tokens(spec: str) -> dict[str, str]:
    """``"tok1:editor,tok2:viewer"`` -> ``{"tok1": "editor", "tok2": "viewer"}``; ValueError names the bad entry."""
    tokens: dict[str, str] = {}
    for k, entry in enumerate(e.strip() for e in spec.split(",")):
        if not entry:
            continue
        token, sep, role = entry.rpartition(":")
        if not sep or not token:
            raise ValueError(f"api_tokens entry {k + 1}: expected TOKEN:ROLE")
        if role not in ROLES:
            raise ValueError(f"api_tokens entry {k + 1}: role must be one of {', '.join(ROLES)}, got {role!r}")
        tokens[token] = role
    return tokens


class Settings(BaseSettings):
    """SniffPath's settings (see the module docstring for the environment variables)."""

    model_config = SettingsConfigDict(env_prefix="SNIFFPATH_", extra="ignore")

    environment: Literal["development", "production"] = "development"
    database_url: str = "sqlite:///data/sniffpath.db"
    api_tokens: SecretStr = Field(default=SecretStr(""), description='Bearer tokens and roles, "tok1:editor,tok2:viewer".')
    max_mesh_bytes: int = Field(default=50 * 1024 * 1024, gt=0)

    @model_validator(mode="after")
    def _tokens_are_usable(self) -> Settings:
        tokens = parse_api_tokens(self.api_tokens.get_secret_value())
        if self.environment == "production":
            for token in tokens:
                if token.lower() in PLACEHOLDER_TOKENS or len(token) < MIN_PRODUCTION_TOKEN_LENGTH:
                    raise ValueError(
                        f"api_tokens: a production token must be at least {MIN_PRODUCTION_TOKEN_LENGTH} characters and not a placeholder"
                    )
        return self

    def token_roles(self) -> dict[str, str]:
        """Token -> role."""
        return parse_api_tokens(self.api_tokens.get_secret_value())


def get_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with ``overrides`` (field names) taking precedence."""
    return Settings(**overrides)

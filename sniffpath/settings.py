"""Runtime settings: one pydantic-settings class, read from ``SNIFFPATH_*`` environment variables.

Build it with :func:`get_settings` when needed (never at import time), so tests and
commands can pass their own values. Every field's ``description`` is the
documentation: ``sniffpath settings`` prints the table of environment variables,
defaults and meanings from this class, and ``docs/settings.md`` is that output
(a test keeps them equal, so the docs cannot drift).

Secrets refuse placeholder values outside development: in ``production`` the
bootstrap tokens of ``SNIFFPATH_API_TOKENS`` must be long and not a placeholder,
and the database URL must not carry a placeholder password.
"""

from __future__ import annotations

from typing import Any, Literal
from urllib.parse import urlsplit

from pydantic import Field, SecretStr, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

ROLES: tuple[str, ...] = ("viewer", "planner", "editor", "admin")
"""API roles, weakest first; a role may do what the ones before it may."""

PLACEHOLDER_TOKENS = frozenset(
    {"changeme", "change-me", "change_me", "secret", "token", "password", "test", "editor", "viewer", "planner", "admin", "xxx"}
)
MIN_PRODUCTION_TOKEN_LENGTH = 24
ENV_PREFIX = "SNIFFPATH_"


def role_rank(role: str) -> int:
    """Position of ``role`` in :data:`ROLES` (higher may do more); ValueError for an unknown role."""
    return ROLES.index(role)


def is_placeholder(secret: str) -> bool:
    """True for values that are obviously not a real secret (``changeme``, ``secret``, ...)."""
    return secret.strip().lower() in PLACEHOLDER_TOKENS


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


def parse_origins(spec: str) -> list[str]:
    """``"https://a.example, https://b.example"`` -> the list; ValueError for an entry that is not an origin."""
    origins = [o.strip() for o in spec.split(",") if o.strip()]
    for origin in origins:
        if origin != "*" and not origin.startswith(("http://", "https://")):
            raise ValueError(f"cors_origins: {origin!r} is not an origin (scheme://host[:port]) or *")
        if origin.endswith("/"):
            raise ValueError(f"cors_origins: {origin!r} must not end with '/' (browsers send origins without it)")
    return origins


class Settings(BaseSettings):
    """SniffPath's settings; each field is the environment variable ``SNIFFPATH_<NAME>``."""

    model_config = SettingsConfigDict(env_prefix=ENV_PREFIX, extra="ignore")

    environment: Literal["development", "production"] = Field(
        default="development",
        description="`development` or `production`; production refuses placeholder secrets (tokens, database password).",
    )
    database_url: str = Field(
        default="sqlite:///data/sniffpath.db",
        description="SQLAlchemy URL of the database; relative SQLite paths are from the working folder. "
        "PostgreSQL: `postgresql+psycopg://user:password@host/db`.",
    )
    api_tokens: SecretStr = Field(
        default=SecretStr(""),
        description="Bootstrap tokens with roles, `tok1:admin,tok2:editor` (roles: viewer, planner, editor, admin). "
        "Use one admin token to create stored tokens with `sniffpath token create`; empty: only stored tokens.",
    )
    read_access: Literal["open", "token"] = Field(
        default="open",
        description="`open`: GET requests need no token; `token`: every /api request but /api/health needs a viewer token.",
    )
    cors_origins: str = Field(
        default="",
        description="Comma-separated browser origins allowed to call the API cross-site; empty (default): no CORS headers at all.",
    )
    host: str = Field(
        default="127.0.0.1", description="Address the web server binds (`docker/start.sh`); the container sets 0.0.0.0."
    )
    port: int = Field(default=8000, ge=1, le=65535, description="Port of the web server (`docker/start.sh`).")
    viewer_host: str = Field(
        default="127.0.0.1",
        description="Address the viser viewer binds; keep loopback: browsers reach it through the server's /viewer relay.",
    )
    max_upload_bytes: int = Field(
        default=64 * 1024 * 1024, gt=0, description="Largest request body in bytes (any route); larger is refused with 413."
    )
    max_mesh_bytes: int = Field(default=50 * 1024 * 1024, gt=0, description="Largest mesh upload in bytes (413 above).")
    max_components: int = Field(default=20_000, gt=0, description="Most components a layout in a request may have (413 above).")
    max_poses: int = Field(default=500_000, gt=0, description="Most poses a plan in a request may have (413 above).")
    request_timeout_s: float = Field(
        default=300.0, gt=0, description="Longest a request may take before the server answers 503 (seconds)."
    )

    @model_validator(mode="after")
    def _secrets_are_usable(self) -> Settings:
        tokens = parse_api_tokens(self.api_tokens.get_secret_value())
        parse_origins(self.cors_origins)
        if self.environment == "production":
            for token in tokens:
                if is_placeholder(token) or len(token) < MIN_PRODUCTION_TOKEN_LENGTH:
                    raise ValueError(
                        f"api_tokens: a production token must be at least {MIN_PRODUCTION_TOKEN_LENGTH} characters and not a placeholder"
                    )
            password = urlsplit(self.database_url).password
            if password is not None and (is_placeholder(password) or not password):
                raise ValueError("database_url: a production database password must not be a placeholder")
        return self

    def token_roles(self) -> dict[str, str]:
        """Token -> role."""
        return parse_api_tokens(self.api_tokens.get_secret_value())

    def origins(self) -> list[str]:
        """The CORS origins, [] when CORS is closed."""
        return parse_origins(self.cors_origins)


def get_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with ``overrides`` (field names) taking precedence."""
    return Settings(**overrides)


def env_name(field: str) -> str:
    """The environment variable of a settings field: ``database_url`` -> ``SNIFFPATH_DATABASE_URL``."""
    return ENV_PREFIX + field.upper()


def settings_rows() -> list[tuple[str, str, str]]:
    """(environment variable, default, meaning) per field, in declaration order; secrets show no default."""
    rows = []
    for name, field in Settings.model_fields.items():
        default = field.default
        if isinstance(default, SecretStr):
            shown = "(empty)" if not default.get_secret_value() else "(set)"
        elif default == "":
            shown = "(empty)"
        else:
            shown = f"`{default}`"
        rows.append((env_name(name), shown, field.description or ""))
    return rows


def settings_markdown() -> str:
    """``docs/settings.md``: the settings table generated from :class:`Settings`."""
    lines = [
        "# Settings",
        "",
        "<!-- Generated by `sniffpath settings --markdown > docs/settings.md`; a test compares it with sniffpath/settings.py. -->",
        "",
        "Every setting is an environment variable; `sniffpath settings --check` validates the current environment.",
        "",
        "| variable | default | meaning |",
        "| --- | --- | --- |",
    ]
    for var, default, meaning in settings_rows():
        escaped = meaning.replace("|", "\\|")  # a pipe would end the table cell
        lines.append(f"| `{var}` | {default} | {escaped} |")
    return "\n".join(lines) + "\n"

"""Request dependencies as ``Annotated`` aliases: settings, the database, and the editor check.

Reads are open. Writes need ``Authorization: Bearer <token>`` with a token whose
role is ``editor`` (tokens come from ``SNIFFPATH_API_TOKENS`` for now): no or an
unknown token is 401, a ``viewer`` token 403.
"""

from __future__ import annotations

import hmac
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from db.engine import Database
from sniffpath.settings import Settings


def get_app_settings(request: Request) -> Settings:
    """The settings the app was created with."""
    settings: Settings = request.app.state.settings
    return settings


def get_database(request: Request) -> Database:
    """The app's database."""
    database: Database = request.app.state.database
    return database


SettingsDep = Annotated[Settings, Depends(get_app_settings)]
DatabaseDep = Annotated[Database, Depends(get_database)]

_bearer = HTTPBearer(auto_error=False, description="An API token with the editor role (SNIFFPATH_API_TOKENS).")


@dataclass(frozen=True)
class Principal:
    """Who is calling: the role of their token (the token itself is not kept)."""

    role: str


def _refuse(code: int, message: str) -> HTTPException:
    headers = {"WWW-Authenticate": "Bearer"} if code == status.HTTP_401_UNAUTHORIZED else None
    return HTTPException(code, detail=[{"path": "authorization", "message": message}], headers=headers)


def role_of(token: str, settings: Settings) -> str | None:
    """The role of ``token``, or None; compares in constant time."""
    role = None
    for known, known_role in settings.token_roles().items():
        if hmac.compare_digest(known.encode(), token.encode()):
            role = known_role
    return role


def require_editor(
    settings: SettingsDep, credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]
) -> Principal:
    """The caller, if their token has the editor role; 401/403 otherwise."""
    if credentials is None or credentials.scheme.lower() != "bearer":
        raise _refuse(status.HTTP_401_UNAUTHORIZED, "writes need an API token: Authorization: Bearer <token>")
    role = role_of(credentials.credentials, settings)
    if role is None:
        raise _refuse(status.HTTP_401_UNAUTHORIZED, "unknown API token")
    if role != "editor":
        raise _refuse(status.HTTP_403_FORBIDDEN, f"a {role} token may not write; an editor token is needed")
    return Principal(role)


EditorDep = Annotated[Principal, Depends(require_editor)]

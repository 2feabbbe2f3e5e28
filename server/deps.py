"""Request dependencies as ``Annotated`` aliases: settings, the database, and the role checks.

Roles, weakest first: ``viewer < planner < editor < admin`` (:data:`sniffpath.settings.ROLES`).
:class:`server.security.AccessControlMiddleware` checks every request against one
policy before any route runs (every non-GET request needs a token); the
dependencies here are the routes' own, second check: ``ViewerDep``, ``PlannerDep``
(layouts, plans), ``EditorDep`` (the catalogue), ``AdminDep`` (tokens). No or an
unknown token is 401, a too weak role 403. Tokens are the bootstrap ones of
``SNIFFPATH_API_TOKENS`` and the stored ones of ``sniffpath token create``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from db.engine import Database
from server.security import Principal, resolve_role, role_of_bootstrap_token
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

_bearer = HTTPBearer(
    auto_error=False,
    description="An API token (viewer, planner, editor or admin): `sniffpath token create` or SNIFFPATH_API_TOKENS.",
)


def _refuse(code: int, message: str) -> HTTPException:
    headers = {"WWW-Authenticate": "Bearer"} if code == status.HTTP_401_UNAUTHORIZED else None
    return HTTPException(code, detail=[{"path": "authorization", "message": message}], headers=headers)


def role_of(token: str, settings: Settings) -> str | None:
    """The role of a bootstrap (``SNIFFPATH_API_TOKENS``) token, or None; compares in constant time."""
    return role_of_bootstrap_token(token, settings)


def require_role(minimum: str) -> Callable[..., Principal]:
    """A dependency: the caller, if their token's role reaches ``minimum``; 401/403 otherwise."""

    def dependency(
        request: Request,
        settings: SettingsDep,
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    ) -> Principal:
        principal = getattr(request.state, "principal", None)  # set by the middleware, if it ran
        if not isinstance(principal, Principal):
            if credentials is None or credentials.scheme.lower() != "bearer":
                raise _refuse(status.HTTP_401_UNAUTHORIZED, "writes need an API token: Authorization: Bearer <token>")
            role = resolve_role(credentials.credentials, settings, getattr(request.app.state, "database", None))
            if role is None:
                raise _refuse(status.HTTP_401_UNAUTHORIZED, "unknown, revoked or expired API token")
            principal = Principal(role)
        if not principal.may(minimum):
            raise _refuse(
                status.HTTP_403_FORBIDDEN, f"a {principal.role} token may not do this; it needs a {minimum} token or above"
            )
        return principal

    dependency.__name__ = f"require_{minimum}"
    return dependency


require_viewer = require_role("viewer")
require_planner = require_role("planner")
require_editor = require_role("editor")
require_admin = require_role("admin")

ViewerDep = Annotated[Principal, Depends(require_viewer)]
PlannerDep = Annotated[Principal, Depends(require_planner)]
EditorDep = Annotated[Principal, Depends(require_editor)]
AdminDep = Annotated[Principal, Depends(require_admin)]

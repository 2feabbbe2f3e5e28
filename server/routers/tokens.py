"""``/api/tokens``: list, create and revoke stored API tokens (admin only).

The same as ``sniffpath token list|create|revoke``. A created token's secret is in
the response once and never again (the database keeps only its SHA-256).
"""

from __future__ import annotations

from datetime import datetime, timedelta
from typing import Literal, get_args

from fastapi import APIRouter, status
from pydantic import Field

from db import tokens as repo
from server.deps import AdminDep, DatabaseDep
from server.schemas.common import ERROR_RESPONSES, NAME_PATTERN, RowId, StrictBody
from sniffpath.settings import ROLES

RoleName = Literal["viewer", "planner", "editor", "admin"]
assert get_args(RoleName) == ROLES, "RoleName must list sniffpath.settings.ROLES"

router = APIRouter(prefix="/tokens", tags=["tokens"], responses=ERROR_RESPONSES)


class TokenCreate(StrictBody):
    """A token to create: its role and a name saying whose it is."""

    role: RoleName = Field(description="One of " + ", ".join(ROLES) + ".")
    name: str = Field(default="", max_length=200, pattern=NAME_PATTERN + "|^$", description="Whose it is (free text).")
    expires_in_days: float | None = Field(
        default=None,
        gt=0,
        le=repo.MAX_LIFETIME.days,
        description="Refuse the token after this many days; omitted or null: it lasts until revoked.",
    )


class TokenPublic(StrictBody):
    """A stored token as listed (no secret)."""

    id: int
    name: str
    role: str
    created_at: datetime
    revoked_at: datetime | None
    expires_at: datetime | None
    active: bool


class TokenCreated(TokenPublic):
    """A new token; ``token`` is the secret, shown this once."""

    token: str


def _public(t: repo.StoredToken) -> TokenPublic:
    return TokenPublic(
        id=t.id,
        name=t.name,
        role=t.role,
        created_at=t.created_at,
        revoked_at=t.revoked_at,
        expires_at=t.expires_at,
        active=t.active,
    )


@router.get("")
def list_tokens(db: DatabaseDep, _: AdminDep) -> list[TokenPublic]:
    """Every stored token, revoked and expired ones included (``active`` false)."""
    return [_public(t) for t in repo.list_tokens(db)]


@router.post("", status_code=status.HTTP_201_CREATED)
def create_token(body: TokenCreate, db: DatabaseDep, _: AdminDep) -> TokenCreated:
    """Create a token with a role; the response holds its secret once."""
    lifetime = None if body.expires_in_days is None else timedelta(days=body.expires_in_days)
    record, secret = repo.create_token(db, body.role, body.name, lifetime)
    return TokenCreated(**_public(record).model_dump(), token=secret)


@router.delete("/{token_id}")
def revoke_token(token_id: RowId, db: DatabaseDep, _: AdminDep) -> TokenPublic:
    """Revoke a token (it stops working at once; the row stays for the record)."""
    return _public(repo.revoke_token(db, token_id))

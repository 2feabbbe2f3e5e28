"""Stored API tokens: create (the secret is returned once), list, revoke, and look up a role.

A token is ``sp_`` + 43 URL-safe characters (256 random bits). The database keeps
only its SHA-256 hex digest, so a copy of the database (a backup, say) grants no
access; looking a token up hashes it and compares digests with an indexed query.
"""

from __future__ import annotations

import hashlib
import secrets
from dataclasses import dataclass
from datetime import datetime, timedelta

from sqlalchemy import ColumnElement, or_, select

from db.base import utc_now
from db.engine import Database
from db.errors import NotFoundError
from db.models import NAME_LENGTH, ApiTokenRow
from planner.errors import InputError, Problem
from sniffpath.settings import ROLES

TOKEN_PREFIX = "sp_"


@dataclass(frozen=True)
class StoredToken:
    """A stored token as listed: never the secret."""

    id: int
    name: str
    role: str
    created_at: datetime
    revoked_at: datetime | None
    expires_at: datetime | None = None

    @property
    def active(self) -> bool:
        """Neither revoked nor expired."""
        return self.revoked_at is None and (self.expires_at is None or self.expires_at > utc_now())


def token_digest(token: str) -> str:
    """SHA-256 hex digest of ``token`` (what the table stores)."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def _record(row: ApiTokenRow) -> StoredToken:
    return StoredToken(row.id, row.name, row.role, row.created_at, row.revoked_at, row.expires_at)


def _check(role: str, name: str) -> None:
    problems = []
    if role not in ROLES:
        problems.append(Problem("role", f"must be one of {', '.join(ROLES)}, got {role!r}"))
    if len(name) > NAME_LENGTH:
        problems.append(Problem("name", f"at most {NAME_LENGTH} characters, got {len(name)}"))
    if any(ord(c) < 32 or ord(c) == 127 for c in name):
        problems.append(Problem("name", "must not contain control characters"))
    if problems:
        raise InputError(problems)


MAX_LIFETIME = timedelta(days=3650)
"""The longest lifetime a token may be given (a typo of a few digits should not mean forever)."""


def create_token(db: Database, role: str, name: str = "", lifetime: timedelta | None = None) -> tuple[StoredToken, str]:
    """A new token with ``role``: its record and the secret (shown once, not stored).

    ``lifetime``: the token is refused from ``created_at + lifetime`` on (None: until revoked).
    """
    _check(role, name)
    if lifetime is not None and not timedelta(0) < lifetime <= MAX_LIFETIME:
        raise InputError([Problem("lifetime", f"must be more than 0 and at most {MAX_LIFETIME.days} days, got {lifetime}")])
    secret = TOKEN_PREFIX + secrets.token_urlsafe(32)
    now = utc_now()
    with db.writing() as session:
        row = ApiTokenRow(
            name=name,
            role=role,
            token_sha256=token_digest(secret),
            created_at=now,
            expires_at=None if lifetime is None else now + lifetime,
        )
        session.add(row)
        session.flush()
        record = _record(row)
    return record, secret


def list_tokens(db: Database, include_revoked: bool = True) -> list[StoredToken]:
    """Every stored token, oldest first; ``include_revoked=False`` leaves out the revoked and the expired ones."""
    query = select(ApiTokenRow).order_by(ApiTokenRow.id)
    if not include_revoked:
        query = query.where(ApiTokenRow.revoked_at.is_(None), _unexpired())
    with db.reading() as session:
        return [_record(r) for r in session.scalars(query)]


def _unexpired() -> ColumnElement[bool]:
    return or_(ApiTokenRow.expires_at.is_(None), ApiTokenRow.expires_at > utc_now())


def revoke_token(db: Database, token_id: int) -> StoredToken:
    """Revoke a token (idempotent: revoking twice keeps the first time); NotFoundError if there is none."""
    with db.writing() as session:
        row = session.get(ApiTokenRow, token_id)
        if row is None:
            raise NotFoundError("API token", token_id)
        if row.revoked_at is None:
            row.revoked_at = utc_now()
        session.flush()
        return _record(row)


def role_of_stored_token(db: Database, token: str) -> str | None:
    """The role of an active stored token, or None (unknown, revoked or expired)."""
    if not token.startswith(TOKEN_PREFIX):
        return None  # not ours: spare the database the query
    digest = token_digest(token)
    with db.reading() as session:
        row = session.scalars(
            select(ApiTokenRow).where(ApiTokenRow.token_sha256 == digest, ApiTokenRow.revoked_at.is_(None), _unexpired())
        ).first()
        return None if row is None else row.role

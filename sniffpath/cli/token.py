"""``sniffpath token create|list|revoke``: stored API tokens with roles (viewer < planner < editor < admin).

The database is ``--database-url``, else ``SNIFFPATH_DATABASE_URL``. ``create``
prints the secret once on stdout (the database keeps only its SHA-256); ``list``
prints JSON without secrets; ``revoke ID`` stops a token at once.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from sniffpath.cli.output import dumps, progress
from sniffpath.settings import ROLES

if TYPE_CHECKING:
    from db.engine import Database
    from db.tokens import StoredToken


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "token",
        help="create, list and revoke API tokens",
        description="Manage the stored API tokens of the REST API and pages (roles: " + " < ".join(ROLES) + ").",
    )
    p.add_argument("--database-url", help="SQLAlchemy URL (default: SNIFFPATH_DATABASE_URL or sqlite:///data/sniffpath.db)")
    tsub = p.add_subparsers(dest="token_command", metavar="TOKEN_COMMAND", required=True)

    create = tsub.add_parser("create", help="create a token and print its secret (once)")
    create.add_argument("--role", required=True, choices=ROLES, help="what the token may do")
    create.add_argument("--name", default="", help="whose token it is (free text)")
    create.add_argument(
        "--expires-in-days", type=float, metavar="DAYS", help="refuse the token after this many days (default: until revoked)"
    )
    create.set_defaults(func=run_create)

    lst = tsub.add_parser("list", help="list the stored tokens (JSON, no secrets)")
    lst.add_argument("--active", action="store_true", help="leave out revoked and expired tokens")
    lst.set_defaults(func=run_list)

    revoke = tsub.add_parser("revoke", help="revoke a token by its id")
    revoke.add_argument("id", type=int, help="the token's id (from `token list`)")
    revoke.set_defaults(func=run_revoke)


def _open(args: argparse.Namespace) -> Database:
    from sniffpath.cli.db import database_url, open_migrated

    return open_migrated(database_url(args))


def _public(t: StoredToken) -> dict[str, object]:
    return {
        "id": t.id,
        "name": t.name,
        "role": t.role,
        "created_at": t.created_at.isoformat(),
        "revoked_at": t.revoked_at.isoformat() if t.revoked_at else None,
        "expires_at": t.expires_at.isoformat() if t.expires_at else None,
        "active": t.active,
    }


def run_create(args: argparse.Namespace) -> int:
    from datetime import timedelta

    from db.tokens import MAX_LIFETIME, create_token
    from sniffpath.cli import CliError

    days = args.expires_in_days
    if days is not None and not 0 < days <= MAX_LIFETIME.days:
        raise CliError(f"--expires-in-days must be more than 0 and at most {MAX_LIFETIME.days}, got {days:g}")
    db = _open(args)
    try:
        record, secret = create_token(db, args.role, args.name, None if days is None else timedelta(days=days))
    finally:
        db.dispose()
    until = f", valid until {record.expires_at.isoformat(timespec='seconds')}" if record.expires_at else ""
    progress(
        f"token {record.id} ({record.role}{', ' + record.name if record.name else ''}{until}) created; it is shown only now:"
    )
    print(secret)
    return 0


def run_list(args: argparse.Namespace) -> int:
    from db.tokens import list_tokens

    db = _open(args)
    try:
        tokens = list_tokens(db, include_revoked=not args.active)
    finally:
        db.dispose()
    print(dumps([_public(t) for t in tokens]))
    return 0


def run_revoke(args: argparse.Namespace) -> int:
    from db.errors import NotFoundError
    from db.tokens import revoke_token
    from sniffpath.cli import CliError

    db = _open(args)
    try:
        record = revoke_token(db, args.id)
    except NotFoundError:
        raise CliError(f"no API token with id {args.id}") from None
    finally:
        db.dispose()
    progress(f"token {record.id} ({record.role}) revoked at {record.revoked_at.isoformat() if record.revoked_at else '?'}")
    return 0

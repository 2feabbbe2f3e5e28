"""``sniffpath db``: migrate, seed, export and import the feature database.

The database is ``--database-url``, else ``SNIFFPATH_DATABASE_URL``, else
``sqlite:///data/sniffpath.db``. Every command but ``upgrade`` needs the schema at
the newest revision and says so if it is not.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from sniffpath.cli.output import dumps, progress, write_text

if TYPE_CHECKING:
    from db.engine import Database
    from db.exchange import CatalogImport


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "db",
        help="migrate, seed, export and import the feature database",
        description="Manage the feature database (fitting types, sealing features, sensor profiles), its backups and restores.",
    )
    p.add_argument("--database-url", help="SQLAlchemy URL (default: SNIFFPATH_DATABASE_URL or sqlite:///data/sniffpath.db)")
    dbsub = p.add_subparsers(dest="db_command", metavar="DB_COMMAND", required=True)

    up = dbsub.add_parser("upgrade", help="create or migrate the schema to the newest revision")
    up.add_argument("--revision", default="head", help="target revision (default: head)")
    up.set_defaults(func=run_upgrade)

    seed = dbsub.add_parser("seed", help="add the built-in seed catalogue (idempotent; never overwrites edits)")
    seed.set_defaults(func=run_seed)

    exp = dbsub.add_parser("export", help="write the whole catalogue as one sniffpath.catalog/1 JSON file")
    exp.add_argument("file", help='output file, or "-" for stdout')
    exp.add_argument("--units", choices=("mm", "m"), default="mm", help="length unit of the file (default: mm)")
    exp.set_defaults(func=run_export)

    imp = dbsub.add_parser("import", help="merge a sniffpath.catalog/1 file into the database (validated, all or nothing)")
    imp.add_argument("file", help="catalogue file (.json)")
    imp.set_defaults(func=run_import)

    cur = dbsub.add_parser("current", help="print the schema revision of the database")
    cur.set_defaults(func=run_current)

    bak = dbsub.add_parser("backup", help="write a backup file (SQLite online backup; pg_dump for PostgreSQL)")
    bak.add_argument("file", help="backup file to write (replaced if it exists)")
    bak.set_defaults(func=run_backup)

    res = dbsub.add_parser("restore", help="restore a backup file into the database (empty, or replaced with --force)")
    res.add_argument("file", help="a file written by `sniffpath db backup`")
    res.add_argument("--force", action="store_true", help="replace the target database's contents")
    res.set_defaults(func=run_restore)


def database_url(args: argparse.Namespace) -> str:
    """The URL the command works on."""
    if getattr(args, "database_url", None):
        return str(args.database_url)
    from sniffpath.settings import get_settings

    return get_settings().database_url


def open_migrated(url: str) -> Database:
    """The database at ``url``; CliError (exit 2) if its schema is not at the newest revision."""
    from db.engine import connect
    from db.migrate import current_revision, head_revision
    from sniffpath.cli import CliError

    current = current_revision(url)
    if current != head_revision():
        state = "has no schema" if current is None else f"is at revision {current}, not {head_revision()}"
        raise CliError(f"the database {state}; run `sniffpath db upgrade` first")
    return connect(url)


def _report(what: str, report: CatalogImport, kept_word: str) -> None:
    for label, part in (("fitting types", report.fitting_types), ("sensor profiles", report.sensor_profiles)):
        progress(f"{what} {label}: {len(part.created)} created, {len(part.updated)} updated, {len(part.unchanged)} {kept_word}")


def run_upgrade(args: argparse.Namespace) -> int:
    from db.migrate import current_revision, upgrade

    url = database_url(args)
    before = current_revision(url)
    upgrade(url, args.revision)
    progress(f"database at revision {current_revision(url)} (was {before or 'empty'})")
    return 0


def run_seed(args: argparse.Namespace) -> int:
    from db.seed import seed

    db = open_migrated(database_url(args))
    try:
        _report("seed", seed(db), "already present (kept)")
    finally:
        db.dispose()
    return 0


def run_export(args: argparse.Namespace) -> int:
    from db.exchange import export_catalog

    db = open_migrated(database_url(args))
    try:
        data = export_catalog(db, args.units)
    finally:
        db.dispose()
    write_text(dumps(data), args.file)
    return 0


def run_import(args: argparse.Namespace) -> int:
    from db.exchange import import_catalog
    from planner.errors import InputError, Problem
    from planner.layout_io import parse_text

    path = Path(args.file)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError([Problem("", "no such file")], str(path)) from None
    except UnicodeDecodeError:
        raise InputError([Problem("", "not UTF-8 text")], str(path)) from None
    data = parse_text(text, "json", str(path))
    db = open_migrated(database_url(args))
    try:
        _report("import", import_catalog(db, data, str(path)), "unchanged")
    finally:
        db.dispose()
    return 0


def run_current(args: argparse.Namespace) -> int:
    from db.migrate import current_revision, head_revision

    current = current_revision(database_url(args))
    print(dumps({"current": current, "head": head_revision()}))
    return 0


def run_backup(args: argparse.Namespace) -> int:
    from db.backup import BackupError, backup
    from sniffpath.cli import CliError

    try:
        path = backup(database_url(args), args.file)
    except BackupError as exc:
        raise CliError(str(exc)) from None
    progress(f"backup written to {path} ({path.stat().st_size:,} bytes)")
    return 0


def run_restore(args: argparse.Namespace) -> int:
    from db.backup import BackupError, restore
    from db.migrate import current_revision, head_revision
    from sniffpath.cli import CliError

    url = database_url(args)
    try:
        restore(url, args.file, force=args.force)
    except BackupError as exc:
        raise CliError(str(exc)) from None
    revision = current_revision(url)
    hint = "" if revision == head_revision() else f"; run `sniffpath db upgrade` to bring it to {head_revision()}"
    progress(f"restored {args.file} (revision {revision}){hint}")
    return 0

"""Backup and restore of the whole database: ``sniffpath db backup FILE`` / ``sniffpath db restore FILE``.

- SQLite: the online backup API (``sqlite3.Connection.backup``) copies a
  consistent snapshot while the server keeps running; the backup is itself a
  SQLite file. Restore copies it back with the same API, page by page, in one go.
- PostgreSQL: ``pg_dump --format=custom`` / ``pg_restore`` (the client tools must
  be on PATH, of the server's major version or newer). The password goes to the
  tools through ``PGPASSWORD``, never on the command line (``ps`` would show it).

A restore goes into an empty database unless ``force`` is given (then the target
is replaced). The backup must be of the same backend and hold a schema Alembic
knows (``alembic_version``); after a restore ``sniffpath db upgrade`` brings an
older backup up to date.
"""

from __future__ import annotations

import os
import shutil
import sqlite3
import subprocess
from pathlib import Path

from sqlalchemy import create_engine, inspect
from sqlalchemy.engine import URL, make_url

from db.engine import ensure_sqlite_folder, is_sqlite

SQLITE_MAGIC = b"SQLite format 3\x00"
PG_CUSTOM_MAGIC = b"PGDMP"
PG_TOOL_TIMEOUT_S = 3600.0


class BackupError(Exception):
    """A backup or restore that cannot be done; the message says why and what to do."""


def _sqlite_path(url: str) -> Path:
    database = make_url(url).database
    if not database or database == ":memory:":
        raise BackupError("an in-memory SQLite database cannot be backed up")
    return Path(database).expanduser().resolve()


def _libpq(url: str) -> tuple[str, dict[str, str]]:
    """A libpq connection URL without the password, and the environment that carries it."""
    parsed = make_url(url)
    env = dict(os.environ)
    if parsed.password is not None:
        env["PGPASSWORD"] = str(parsed.password)
    plain: URL = parsed.set(drivername="postgresql", password=None)
    return plain.render_as_string(hide_password=False), env


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise BackupError(f"{name} is not on PATH; install the PostgreSQL client tools (Debian: postgresql-client)")
    return path


def _run(args: list[str], env: dict[str, str]) -> None:
    proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=PG_TOOL_TIMEOUT_S, check=False)
    if proc.returncode != 0:
        tool = Path(args[0]).name
        raise BackupError(f"{tool} failed (exit {proc.returncode}): {proc.stderr.strip() or proc.stdout.strip()}")


def table_names(url: str) -> list[str]:
    """The tables of the database at ``url`` ([] for a missing SQLite file)."""
    if is_sqlite(url) and not _sqlite_path(url).exists():
        return []
    engine = create_engine(url)
    try:
        with engine.connect() as conn:
            return sorted(inspect(conn).get_table_names())
    finally:
        engine.dispose()


def backup(url: str, file: str | Path) -> Path:
    """Write a backup of the database at ``url`` to ``file`` (replaced if it exists); returns the path."""
    out = Path(file).expanduser().resolve()
    if not out.parent.is_dir():
        raise BackupError(f"{file}: folder {out.parent} does not exist")
    if is_sqlite(url):
        source = _sqlite_path(url)
        if not source.exists():
            raise BackupError(f"{source}: no such database file")
        partial = out.with_name(out.name + ".partial")
        src = sqlite3.connect(str(source))
        try:
            dst = sqlite3.connect(str(partial))
            try:
                src.backup(dst)  # a consistent snapshot, even while others write
            finally:
                dst.close()
        finally:
            src.close()
        partial.replace(out)  # a failed backup never leaves a truncated FILE behind
        return out
    target, env = _libpq(url)
    _run([_tool("pg_dump"), "--format=custom", "--no-owner", "--no-privileges", f"--file={out}", f"--dbname={target}"], env)
    return out


def _kind_of(file: Path) -> str:
    with file.open("rb") as fh:
        head = fh.read(16)
    if head.startswith(SQLITE_MAGIC):
        return "sqlite"
    if head.startswith(PG_CUSTOM_MAGIC):
        return "postgresql"
    raise BackupError(f"{file}: not a SniffPath backup (neither a SQLite file nor a pg_dump custom archive)")


def restore(url: str, file: str | Path, force: bool = False) -> None:
    """Restore the backup ``file`` into the database at ``url`` (empty, or replaced with ``force``)."""
    source = Path(file).expanduser().resolve()
    if not source.is_file():
        raise BackupError(f"{file}: no such backup file")
    kind, backend = _kind_of(source), "sqlite" if is_sqlite(url) else "postgresql"
    if kind != backend:
        raise BackupError(f"{file} is a {kind} backup; the target database is {backend}")
    existing = [t for t in table_names(url)]
    if existing and not force:
        raise BackupError(f"the target database is not empty ({len(existing)} tables); restore into a new one, or pass --force")
    if kind == "sqlite":
        if "alembic_version" not in table_names(f"sqlite:///{source}"):
            raise BackupError(f"{file}: a SQLite file, but not a SniffPath database (no alembic_version table)")
        ensure_sqlite_folder(url)
        src = sqlite3.connect(f"file:{source}?mode=ro", uri=True)
        try:
            dst = sqlite3.connect(str(_sqlite_path(url)), timeout=30)
            try:
                src.backup(dst)  # replaces every page of the target in one transaction
            finally:
                dst.close()
        finally:
            src.close()
        return
    target, env = _libpq(url)
    args = [_tool("pg_restore"), "--no-owner", "--no-privileges", "--exit-on-error", "--single-transaction"]
    if force:
        args += ["--clean", "--if-exists"]
    _run([*args, f"--dbname={target}", str(source)], env)

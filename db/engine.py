"""Engines and sessions: one :class:`Database` per database URL.

Two session factories share one engine: ``read_sessions`` for queries and
``write_sessions`` for writes. On SQLite a write transaction starts with
``BEGIN IMMEDIATE``, so two concurrent writers queue for the write lock instead of
one of them failing with "database is locked" half-way through (pysqlite's own
transaction handling is switched off for that, as SQLAlchemy's docs recommend).
SQLite enforces foreign keys only when asked, per connection: we ask.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import Connection, make_url
from sqlalchemy.orm import Session, sessionmaker
from sqlalchemy.pool import Pool

SQLITE_BUSY_TIMEOUT_S = 30.0
"""How long a SQLite writer waits for another writer's transaction to finish."""

_BEGIN_OPTION = "sniffpath_sqlite_begin"


def is_sqlite(url: str) -> bool:
    """True for ``sqlite://`` URLs (any driver)."""
    return make_url(url).get_backend_name() == "sqlite"


def _configure_sqlite(engine: Engine, enforce_foreign_keys: bool) -> None:
    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, connection_record: Any) -> None:
        dbapi_connection.isolation_level = None  # we emit BEGIN ourselves, below
        cursor = dbapi_connection.cursor()
        cursor.execute(f"PRAGMA foreign_keys = {'ON' if enforce_foreign_keys else 'OFF'}")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Connection) -> None:
        mode = conn.get_execution_options().get(_BEGIN_OPTION, "DEFERRED")
        conn.exec_driver_sql(f"BEGIN {mode}")


def create_db_engine(
    url: str, echo: bool = False, enforce_foreign_keys: bool = True, poolclass: type[Pool] | None = None
) -> Engine:
    """An engine for ``url`` with SniffPath's per-backend settings.

    On SQLite, DDL and DML are transactional (explicit BEGIN) and foreign keys are
    enforced unless ``enforce_foreign_keys`` is False (migrations turn it off, as
    batch mode recreates tables that others refer to).
    """
    if is_sqlite(url):
        engine = create_engine(
            url,
            echo=echo,
            poolclass=poolclass,
            connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S, "check_same_thread": False},
        )
        _configure_sqlite(engine, enforce_foreign_keys)
        return engine
    return create_engine(url, echo=echo, poolclass=poolclass, pool_pre_ping=True)


@dataclass(frozen=True)
class Database:
    """A database: its engine and the session factories for reads and writes."""

    url: str
    engine: Engine
    read_sessions: sessionmaker[Session]
    write_sessions: sessionmaker[Session]

    @contextmanager
    def reading(self) -> Iterator[Session]:
        """A session for queries; its transaction is rolled back at the end."""
        with self.read_sessions() as session:
            yield session

    @contextmanager
    def writing(self) -> Iterator[Session]:
        """One write transaction: committed if the block succeeds, rolled back on any exception."""
        with self.write_sessions.begin() as session:
            yield session

    def dispose(self) -> None:
        """Close all pooled connections."""
        self.engine.dispose()


def connect(url: str, echo: bool = False) -> Database:
    """Open the database at ``url`` (no migration; see :mod:`db.migrate`)."""
    engine = create_db_engine(url, echo)
    write_bind = engine.execution_options(**{_BEGIN_OPTION: "IMMEDIATE"}) if is_sqlite(url) else engine
    return Database(
        url=url,
        engine=engine,
        read_sessions=sessionmaker(engine, expire_on_commit=False),
        write_sessions=sessionmaker(write_bind, expire_on_commit=False),
    )


def ensure_sqlite_folder(url: str) -> None:
    """Create the folder of a file-based SQLite URL, so a fresh checkout can start without setup."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database not in (None, "", ":memory:"):
        Path(parsed.database).expanduser().resolve().parent.mkdir(parents=True, exist_ok=True)


def sqlite_url(path: str | Path) -> str:
    """The SQLAlchemy URL of the SQLite file at ``path`` (made absolute)."""
    return f"sqlite:///{Path(path).expanduser().resolve()}"

"""Database fixtures: every db test runs on SQLite, and on PostgreSQL when it is available.

``SNIFFPATH_TEST_POSTGRES_URL`` (``.ci/run`` sets it when the server answers) names
a server database to connect to. The session creates its own database
``sniffpath_test_<random>`` there and drops it at the end; each test gets its own
schema in it (``search_path`` set through the URL), so tests never see each other's
rows and nothing is left behind. SQLite tests use a file under ``tmp_path``.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from typing import Any

import pytest
from sqlalchemy import create_engine, inspect, text
from sqlalchemy.engine import make_url

from db.engine import Database, connect, sqlite_url
from db.migrate import upgrade
from db.seed import seed

POSTGRES_ENV = "SNIFFPATH_TEST_POSTGRES_URL"
BACKENDS = ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)]


def _with_search_path(url: str, schema: str) -> str:
    parsed = make_url(url)
    return parsed.update_query_dict({"options": f"-csearch_path={schema}"}).render_as_string(hide_password=False)


@pytest.fixture(scope="session")
def postgres_database_url() -> Iterator[str]:
    """A fresh PostgreSQL database for this test session (dropped afterwards); skips without a server."""
    server_url = os.environ.get(POSTGRES_ENV)
    if not server_url:
        pytest.skip(f"{POSTGRES_ENV} is not set")
    name = f"sniffpath_test_{uuid.uuid4().hex[:12]}"
    admin = create_engine(server_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield make_url(server_url).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture(params=BACKENDS)
def database_url(request: pytest.FixtureRequest, tmp_path: Any) -> Iterator[str]:
    """The URL of an empty database of its own, on each backend."""
    if request.param == "sqlite":
        yield sqlite_url(tmp_path / "sniffpath.db")
        return
    base = request.getfixturevalue("postgres_database_url")
    schema = f"t_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE SCHEMA "{schema}"'))
    try:
        yield _with_search_path(base, schema)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP SCHEMA "{schema}" CASCADE'))
        admin.dispose()


@pytest.fixture
def migrated_url(database_url: str) -> str:
    """The URL of a database of its own, migrated to the newest revision, empty."""
    upgrade(database_url)
    return database_url


@pytest.fixture
def database(migrated_url: str) -> Iterator[Database]:
    """An empty, migrated :class:`Database`."""
    db = connect(migrated_url)
    try:
        yield db
    finally:
        db.dispose()


@pytest.fixture
def seeded_database(database: Database) -> Database:
    """A migrated database holding the seed catalogue."""
    seed(database)
    return database


def dump_database(db: Database) -> dict[str, list[dict[str, Any]]]:
    """Every row of every table (alembic's included), sorted: compare before/after to prove nothing changed."""
    out: dict[str, list[dict[str, Any]]] = {}
    with db.engine.connect() as conn:
        for table in sorted(inspect(conn).get_table_names()):
            rows = conn.execute(text(f'SELECT * FROM "{table}"')).mappings().all()
            out[table] = sorted((dict(r) for r in rows), key=repr)
    return out


@pytest.fixture
def db_dump() -> Callable[[Database], dict[str, list[dict[str, Any]]]]:
    """:func:`dump_database` as a fixture."""
    return dump_database

"""Database fixtures: every db test runs on SQLite, and on PostgreSQL when it is available.

``SNIFFPATH_TEST_POSTGRES_URL`` (``.ci/run`` sets it when the server answers) names
a server database to connect to. Each test gets a database of its own there,
``sniffpath_test_<session>_<n>``, dropped after the test (the session's templates
at the end), so tests never see each other's rows and nothing is left behind.
SQLite tests use a file under ``tmp_path``.
"""

from __future__ import annotations

import os
import shutil
import uuid
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from sqlalchemy import create_engine, inspect, text
from sqlalchemy.engine import make_url

from db.engine import Database, connect, sqlite_url
from db.migrate import upgrade
from db.seed import seed

POSTGRES_ENV = "SNIFFPATH_TEST_POSTGRES_URL"
BACKENDS = ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)]


class PostgresServer:
    """Creates and drops this session's databases on the server named by ``SNIFFPATH_TEST_POSTGRES_URL``.

    Every database is named ``sniffpath_test_<session>_<n>``; the migrated and the
    seeded templates are made once per session and copied per test
    (``CREATE DATABASE ... TEMPLATE``, about 40 ms), which is much faster than
    migrating every test's database.
    """

    def __init__(self, server_url: str) -> None:
        self._url = make_url(server_url)
        self._admin = create_engine(server_url, isolation_level="AUTOCOMMIT")
        self._prefix = f"sniffpath_test_{uuid.uuid4().hex[:10]}"
        self._count = 0
        self.templates: dict[str, str] = {}

    def url(self, name: str) -> str:
        return self._url.set(database=name).render_as_string(hide_password=False)

    def create(self, template: str | None = None) -> str:
        """A new database (empty, or a copy of a template); returns its name."""
        self._count += 1
        name = f"{self._prefix}_{self._count}"
        clause = f' TEMPLATE "{template}"' if template else ""
        with self._admin.connect() as conn:
            conn.execute(text(f'CREATE DATABASE "{name}"{clause}'))
        return name

    def drop(self, name: str) -> None:
        with self._admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))

    def close(self) -> None:
        for name in self.templates.values():
            self.drop(name)
        self._admin.dispose()


def _make_templates(create_url: Callable[[str], str]) -> dict[str, str]:
    """Migrated and seeded template databases: kind -> URL."""
    migrated, seeded = create_url("migrated"), create_url("seeded")
    for url in (migrated, seeded):
        upgrade(url)
    db = connect(seeded)
    seed(db)
    db.dispose()
    return {"migrated": migrated, "seeded": seeded}


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[PostgresServer]:
    """This session's PostgreSQL databases; skips the test without a server."""
    server_url = os.environ.get(POSTGRES_ENV)
    if not server_url:
        pytest.skip(f"{POSTGRES_ENV} is not set")
    server = PostgresServer(server_url)
    names: dict[str, str] = {}

    def create_url(kind: str) -> str:
        names[kind] = server.create()
        return server.url(names[kind])

    try:
        _make_templates(create_url)
        server.templates = names
        yield server
    finally:
        server.templates = names
        server.close()


@pytest.fixture(scope="session")
def sqlite_templates(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Migrated and seeded SQLite template files, copied per test."""
    folder = tmp_path_factory.mktemp("sqlite-templates")
    urls = _make_templates(lambda kind: sqlite_url(folder / f"{kind}.db"))
    return {kind: Path(make_url(url).database or "") for kind, url in urls.items()}


def _database_of_its_own(request: pytest.FixtureRequest, tmp_path: Path, template: str | None) -> Iterator[str]:
    if request.param == "sqlite":
        path = tmp_path / "sniffpath.db"
        if template is not None:
            shutil.copyfile(request.getfixturevalue("sqlite_templates")[template], path)
        yield sqlite_url(path)
        return
    server: PostgresServer = request.getfixturevalue("postgres_server")
    name = server.create(server.templates[template] if template else None)
    try:
        yield server.url(name)
    finally:
        server.drop(name)


@pytest.fixture(params=BACKENDS)
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """The URL of an empty database of its own (no schema), on each backend."""
    yield from _database_of_its_own(request, tmp_path, None)


@pytest.fixture(params=BACKENDS)
def migrated_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """The URL of a database of its own at the newest revision, empty, on each backend."""
    yield from _database_of_its_own(request, tmp_path, "migrated")


@pytest.fixture(params=BACKENDS)
def seeded_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """The URL of a migrated database of its own holding the seed catalogue, on each backend."""
    yield from _database_of_its_own(request, tmp_path, "seeded")


@pytest.fixture
def database(migrated_url: str) -> Iterator[Database]:
    """An empty, migrated :class:`Database`."""
    db = connect(migrated_url)
    try:
        yield db
    finally:
        db.dispose()


@pytest.fixture
def seeded_database(seeded_url: str) -> Iterator[Database]:
    """A migrated database holding the seed catalogue."""
    db = connect(seeded_url)
    try:
        yield db
    finally:
        db.dispose()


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


# --- API clients --------------------------------------------------------------------

EDITOR_TOKEN = "editor-token-for-tests"
VIEWER_TOKEN = "viewer-token-for-tests"
EDITOR = {"Authorization": f"Bearer {EDITOR_TOKEN}"}
VIEWER = {"Authorization": f"Bearer {VIEWER_TOKEN}"}


@pytest.fixture
def make_api_client(seeded_database: Database) -> Iterator[Callable[..., Any]]:
    """A factory of TestClients on this test's seeded database (datasette's make_app_client pattern).

    Each client is its own app with its own engine, as two server processes would be.
    Keyword arguments override settings.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*httpx2.*")  # starlette's testclient nags about httpx2
        from fastapi.testclient import TestClient

    from server.app import create_app
    from sniffpath.settings import get_settings

    clients: list[Any] = []

    def make(**overrides: Any) -> Any:
        values = {"database_url": seeded_database.url, "api_tokens": f"{EDITOR_TOKEN}:editor,{VIEWER_TOKEN}:viewer", **overrides}
        settings = get_settings(**values)
        client = TestClient(create_app(settings))
        client.__enter__()
        clients.append(client)
        return client

    yield make
    for client in clients:
        client.__exit__(None, None, None)


@pytest.fixture
def catalog_api(make_api_client: Callable[..., Any]) -> Any:
    """A TestClient on a seeded database."""
    return make_api_client()

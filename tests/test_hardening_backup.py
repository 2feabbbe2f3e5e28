"""``sniffpath db backup`` / ``restore``: a round trip into a fresh database keeps every row of every table, on both backends."""

from __future__ import annotations

from pathlib import Path

import pytest

from db.backup import BackupError, backup, restore
from db.documents import create_layout
from db.engine import connect, sqlite_url
from db.tokens import create_token
from planner.examples import paper_bend
from tests.conftest import run_cli
from tests.db_fixtures import dump_database


def _populate(url: str) -> None:
    db = connect(url)
    try:
        create_layout(db, "bend demo", paper_bend())
        create_token(db, "editor", "backup test")
    finally:
        db.dispose()


def test_round_trip_through_the_cli(tmp_path: Path) -> None:
    source, target = sqlite_url(tmp_path / "source.db"), sqlite_url(tmp_path / "restored.db")
    assert run_cli("db", "--database-url", source, "upgrade").code == 0
    assert run_cli("db", "--database-url", source, "seed").code == 0
    _populate(source)
    file = tmp_path / "backup.db"
    made = run_cli("db", "--database-url", source, "backup", str(file))
    assert made.code == 0 and "backup written" in made.stderr, made.stderr
    done = run_cli("db", "--database-url", target, "restore", str(file))
    assert done.code == 0, done.stderr
    a, b = connect(source), connect(target)
    try:
        assert dump_database(a) == dump_database(b)
    finally:
        a.dispose()
        b.dispose()
    again = run_cli("db", "--database-url", target, "restore", str(file))
    assert again.code == 2 and "not empty" in again.stderr
    assert run_cli("db", "--database-url", target, "restore", "--force", str(file)).code == 0


@pytest.mark.parametrize("backend", ["sqlite", pytest.param("postgresql", marks=pytest.mark.postgres)])
def test_round_trip_on_each_backend(backend: str, tmp_path: Path, request: pytest.FixtureRequest) -> None:
    from db.migrate import upgrade
    from db.seed import seed

    if backend == "sqlite":
        source, target = sqlite_url(tmp_path / "source.db"), sqlite_url(tmp_path / "target.db")
        names: list[str] = []
        server = None
    else:
        server = request.getfixturevalue("postgres_server")
        names = [server.create(), server.create()]
        source, target = server.url(names[0]), server.url(names[1])
    try:
        upgrade(source)
        db = connect(source)
        seed(db)
        db.dispose()
        _populate(source)
        file = backup(source, tmp_path / "backup.bin")
        restore(target, file)
        a, b = connect(source), connect(target)
        try:
            before, after = dump_database(a), dump_database(b)
            assert set(before) >= {"fitting_types", "api_tokens", "stored_layouts", "alembic_version"}
            assert all(before[t] for t in ("fitting_types", "api_tokens", "stored_layouts"))
            assert after == before
        finally:
            a.dispose()
            b.dispose()
        with pytest.raises(BackupError, match="not empty"):
            restore(target, file)
        restore(target, file, force=True)  # replaces, and still equal
        b = connect(target)
        try:
            assert dump_database(b) == before
        finally:
            b.dispose()
    finally:
        if server is not None:
            for name in names:
                server.drop(name)


def test_bad_backups_are_refused_with_the_reason(tmp_path: Path) -> None:
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a backup")
    target = sqlite_url(tmp_path / "t.db")
    with pytest.raises(BackupError, match="not a SniffPath backup"):
        restore(target, junk)
    with pytest.raises(BackupError, match="no such backup file"):
        restore(target, tmp_path / "missing.db")
    with pytest.raises(BackupError, match="no such database file"):
        backup(sqlite_url(tmp_path / "missing.db"), tmp_path / "out.db")
    pg_dump = tmp_path / "x.dump"
    pg_dump.write_bytes(b"PGDMP\x01\x0e")
    with pytest.raises(BackupError, match="is a postgresql backup; the target database is sqlite"):
        restore(target, pg_dump)
    out = run_cli("db", "--database-url", target, "restore", str(junk))
    assert out.code == 2 and "not a SniffPath backup" in out.stderr

"""``sniffpath db`` and ``sniffpath run`` against real databases: upgrade, seed, export, import."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import pytest

from db.catalog import DatabaseCatalog
from db.engine import connect
from db.exchange import export_catalog, import_catalog
from planner.catalog_file import builtin_catalog, parse_catalog, seed_catalog_data
from planner.errors import InputError
from sniffpath.cli import main
from tests.conftest import run_cli
from tests.db_fixtures import dump_database


def _db(url: str, *args: str) -> int:
    return main(["db", "--database-url", url, *args])


def test_upgrade_seed_twice_and_export(database_url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _db(database_url, "seed") == 2
    assert "run `sniffpath db upgrade` first" in capsys.readouterr().err
    assert _db(database_url, "upgrade") == 0
    assert _db(database_url, "seed") == 0
    assert "3 created" in capsys.readouterr().err
    db = connect(database_url)
    try:
        once = dump_database(db)
        assert _db(database_url, "seed") == 0
        assert "0 created, 0 updated, 3 already present" in capsys.readouterr().err
        assert dump_database(db) == once

        out = tmp_path / "catalog.json"
        assert _db(database_url, "export", str(out)) == 0
        exported = json.loads(out.read_text())
        fittings, sensors = parse_catalog(exported)
        builtin = builtin_catalog()
        assert sorted(f.name for f in fittings) == builtin.fitting_type_names()
        assert all(f == builtin.fitting_type(f.name) for f in fittings)
        assert sorted(s.name for s in sensors) == builtin.sensor_profile_names()
    finally:
        db.dispose()


def test_import_merges_a_valid_file(seeded_url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    data = seed_catalog_data()
    data["fitting_types"][0]["notes"] = "re-measured"
    extra = copy.deepcopy(data["fitting_types"][0])
    extra["name"] = "HyLok CUA-4-STEL-B"
    data["fitting_types"].append(extra)
    path = tmp_path / "lab.json"
    path.write_text(json.dumps(data))

    assert _db(seeded_url, "import", str(path)) == 0
    assert "fitting types: 1 created, 1 updated, 2 unchanged" in capsys.readouterr().err
    db = connect(seeded_url)
    try:
        catalog = DatabaseCatalog(db.read_sessions)
        union = catalog.fitting_type("HyLok CUA-4-STEL")
        assert union is not None and union.notes == "re-measured"
        assert "HyLok CUA-4-STEL-B" in catalog.fitting_type_names()
        # Import what we export: nothing changes.
        before = dump_database(db)
        report = import_catalog(db, export_catalog(db))
        assert report.fitting_types.created == report.fitting_types.updated == []
        assert dump_database(db) == before
    finally:
        db.dispose()


def _catalog_with(broken: str) -> dict[str, Any]:
    """The seed catalogue with one valid update, one valid new type, and one ``broken`` feature."""
    data = seed_catalog_data()
    data["fitting_types"][0]["notes"] = "would be an update"
    params = data["fitting_types"][2]["sealing_features"][0]["params"]
    if broken == "radius":
        params["radius"] = -1
    else:
        params["centre"] = [400, 0, 0]
    new = copy.deepcopy(data["fitting_types"][0])
    new["name"] = "would be created"
    data["fitting_types"].append(new)
    return data


def test_an_invalid_import_changes_nothing_and_names_every_problem(
    seeded_url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "broken.json"
    db = connect(seeded_url)
    try:
        before = dump_database(db)
        path.write_text(json.dumps(_catalog_with("radius")))
        assert _db(seeded_url, "import", str(path)) == 2
        assert "fitting_types[2].sealing_features[0].params: radius: must be > 0" in capsys.readouterr().err
        path.write_text(json.dumps(_catalog_with("centre")))
        assert _db(seeded_url, "import", str(path)) == 2
        err = capsys.readouterr().err
        assert "fitting_types[2].sealing_features[0].params.centre: centre [400.0, 0.0, 0.0] mm lies outside" in err
        assert dump_database(db) == before
        with pytest.raises(InputError):
            import_catalog(db, {"format": "sniffpath.catalog/1", "fitting_types": [{"name": "x"}]})
        assert dump_database(db) == before
        path.write_text("{not json")
        assert _db(seeded_url, "import", str(path)) == 2
        assert "malformed JSON at line 1" in capsys.readouterr().err
    finally:
        db.dispose()


def test_make_run_sets_up_an_empty_data_folder_by_itself(tmp_path: Path) -> None:
    data_dir = tmp_path / "data"
    first = run_cli("run", "--no-serve", "--data-dir", str(data_dir))
    assert first.code == 0, first.stderr
    assert "is valid: 3 pipes, 2 fittings" in first.stdout
    assert "3 fitting types and 2 sensor profiles seeded" in first.stderr
    second = run_cli("run", "--no-serve", "--data-dir", str(data_dir))
    assert second.code == 0 and "0 fitting types and 0 sensor profiles seeded" in second.stderr
    current = run_cli("db", "--database-url", f"sqlite:///{data_dir / 'sniffpath.db'}", "current")
    assert json.loads(current.stdout) == {"current": "r0006", "head": "r0006"}

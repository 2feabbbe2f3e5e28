"""Migrations: the models match the scripts, and populated databases keep every row through upgrades."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import inspect

from db.catalog import DatabaseCatalog
from db.documents import create_layout, list_layouts
from db.engine import Database, connect
from db.migrate import current_revision, downgrade, head_revision, upgrade
from db.models import Base
from db.seed import seed
from planner.catalog_file import builtin_catalog
from planner.examples import paper_bend
from tests.db_fixtures import dump_database

CATALOG_TABLES = ("fitting_types", "fitting_ports", "fitting_bodies", "sealing_features", "sensor_profiles")
DOCUMENT_TABLES = ("stored_layouts", "stored_plans", "stored_layout_fitting_types", "stored_plan_fitting_types")


def _catalog_rows(db: Database) -> dict[str, list[dict[str, Any]]]:
    dump = dump_database(db)
    return {t: dump[t] for t in CATALOG_TABLES}


def test_the_models_and_the_migration_scripts_agree(migrated_url: str) -> None:
    db = connect(migrated_url)
    try:
        with db.engine.connect() as conn:
            diff = compare_metadata(MigrationContext.configure(conn, opts={"compare_type": True}), Base.metadata)
    finally:
        db.dispose()
    assert diff == []
    assert current_revision(migrated_url) == head_revision() == "r0006"


def test_data_inserted_at_the_first_revision_survives_the_upgrade_to_head(database_url: str) -> None:
    upgrade(database_url, "r0001")
    db = connect(database_url)
    try:
        with db.engine.connect() as conn:
            assert not set(DOCUMENT_TABLES) & set(inspect(conn).get_table_names())
        seed(db)  # the catalogue tables exist from r0001 on
        before = _catalog_rows(db)
        assert sum(len(rows) for rows in before.values()) > 20

        upgrade(database_url, "head")

        assert _catalog_rows(db) == before
        catalog, builtin = DatabaseCatalog(db.read_sessions), builtin_catalog()
        assert all(catalog.fitting_type(n) == builtin.fitting_type(n) for n in builtin.fitting_type_names())
        layout = create_layout(db, "after upgrade", paper_bend())  # the new tables work with the old rows
        assert layout.fitting_types
    finally:
        db.dispose()


def test_downgrade_and_upgrade_keep_the_catalogue(seeded_url: str) -> None:
    db = connect(seeded_url)
    try:
        create_layout(db, "bend demo", paper_bend())
        before = _catalog_rows(db)

        downgrade(seeded_url, "r0001")
        assert current_revision(seeded_url) == "r0001"
        assert _catalog_rows(db) == before  # only the stored documents go with r0002
        upgrade(seeded_url)

        assert _catalog_rows(db) == before
        assert list_layouts(db) == []
        downgrade(seeded_url, "base")
        with db.engine.connect() as conn:
            assert set(inspect(conn).get_table_names()) <= {"alembic_version"}
    finally:
        db.dispose()


def test_upgrade_twice_is_a_no_op(seeded_url: str) -> None:
    db = connect(seeded_url)
    try:
        before = dump_database(db)
        upgrade(seeded_url)
        assert dump_database(db) == before
    finally:
        db.dispose()


def test_plans_stored_before_r0004_get_their_summary_and_keep_their_document_both_ways(seeded_url: str) -> None:
    import json
    from datetime import UTC, datetime

    from sqlalchemy import text

    from db.documents import get_plan, list_plans, plan_summary_of

    downgrade(seeded_url, "r0003")
    document = {"format": "sniffpath.plan/1", "layout": paper_bend(), "layout_name": "bend", "poses": [{}] * 3, "warnings": ["w"]}
    db = connect(seeded_url)
    try:
        with db.engine.begin() as conn:  # as r0003 stored it: no summary column yet
            conn.execute(
                text("INSERT INTO stored_plans (name, created_at, document) VALUES (:n, :t, :d)"),
                {"n": "old plan", "t": datetime(2026, 1, 1, tzinfo=UTC), "d": json.dumps(document)},
            )
        upgrade(seeded_url)
        (listed,) = list_plans(db)
        assert listed.name == "old plan"
        assert listed.summary == plan_summary_of(document) and listed.summary["poses"] == 3
        assert get_plan(db, listed.id).document == document

        downgrade(seeded_url, "r0003")
        with db.engine.connect() as conn:
            assert "summary" not in {c["name"] for c in inspect(conn).get_columns("stored_plans")}
            stored = conn.execute(text("SELECT document FROM stored_plans")).scalar_one()
            assert (json.loads(stored) if isinstance(stored, str) else stored) == document  # SQLite text, PostgreSQL jsonb
    finally:
        db.dispose()


def test_r0005_turns_the_cached_bounds_of_glb_bodies_to_z_up_and_back(seeded_url: str) -> None:
    """glTF is +Y up: a box 30 mm along glTF's y is 30 mm along the component's z; before r0005 the cached
    bounds kept glTF's axes."""
    import dataclasses

    import trimesh

    from db.fitting_types import find_fitting_type, update_fitting_type
    from planner.catalog import MeshBody

    db = connect(seeded_url)
    try:
        stored = find_fitting_type(db, "HyLok CUA-4-STEL")
        assert stored is not None
        glb = trimesh.Scene(trimesh.creation.box(extents=[0.05, 0.03, 0.02])).export(file_type="glb")
        updated = update_fitting_type(
            db, stored.id, stored.version, lambda ft: dataclasses.replace(ft, body=MeshBody("glb", glb))
        )
        z_up = ((-0.025, -0.01, -0.015), (0.025, 0.01, 0.015))
        assert updated.mesh is not None and np.allclose(updated.mesh.bounds_m, z_up)
        before = _catalog_rows(db)

        downgrade(seeded_url, "r0004")
        back = find_fitting_type(db, "HyLok CUA-4-STEL")
        assert back is not None and back.mesh is not None
        assert np.allclose(back.mesh.bounds_m, ((-0.025, -0.015, -0.01), (0.025, 0.015, 0.01)))  # glTF's axes, as r0004 had them
        upgrade(seeded_url)
        assert _catalog_rows(db) == before
    finally:
        db.dispose()


@pytest.mark.parametrize("revision", ["r0099", "nonsense"])
def test_an_unknown_revision_is_refused(migrated_url: str, revision: str) -> None:
    with pytest.raises(Exception, match=revision):
        upgrade(migrated_url, revision)
    assert current_revision(migrated_url) == head_revision()

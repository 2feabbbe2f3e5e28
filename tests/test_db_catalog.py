"""The feature database as the planner sees it: seed, DatabaseCatalog, generic primitives, stored documents."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import pytest
from sqlalchemy import func, select

from db.catalog import DatabaseCatalog
from db.documents import (
    create_layout,
    create_plan,
    delete_layout,
    get_layout,
    layouts_using,
    list_layouts,
    list_plans,
    plan_names,
    plans_using,
)
from db.engine import Database
from db.errors import InUseError, StaleVersionError
from db.fitting_types import create_fitting_type, delete_fitting_type, find_fitting_type, update_fitting_type
from db.models import FittingTypeRow, PortRow, SealingFeatureRow, SensorProfileRow
from db.seed import seed
from planner import catalog as core_catalog
from planner.catalog import FeatureCatalog, SealingFeature
from planner.catalog_file import builtin_catalog
from planner.errors import InputError
from planner.examples import paper_bend

UNION = "HyLok CUA-4-STEL"


def _count(db: Database, model: type) -> int:
    with db.reading() as session:
        return int(session.scalar(select(func.count()).select_from(model)) or 0)


def test_seeded_database_catalog_agrees_with_builtin_catalog(seeded_database: Database) -> None:
    catalog = DatabaseCatalog(seeded_database.read_sessions)
    builtin = builtin_catalog()
    assert isinstance(catalog, FeatureCatalog)
    assert catalog.fitting_type_names() == builtin.fitting_type_names()
    assert catalog.sensor_profile_names() == builtin.sensor_profile_names()
    for name in builtin.fitting_type_names():
        assert catalog.fitting_type(name) == builtin.fitting_type(name), name
    for name in builtin.sensor_profile_names():
        assert catalog.sensor_profile(name) == builtin.sensor_profile(name), name
    assert catalog.fitting_type("no such fitting") is None
    assert catalog.sensor_profile("no such sensor") is None


def test_seed_union_has_a_dominant_circle_at_each_nut_to_tube_transition(seeded_database: Database) -> None:
    union = DatabaseCatalog(seeded_database.read_sessions).fitting_type(UNION)
    assert union is not None and union.approximate
    tube_side = [f for f in union.sealing_features if f.id.endswith("_tube")]
    body_side = [f for f in union.sealing_features if f.id.endswith("_body")]
    assert len(tube_side) == 2 and len(body_side) == 2  # both ends of each of the two nuts
    assert min(f.leak_share for f in tube_side) > max(f.leak_share for f in body_side)
    ports_x = sorted(p.position_m[0] for p in union.ports)
    assert sorted(f.primitive.centre_m[0] for f in tube_side) == pytest.approx(ports_x)


def test_seeding_twice_adds_nothing_and_keeps_edits(seeded_database: Database) -> None:
    counts = {m: _count(seeded_database, m) for m in (FittingTypeRow, SealingFeatureRow, PortRow, SensorProfileRow)}
    stored = find_fitting_type(seeded_database, UNION)
    assert stored is not None
    update_fitting_type(seeded_database, stored.id, stored.version, lambda ft: dataclasses.replace(ft, notes="checked on site"))

    report = seed(seeded_database)

    assert report.fitting_types.created == [] and report.sensor_profiles.created == []
    assert {m: _count(seeded_database, m) for m in counts} == counts
    again = find_fitting_type(seeded_database, UNION)
    assert again is not None and again.fitting_type.notes == "checked on site"


def test_updates_need_the_current_version(seeded_database: Database) -> None:
    stored = find_fitting_type(seeded_database, UNION)
    assert stored is not None and stored.version == 1
    updated = update_fitting_type(seeded_database, stored.id, 1, lambda ft: dataclasses.replace(ft, manufacturer="Hy-Lok Corp."))
    assert updated.version == 2
    with pytest.raises(StaleVersionError, match="at version 2, the request was based on version 1"):
        update_fitting_type(seeded_database, stored.id, 1, lambda ft: dataclasses.replace(ft, manufacturer="lost update"))
    current = find_fitting_type(seeded_database, UNION)
    assert current is not None and current.fitting_type.manufacturer == "Hy-Lok Corp." and current.version == 2


def test_deleting_a_fitting_type_removes_its_product_data(seeded_database: Database) -> None:
    stored = find_fitting_type(seeded_database, UNION)
    assert stored is not None
    features_before = _count(seeded_database, SealingFeatureRow)
    delete_fitting_type(seeded_database, stored.id, stored.version)
    assert find_fitting_type(seeded_database, UNION) is None
    assert _count(seeded_database, SealingFeatureRow) == features_before - len(stored.fitting_type.sealing_features)
    with seeded_database.reading() as session:
        assert session.scalar(select(func.count()).where(PortRow.fitting_type_id == stored.id)) == 0


def test_a_feature_outside_the_body_is_refused_with_its_path(seeded_database: Database) -> None:
    stored = find_fitting_type(seeded_database, UNION)
    assert stored is not None
    ft = stored.fitting_type
    far = SealingFeature("stray", core_catalog.CirclePrimitive((0.5, 0.0, 0.0), 0.003, (1.0, 0.0, 0.0)))
    with pytest.raises(InputError, match=r"sealing_features\[4\]\.params\.centre: centre \[500\.0, 0\.0, 0\.0\] mm lies outside"):
        update_fitting_type(
            seeded_database,
            stored.id,
            stored.version,
            lambda cur: dataclasses.replace(cur, sealing_features=(*ft.sealing_features, far)),
        )
    current = find_fitting_type(seeded_database, UNION)
    assert current is not None and current.version == stored.version and current.fitting_type == ft


@dataclasses.dataclass(frozen=True)
class _ArcPrimitive:
    """A test-only primitive: proves a new kind needs code in planner.catalog, not a schema change."""

    kind: ClassVar[str] = "arc"
    centre_m: tuple[float, float, float]
    radius_m: float
    axis: tuple[float, float, float]
    sweep_rad: float

    @classmethod
    def from_params(cls, params: Mapping[str, Any], units: str = "m") -> _ArcPrimitive:
        scale = 1e-3 if units == "mm" else 1.0
        return cls(
            tuple(float(v) * scale for v in params["centre"]),
            float(params["radius"]) * scale,
            tuple(params["axis"]),
            float(params["sweep"]),
        )  # type: ignore[arg-type]

    def to_params(self, units: str = "m") -> dict[str, Any]:
        scale = 1e3 if units == "mm" else 1.0
        return {
            "centre": [v * scale for v in self.centre_m],
            "radius": self.radius_m * scale,
            "axis": list(self.axis),
            "sweep": self.sweep_rad,
        }

    def bounds_m(self) -> np.ndarray:
        c = np.asarray(self.centre_m)
        return np.stack([c - self.radius_m, c + self.radius_m])


def test_a_new_primitive_kind_is_stored_without_a_schema_change(
    seeded_database: Database, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(core_catalog.PRIMITIVE_KINDS, "arc", _ArcPrimitive)
    stored = find_fitting_type(seeded_database, UNION)
    assert stored is not None
    arc = SealingFeature("weld_seam", _ArcPrimitive((0.0, 0.0, 0.0), 0.004, (1.0, 0.0, 0.0), np.pi), 0.0, "test arc")  # type: ignore[arg-type]
    update_fitting_type(
        seeded_database,
        stored.id,
        stored.version,
        lambda ft: dataclasses.replace(ft, sealing_features=(*ft.sealing_features, arc)),
    )
    back = DatabaseCatalog(seeded_database.read_sessions).fitting_type(UNION)
    assert back is not None and back.feature("weld_seam").primitive == arc.primitive
    with seeded_database.reading() as session:
        row = session.scalars(select(SealingFeatureRow).where(SealingFeatureRow.feature_id == "weld_seam")).one()
        assert row.kind == "arc" and row.params["sweep"] == pytest.approx(np.pi)


def test_stored_layouts_and_plans_record_their_fitting_types(seeded_database: Database) -> None:
    layout_doc = paper_bend()
    layout = create_layout(seeded_database, "bend demo", layout_doc)
    assert layout.fitting_types == tuple(sorted({c["fitting_type"] for c in layout_doc["components"] if c["type"] == "fitting"}))
    plan = create_plan(seeded_database, "bend plan", {"format": "sniffpath.plan/1", "layout": layout_doc, "poses": []})
    assert plan.fitting_types == layout.fitting_types
    assert get_layout(seeded_database, layout.id).document == layout_doc
    assert [d.id for d in list_layouts(seeded_database)] == [layout.id]
    used = layout.fitting_types[0]
    assert [d.name for d in layouts_using(seeded_database, used)] == ["bend demo"]
    assert [d.name for d in plans_using(seeded_database, used)] == ["bend plan"]
    second = create_plan(seeded_database, "bend plan 2", {"format": "sniffpath.plan/1", "layout": layout_doc, "poses": []})
    # The viewer's list: names in storage order, the same as the full listing's, without the documents.
    assert plan_names(seeded_database) == [(plan.id, "bend plan"), (second.id, "bend plan 2")]
    assert plan_names(seeded_database) == [(d.id, d.name) for d in list_plans(seeded_database)]


def test_the_plan_list_reads_the_stored_summaries_not_the_documents(seeded_database: Database) -> None:
    from sqlalchemy import event

    layout_doc = paper_bend()
    document = {
        "format": "sniffpath.plan/1",
        "layout": layout_doc,
        "layout_name": "bend",
        "sensor": "XXS-H2",
        "strategy": "nearest",
        "min_rate_mln_min": 20.0,
        "poses": [{}] * 7,
        "segments": [{}] * 2,
        "totals": {"duration_s": 12.5, "inspection_length_m": 0.4, "transit_length_m": 0.1},
        "warnings": ["w1"],
    }
    plan = create_plan(seeded_database, "bend plan", document)
    statements: list[str] = []

    def seen(_conn: Any, _cursor: Any, statement: str, *_: Any) -> None:
        statements.append(statement)

    event.listen(seeded_database.engine, "before_cursor_execute", seen)
    try:
        (listed,) = list_plans(seeded_database)
    finally:
        event.remove(seeded_database.engine, "before_cursor_execute", seen)
    assert statements and not any("document" in s for s in statements), statements
    assert (listed.id, listed.name, listed.fitting_types) == (plan.id, "bend plan", plan.fitting_types)
    assert listed.summary == {
        "layout_name": "bend",
        "sensor": "XXS-H2",
        "min_rate_mln_min": 20.0,
        "strategy": "nearest",
        "poses": 7,
        "segments": 2,
        "duration_s": 12.5,
        "inspection_length_m": 0.4,
        "transit_length_m": 0.1,
        "warnings": ["w1"],
    }


def test_deleting_a_used_fitting_type_is_refused_naming_the_users(seeded_database: Database) -> None:
    layout = create_layout(seeded_database, "bend demo", paper_bend())
    create_plan(seeded_database, "bend plan", {"layout": paper_bend()})
    stored = find_fitting_type(seeded_database, layout.fitting_types[0])
    assert stored is not None
    with pytest.raises(InUseError, match=r"used by stored layouts 'bend demo' \(id \d+\); plans 'bend plan'"):
        delete_fitting_type(seeded_database, stored.id, stored.version)
    with pytest.raises(InUseError, match="cannot rename"):
        update_fitting_type(seeded_database, stored.id, stored.version, lambda ft: dataclasses.replace(ft, name="renamed"))
    assert find_fitting_type(seeded_database, stored.fitting_type.name) is not None
    delete_layout(seeded_database, layout.id)
    with pytest.raises(InUseError, match="plans 'bend plan'"):
        delete_fitting_type(seeded_database, stored.id, stored.version)


def test_a_layout_with_an_unknown_fitting_type_is_refused(database: Database) -> None:
    with pytest.raises(InputError, match="fitting_types: not in the feature database: 'HyLok CUA-4-STEL'"):
        create_layout(database, "bend demo", paper_bend())
    assert list_layouts(database) == []


def test_a_second_type_with_the_same_name_is_refused(seeded_database: Database) -> None:
    from db.errors import ConflictError

    union = builtin_catalog().fitting_type(UNION)
    assert union is not None
    with pytest.raises(ConflictError, match="name: a fitting type named 'HyLok CUA-4-STEL' already exists"):
        create_fitting_type(seeded_database, union)

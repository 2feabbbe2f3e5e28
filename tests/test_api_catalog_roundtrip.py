"""Property: any valid sealing circle comes back from the database as it was sent (mm -> m -> mm)."""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from db.catalog import DatabaseCatalog
from db.engine import Database
from planner.catalog import primitive_from
from tests.db_fixtures import EDITOR

UNION = "HyLok CUA-4-STEL"

coordinate = st.floats(-5.0, 5.0, allow_nan=False)
direction = st.tuples(*(st.floats(-1.0, 1.0, allow_nan=False) for _ in range(3))).filter(lambda v: np.linalg.norm(v) > 0.1)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    x=st.floats(-22.0, 22.0, allow_nan=False),
    y=coordinate,
    z=coordinate,
    radius=st.floats(0.05, 8.0, allow_nan=False),
    raw_axis=direction,
)
def test_a_sealing_circle_round_trips_through_the_api_and_the_database(
    catalog_api: Any, seeded_database: Database, x: float, y: float, z: float, radius: float, raw_axis: tuple[float, float, float]
) -> None:
    (line,) = catalog_api.get("/api/fitting-types", params={"name": UNION}).json()
    axis = (np.asarray(raw_axis) / np.linalg.norm(raw_axis)).tolist()
    params = {"centre": [x, y, z], "radius": radius, "axis": axis}
    base = f"/api/fitting-types/{line['id']}/sealing-features"
    created = catalog_api.post(base, json={"version": line["version"], "id": "probe", "params": params}, headers=EDITOR)
    assert created.status_code == 201, created.text
    try:
        back = created.json()["params"]
        assert np.allclose(back["centre"], params["centre"], rtol=1e-12, atol=1e-9)
        assert np.isclose(back["radius"], radius, rtol=1e-12)
        assert np.allclose(back["axis"], axis, atol=1e-12)
        stored = DatabaseCatalog(seeded_database.read_sessions).fitting_type(UNION)
        assert stored is not None
        assert stored.feature("probe").primitive == primitive_from("circle", params, "mm")
    finally:
        version = created.json()["fitting_type_version"]
        assert catalog_api.delete(f"{base}/probe", params={"version": version}, headers=EDITOR).status_code == 204

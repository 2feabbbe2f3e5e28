"""Leaks from request bodies: explicit geometry, or placed on a stored layout or plan (used by the simulator service)."""

from __future__ import annotations

from typing import Any

import numpy as np

from db import documents
from db.engine import Database
from planner.errors import InputError, Problem
from planner.geometry import WorldLayout
from planner.layout_io import layout_from_data
from planner.pipeline import prepare
from server.schemas.simulate import ExplicitLeakIn, PlacedLeakIn
from simulator.bodies import Cylinder
from simulator.leaks import Leak
from simulator.sensor import SensorProfile
from web.catalog import MemoCatalog, catalog_of
from web.leaks import LeakPlace, virtual_leak


def prefixed(exc: InputError, prefix: str) -> InputError:
    """The same problems with ``prefix.`` in front of each path."""
    return InputError([Problem(f"{prefix}.{p.path}" if p.path else prefix, p.message) for p in exc.problems], exc.source)


def sensor_named(catalog: MemoCatalog, name: str, path: str = "sensor") -> SensorProfile:
    sensor = catalog.sensor_profile(name)
    if sensor is None:
        known = ", ".join(catalog.sensor_profile_names()) or "(none)"
        raise InputError([Problem(path, f"unknown sensor profile {name!r}; known: {known}")])
    return sensor


def layout_document(db: Database, layout_id: int | None, plan_id: int | None) -> dict[str, Any]:
    """The layout (file form) of a stored layout or of a stored plan."""
    if layout_id is not None:
        return documents.get_layout(db, layout_id).document
    assert plan_id is not None
    layout = documents.get_plan(db, plan_id).document.get("layout")
    if not isinstance(layout, dict):
        raise InputError([Problem("leak.plan_id", f"stored plan {plan_id} carries no layout")])
    return layout


def world_of(document: dict[str, Any], catalog: MemoCatalog) -> WorldLayout:
    """The layout in the world frame (sealing circles, pipe runs, bodies)."""
    return prepare(layout_from_data(document), catalog)[1]


def leak_from(body: ExplicitLeakIn | PlacedLeakIn, db: Database, catalog: MemoCatalog) -> Leak:
    """The simulator's :class:`simulator.leaks.Leak` for a request's leak; InputError paths start with ``leak.``."""
    if isinstance(body, ExplicitLeakIn):
        try:
            return Leak(
                position_world_m=np.array(body.position_m),
                outflow_world=np.array(body.outflow),
                geometry=body.geometry,
                rate_mln_min=body.rate_mln_min,
                body=tuple(Cylinder(np.array(c.start_m), np.array(c.end_m), c.radius_m) for c in body.body),
                axis_world=np.array(body.axis),
                radius_m=body.radius_m,
            )
        except ValueError as exc:
            text = str(exc)
            names = {"outflow_world": "outflow", "axis_world": "axis", "position_world_m": "position_m"}
            field = next((api for name, api in names.items() if name in text), text.partition(":")[0])
            return _raise(f"leak.{field}", text)
    world = world_of(layout_document(db, body.layout_id, body.plan_id), catalog)
    place = LeakPlace(body.component_id, body.feature_id, body.along)
    try:
        return virtual_leak(world, place, body.rate_mln_min, body.direction_deg, body.geometry)
    except InputError as exc:
        raise prefixed(exc, "leak") from None


def _raise(path: str, message: str) -> Leak:
    raise InputError([Problem(path, message)])


__all__ = ["catalog_of", "layout_document", "leak_from", "prefixed", "sensor_named", "world_of"]

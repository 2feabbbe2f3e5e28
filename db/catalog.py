"""The planner's :class:`planner.catalog.FeatureCatalog`, backed by the feature database."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session, sessionmaker

from db import fitting_types, sensor_profiles
from db.convert import fitting_type_from_row, sensor_profile_from_row
from db.models import FittingTypeRow, SensorProfileRow
from planner.catalog import FittingType
from simulator.sensor import SensorProfile


class DatabaseCatalog:
    """Reads fitting types and sensor profiles from the database, one short read per call.

    Satisfies :class:`planner.catalog.FeatureCatalog`; what it returns are the
    planner's own frozen dataclasses, detached from any session.
    """

    def __init__(self, session_factory: sessionmaker[Session]) -> None:
        self._sessions = session_factory

    def fitting_type(self, name: str) -> FittingType | None:
        with self._sessions() as session:
            row = fitting_types.row_by_name(session, name)
            return None if row is None else fitting_type_from_row(row)

    def fitting_type_names(self) -> list[str]:
        with self._sessions() as session:
            # Sorted in Python: database collations differ (PostgreSQL's locale vs SQLite's bytes).
            return sorted(session.scalars(select(FittingTypeRow.name)))

    def sensor_profile(self, name: str) -> SensorProfile | None:
        with self._sessions() as session:
            row = sensor_profiles.row_by_name(session, name)
            return None if row is None else sensor_profile_from_row(row)

    def sensor_profile_names(self) -> list[str]:
        with self._sessions() as session:
            return sorted(session.scalars(select(SensorProfileRow.name)))

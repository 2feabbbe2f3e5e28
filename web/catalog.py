"""A memoising :class:`planner.catalog.FeatureCatalog` over the database, for one request or one scene.

:class:`db.catalog.DatabaseCatalog` makes one short read per call; a plant of
5,000 fittings asks for the same few types thousands of times. This wrapper asks
the database once per name.
"""

from __future__ import annotations

from db.catalog import DatabaseCatalog
from db.engine import Database
from planner.catalog import FeatureCatalog, FittingType
from simulator.sensor import SensorProfile


class MemoCatalog:
    """Remembers every answer of the wrapped catalog (fitting types and sensors do not change within a request)."""

    def __init__(self, inner: FeatureCatalog) -> None:
        self._inner = inner
        self._types: dict[str, FittingType | None] = {}
        self._sensors: dict[str, SensorProfile | None] = {}
        self._type_names: list[str] | None = None
        self._sensor_names: list[str] | None = None

    def fitting_type(self, name: str) -> FittingType | None:
        if name not in self._types:
            self._types[name] = self._inner.fitting_type(name)
        return self._types[name]

    def fitting_type_names(self) -> list[str]:
        if self._type_names is None:
            self._type_names = self._inner.fitting_type_names()
        return list(self._type_names)

    def sensor_profile(self, name: str) -> SensorProfile | None:
        if name not in self._sensors:
            self._sensors[name] = self._inner.sensor_profile(name)
        return self._sensors[name]

    def sensor_profile_names(self) -> list[str]:
        if self._sensor_names is None:
            self._sensor_names = self._inner.sensor_profile_names()
        return list(self._sensor_names)


def catalog_of(db: Database) -> MemoCatalog:
    """A fresh memoising catalog on ``db``."""
    return MemoCatalog(DatabaseCatalog(db.read_sessions))

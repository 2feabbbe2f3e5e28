"""What repository functions return: core objects plus their storage metadata (id, version, times).

Plain frozen dataclasses, detached from any session, so callers (server, CLI) never
touch ORM objects or lazy loads.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from db.mesh import MeshInfo
from planner.catalog import FittingType
from simulator.sensor import SensorProfile


@dataclass(frozen=True)
class StoredFittingType:
    """A fitting type as stored: the core object (mesh bytes included) and its metadata."""

    id: int
    version: int
    created_at: datetime
    updated_at: datetime
    fitting_type: FittingType
    mesh: MeshInfo | None = None


@dataclass(frozen=True)
class FittingTypeSummary:
    """One line of the fitting-type list: registry data and counts, without product data."""

    id: int
    version: int
    name: str
    manufacturer: str
    kind: str
    tube_od_m: float
    approximate: bool
    body_kind: str | None
    n_sealing_features: int
    updated_at: datetime


@dataclass(frozen=True)
class StoredSensorProfile:
    """A sensor profile as stored."""

    id: int
    version: int
    created_at: datetime
    updated_at: datetime
    profile: SensorProfile


@dataclass(frozen=True)
class StoredDocument:
    """A stored layout or plan: its JSON document and the fitting types it uses (sorted names)."""

    id: int
    name: str
    created_at: datetime
    document: dict[str, Any]
    fitting_types: tuple[str, ...]


@dataclass(frozen=True)
class StoredPlanSummary:
    """One line of the plan list: the stored summary (:func:`db.documents.plan_summary_of`), not the document."""

    id: int
    name: str
    created_at: datetime
    summary: dict[str, Any]
    fitting_types: tuple[str, ...]

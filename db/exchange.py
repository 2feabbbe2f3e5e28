"""The whole catalogue in and out as one ``sniffpath.catalog/1`` document.

Import is validated completely before anything is written and runs in one
transaction: it stores everything or nothing. Entries are matched by name: new
names are created, changed ones overwritten (their version increases), identical
ones left alone; nothing is deleted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import selectinload

from db import fitting_types, sensor_profiles
from db.convert import fitting_type_from_row, sensor_profile_from_row
from db.engine import Database
from db.mesh import inspect_mesh
from db.models import FittingTypeRow, SensorProfileRow
from db.validation import fitting_type_problems
from planner.catalog import FittingType, MeshBody
from planner.catalog_file import catalog_to_dict, parse_catalog
from planner.errors import InputError, Problem
from simulator.sensor import SensorProfile


@dataclass
class ImportReport:
    """Names created, updated and left unchanged, per kind of entry."""

    created: list[str] = field(default_factory=list)
    updated: list[str] = field(default_factory=list)
    unchanged: list[str] = field(default_factory=list)

    def summary(self) -> str:
        return f"{len(self.created)} created, {len(self.updated)} updated, {len(self.unchanged)} unchanged"


def export_catalog(db: Database, units: str = "mm") -> dict[str, Any]:
    """Every fitting type and sensor profile, sorted by name, as a ``sniffpath.catalog/1`` dict."""
    with db.reading() as session:
        rows = session.scalars(
            select(FittingTypeRow).options(
                selectinload(FittingTypeRow.ports),
                selectinload(FittingTypeRow.body),
                selectinload(FittingTypeRow.sealing_features),
            )
        )
        fittings = sorted((fitting_type_from_row(r) for r in rows), key=lambda f: f.name)
        sensors = sorted((sensor_profile_from_row(r) for r in session.scalars(select(SensorProfileRow))), key=lambda s: s.name)
    return catalog_to_dict(fittings, sensors, units)


def _problems_in(fittings: list[FittingType]) -> list[Problem]:
    problems: list[Problem] = []
    for i, ft in enumerate(fittings):
        prefix = f"fitting_types[{i}]."
        bounds = None
        if isinstance(ft.body, MeshBody):
            try:
                bounds = np.asarray(inspect_mesh(ft.body.data, ft.body.file_format, "body.data_base64").bounds_m)
            except InputError as exc:
                problems += [Problem(prefix + p.path, p.message) for p in exc.problems]
                continue
        problems += [Problem(prefix + p.path, p.message) for p in fitting_type_problems(ft, bounds)]
    return problems


@dataclass
class CatalogImport:
    """What an import did, for fitting types and sensor profiles."""

    fitting_types: ImportReport = field(default_factory=ImportReport)
    sensor_profiles: ImportReport = field(default_factory=ImportReport)


def import_catalog(db: Database, data: Any, source: str | None = None) -> CatalogImport:
    """Validate a catalogue document and merge it into the database, all or nothing."""
    fittings, sensors = parse_catalog(data, source)
    problems = _problems_in(fittings)
    if problems:
        raise InputError(problems, source)
    return merge_catalog(db, fittings, sensors)


def merge_catalog(
    db: Database, fittings: list[FittingType], sensors: list[SensorProfile], overwrite: bool = True
) -> CatalogImport:
    """Create missing entries and (if ``overwrite``) overwrite changed ones, in one transaction."""
    report = CatalogImport()
    with db.writing() as session:
        for ft in fittings:
            row = fitting_types.row_by_name(session, ft.name)
            if row is None:
                fitting_types.store_new(session, ft)
                report.fitting_types.created.append(ft.name)
            elif not overwrite or fitting_type_from_row(row) == ft:
                report.fitting_types.unchanged.append(ft.name)
            else:
                fitting_types.claim_version(session, row.id, row.version)
                fitting_types.store_over(session, fitting_types.load_row(session, row.id), ft)
                report.fitting_types.updated.append(ft.name)
        for profile in sensors:
            srow = sensor_profiles.row_by_name(session, profile.name)
            if srow is None:
                sensor_profiles.store_new(session, profile)
                report.sensor_profiles.created.append(profile.name)
            elif not overwrite or sensor_profile_from_row(srow) == profile:
                report.sensor_profiles.unchanged.append(profile.name)
            else:
                sensor_profiles.claim_version(session, srow.id, srow.version)
                sensor_profiles.store_over(session, srow, profile)
                report.sensor_profiles.updated.append(profile.name)
    return report

"""Repository of fitting types: each public function is one transaction.

Writes validate the whole resulting fitting type (:mod:`db.validation`, meshes via
:mod:`db.mesh`) before anything is committed; any exception rolls the transaction
back, so a refused request leaves the database exactly as it was.

Optimistic concurrency: a write names the ``version`` it read. The first statement
of the transaction is ``UPDATE ... SET version = version + 1 WHERE id = ? AND
version = ?``; if it matches no row, someone else got there first and the write is
refused with :class:`db.errors.StaleVersionError`. That statement also takes the
row lock (PostgreSQL) or waits behind the other writer (SQLite, ``BEGIN
IMMEDIATE``), so two concurrent writers are serialised and exactly one wins.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from typing import Any, cast

import numpy as np
from sqlalchemy import CursorResult, func, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, selectinload

from db.base import utc_now
from db.convert import fitting_type_from_row, mesh_info_from_row, write_fitting_type
from db.engine import Database
from db.errors import ConflictError, InUseError, NotFoundError, StaleVersionError
from db.mesh import MeshInfo, inspect_mesh
from db.models import (
    BodyRow,
    FittingTypeRow,
    SealingFeatureRow,
    StoredLayoutFittingType,
    StoredLayoutRow,
    StoredPlanFittingType,
    StoredPlanRow,
)
from db.records import FittingTypeSummary, StoredFittingType
from db.validation import check_fitting_type
from planner.catalog import FittingType, MeshBody
from planner.errors import Problem

FittingTypeChange = Callable[[FittingType], FittingType]
"""A pure function from the stored fitting type to the one to store (may raise InputError)."""

_FULL = (
    selectinload(FittingTypeRow.ports),
    selectinload(FittingTypeRow.body),
    selectinload(FittingTypeRow.sealing_features),
)


def _record(row: FittingTypeRow) -> StoredFittingType:
    return StoredFittingType(
        id=row.id,
        version=row.version,
        created_at=row.created_at,
        updated_at=row.updated_at,
        fitting_type=fitting_type_from_row(row),
        mesh=mesh_info_from_row(row.body),
    )


def load_row(session: Session, type_id: int) -> FittingTypeRow:
    """The fitting-type row with its children, fresh from the database; NotFoundError if absent."""
    row = session.get(FittingTypeRow, type_id, options=_FULL, populate_existing=True)
    if row is None:
        raise NotFoundError("fitting type", type_id)
    return row


def row_by_name(session: Session, name: str) -> FittingTypeRow | None:
    """The fitting-type row called ``name``, or None."""
    return session.scalars(select(FittingTypeRow).where(FittingTypeRow.name == name).options(*_FULL)).one_or_none()


def usage(session: Session, type_id: int) -> tuple[list[tuple[int, str]], list[tuple[int, str]]]:
    """(layouts, plans) as (id, name) pairs that use the fitting type, sorted by id."""
    layouts = session.execute(
        select(StoredLayoutRow.id, StoredLayoutRow.name)
        .join(StoredLayoutFittingType, StoredLayoutFittingType.layout_id == StoredLayoutRow.id)
        .where(StoredLayoutFittingType.fitting_type_id == type_id)
        .order_by(StoredLayoutRow.id)
    ).all()
    plans = session.execute(
        select(StoredPlanRow.id, StoredPlanRow.name)
        .join(StoredPlanFittingType, StoredPlanFittingType.plan_id == StoredPlanRow.id)
        .where(StoredPlanFittingType.fitting_type_id == type_id)
        .order_by(StoredPlanRow.id)
    ).all()
    return [(i, n) for i, n in layouts], [(i, n) for i, n in plans]


def _mesh_info(row: FittingTypeRow | None, ft: FittingType) -> MeshInfo | None:
    """The MeshInfo of ``ft.body`` if it is a mesh: the stored one if the bytes are unchanged, else checked anew."""
    if not isinstance(ft.body, MeshBody):
        return None
    stored = mesh_info_from_row(row.body) if row is not None else None
    if stored is not None and stored.sha256 == hashlib.sha256(ft.body.data).hexdigest():
        return stored
    return inspect_mesh(ft.body.data, ft.body.file_format, path="body")


def _check_name_free(session: Session, name: str, own_id: int | None) -> None:
    query = select(FittingTypeRow.id).where(FittingTypeRow.name == name)
    if own_id is not None:
        query = query.where(FittingTypeRow.id != own_id)
    if session.scalar(query) is not None:
        raise ConflictError([Problem("name", f"a fitting type named {name!r} already exists")])


def _flush(session: Session, name: str) -> None:
    # The unique constraint is the backstop when another transaction took the name
    # between our check and our insert.
    try:
        session.flush()
    except IntegrityError:
        raise ConflictError([Problem("name", f"a fitting type named {name!r} already exists")]) from None


def store_new(session: Session, ft: FittingType) -> FittingTypeRow:
    """Validate ``ft`` and insert it (inside the caller's transaction)."""
    mesh = _mesh_info(None, ft)
    check_fitting_type(ft, None if mesh is None else np.asarray(mesh.bounds_m))
    _check_name_free(session, ft.name, None)
    now = utc_now()
    row = FittingTypeRow(version=1, created_at=now, updated_at=now)
    session.add(row)
    write_fitting_type(session, row, ft, mesh)
    _flush(session, ft.name)
    return row


def store_over(session: Session, row: FittingTypeRow, ft: FittingType) -> None:
    """Validate ``ft`` and write it over ``row`` (the caller has claimed the version)."""
    mesh = _mesh_info(row, ft)
    check_fitting_type(ft, None if mesh is None else np.asarray(mesh.bounds_m))
    if ft.name != row.name:
        _check_name_free(session, ft.name, row.id)
        layouts, plans = usage(session, row.id)
        if layouts or plans:
            raise InUseError(row.name, "rename", layouts, plans)
    write_fitting_type(session, row, ft, mesh)
    _flush(session, ft.name)


def claim_version(session: Session, type_id: int, expected_version: int) -> None:
    """Bump the version if it is still ``expected_version``; StaleVersionError / NotFoundError otherwise."""
    result = cast(
        CursorResult[Any],
        session.execute(
            update(FittingTypeRow)
            .where(FittingTypeRow.id == type_id, FittingTypeRow.version == expected_version)
            .values(version=FittingTypeRow.version + 1, updated_at=utc_now())
            .execution_options(synchronize_session=False)
        ),
    )
    if result.rowcount == 1:
        return
    current = session.scalar(select(FittingTypeRow.version).where(FittingTypeRow.id == type_id))
    if current is None:
        raise NotFoundError("fitting type", type_id)
    raise StaleVersionError("fitting type", type_id, expected_version, current)


# --- public, one transaction each -------------------------------------------------


def list_fitting_types(db: Database) -> list[FittingTypeSummary]:
    """All fitting types, by name, without product data (cheap: no mesh bytes)."""
    n_features = (
        select(func.count(SealingFeatureRow.id)).where(SealingFeatureRow.fitting_type_id == FittingTypeRow.id).scalar_subquery()
    )
    with db.reading() as session:
        rows = session.execute(
            select(FittingTypeRow, BodyRow.kind, n_features).outerjoin(BodyRow, BodyRow.fitting_type_id == FittingTypeRow.id)
        ).all()
        summaries = [
            FittingTypeSummary(
                id=r.id,
                version=r.version,
                name=r.name,
                manufacturer=r.manufacturer,
                kind=r.kind,
                tube_od_m=r.tube_od_m,
                approximate=r.approximate,
                body_kind=body_kind,
                n_sealing_features=int(count),
                updated_at=r.updated_at,
            )
            for r, body_kind, count in rows
        ]
    # Sorted in Python so both backends agree (collations differ).
    return sorted(summaries, key=lambda s: s.name)


def get_fitting_type(db: Database, type_id: int) -> StoredFittingType:
    """The fitting type with that id; NotFoundError if none."""
    with db.reading() as session:
        return _record(load_row(session, type_id))


def find_fitting_type(db: Database, name: str) -> StoredFittingType | None:
    """The fitting type called ``name``, or None."""
    with db.reading() as session:
        row = row_by_name(session, name)
        return None if row is None else _record(row)


def create_fitting_type(db: Database, ft: FittingType) -> StoredFittingType:
    """Store a new fitting type (version 1); InputError if invalid, ConflictError if the name is taken."""
    with db.writing() as session:
        row = store_new(session, ft)
        return _record(load_row(session, row.id))


def update_fitting_type(db: Database, type_id: int, expected_version: int, change: FittingTypeChange) -> StoredFittingType:
    """Apply ``change`` to the stored fitting type, if it is still at ``expected_version``.

    ``change`` sees the current state and returns the new one; whatever it raises
    (InputError for bad input) rolls everything back. The version increases by one.
    """
    with db.writing() as session:
        claim_version(session, type_id, expected_version)
        row = load_row(session, type_id)
        store_over(session, row, change(fitting_type_from_row(row)))
        return _record(load_row(session, type_id))


def replace_fitting_type(db: Database, type_id: int, expected_version: int, ft: FittingType) -> StoredFittingType:
    """Overwrite the stored fitting type with ``ft`` (see :func:`update_fitting_type`)."""
    return update_fitting_type(db, type_id, expected_version, lambda _current: ft)


def delete_fitting_type(db: Database, type_id: int, expected_version: int) -> None:
    """Delete a fitting type and its product data; InUseError if a stored layout or plan uses it."""
    with db.writing() as session:
        claim_version(session, type_id, expected_version)
        row = load_row(session, type_id)
        layouts, plans = usage(session, type_id)
        if layouts or plans:
            raise InUseError(row.name, "delete", layouts, plans)
        session.delete(row)
        try:
            session.flush()
        except IntegrityError:
            # A layout or plan that uses the type was stored after our check: the
            # link table's RESTRICT foreign key refuses, and so do we.
            raise ConflictError(
                [Problem("", f"cannot delete fitting type {row.name!r}: a stored layout or plan uses it")]
            ) from None

"""Repository of sensor profiles: each public function is one transaction (see :mod:`db.fitting_types`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

from sqlalchemy import CursorResult, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from db.base import utc_now
from db.convert import sensor_profile_from_row, write_sensor_profile
from db.engine import Database
from db.errors import ConflictError, NotFoundError, StaleVersionError
from db.models import SensorProfileRow
from db.records import StoredSensorProfile
from planner.errors import Problem
from simulator.sensor import SensorProfile

SensorProfileChange = Callable[[SensorProfile], SensorProfile]


def _record(row: SensorProfileRow) -> StoredSensorProfile:
    return StoredSensorProfile(row.id, row.version, row.created_at, row.updated_at, sensor_profile_from_row(row))


def _load(session: Session, profile_id: int) -> SensorProfileRow:
    row = session.get(SensorProfileRow, profile_id, populate_existing=True)
    if row is None:
        raise NotFoundError("sensor profile", profile_id)
    return row


def row_by_name(session: Session, name: str) -> SensorProfileRow | None:
    """The sensor-profile row called ``name``, or None."""
    return session.scalars(select(SensorProfileRow).where(SensorProfileRow.name == name)).one_or_none()


def _taken(name: str) -> ConflictError:
    return ConflictError([Problem("name", f"a sensor profile named {name!r} already exists")])


def _write(session: Session, row: SensorProfileRow, profile: SensorProfile) -> None:
    clash = session.scalar(select(SensorProfileRow.id).where(SensorProfileRow.name == profile.name))
    if clash is not None and clash != row.id:
        raise _taken(profile.name)
    write_sensor_profile(row, profile)
    session.add(row)
    try:
        session.flush()
    except IntegrityError:
        raise _taken(profile.name) from None


def store_new(session: Session, profile: SensorProfile) -> SensorProfileRow:
    """Insert ``profile`` (inside the caller's transaction)."""
    now = utc_now()
    row = SensorProfileRow(version=1, created_at=now, updated_at=now)
    _write(session, row, profile)
    return row


def claim_version(session: Session, profile_id: int, expected_version: int) -> None:
    """Bump the version if it is still ``expected_version``; StaleVersionError / NotFoundError otherwise."""
    result = cast(
        CursorResult[Any],
        session.execute(
            update(SensorProfileRow)
            .where(SensorProfileRow.id == profile_id, SensorProfileRow.version == expected_version)
            .values(version=SensorProfileRow.version + 1, updated_at=utc_now())
            .execution_options(synchronize_session=False)
        ),
    )
    if result.rowcount == 1:
        return
    current = session.scalar(select(SensorProfileRow.version).where(SensorProfileRow.id == profile_id))
    if current is None:
        raise NotFoundError("sensor profile", profile_id)
    raise StaleVersionError("sensor profile", profile_id, expected_version, current)


def store_over(session: Session, row: SensorProfileRow, profile: SensorProfile) -> None:
    """Write ``profile`` over ``row`` (the caller has claimed the version)."""
    _write(session, row, profile)


def list_sensor_profiles(db: Database) -> list[StoredSensorProfile]:
    """All sensor profiles, by name."""
    with db.reading() as session:
        records = [_record(r) for r in session.scalars(select(SensorProfileRow))]
    return sorted(records, key=lambda r: r.profile.name)


def get_sensor_profile(db: Database, profile_id: int) -> StoredSensorProfile:
    """The sensor profile with that id; NotFoundError if none."""
    with db.reading() as session:
        return _record(_load(session, profile_id))


def find_sensor_profile(db: Database, name: str) -> StoredSensorProfile | None:
    """The sensor profile called ``name``, or None."""
    with db.reading() as session:
        row = row_by_name(session, name)
        return None if row is None else _record(row)


def create_sensor_profile(db: Database, profile: SensorProfile) -> StoredSensorProfile:
    """Store a new sensor profile (version 1); ConflictError if the name is taken."""
    with db.writing() as session:
        row = store_new(session, profile)
        return _record(_load(session, row.id))


def update_sensor_profile(
    db: Database, profile_id: int, expected_version: int, change: SensorProfileChange
) -> StoredSensorProfile:
    """Apply ``change`` to the stored profile if it is still at ``expected_version``; the version increases by one."""
    with db.writing() as session:
        claim_version(session, profile_id, expected_version)
        row = _load(session, profile_id)
        store_over(session, row, change(sensor_profile_from_row(row)))
        return _record(_load(session, profile_id))


def delete_sensor_profile(db: Database, profile_id: int, expected_version: int) -> None:
    """Delete a sensor profile if it is still at ``expected_version``."""
    with db.writing() as session:
        claim_version(session, profile_id, expected_version)
        session.delete(_load(session, profile_id))

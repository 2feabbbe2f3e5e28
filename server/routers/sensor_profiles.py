"""``/api/sensor-profiles``: the sniffer instruments."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from db import sensor_profiles as repo
from server.deps import DatabaseDep, EditorDep
from server.schemas.common import ERROR_RESPONSES, MAX_INT, RowId
from server.schemas.sensor_profiles import (
    SensorProfileCreate,
    SensorProfilePublic,
    SensorProfileUpdate,
    apply_update,
    profile_from_create,
    profile_public,
)

router = APIRouter(prefix="/sensor-profiles", tags=["sensor profiles"], responses=ERROR_RESPONSES)


@router.get("")
def list_sensor_profiles(db: DatabaseDep) -> list[SensorProfilePublic]:
    """All sensor profiles, sorted by name."""
    return [profile_public(p) for p in repo.list_sensor_profiles(db)]


@router.post("", status_code=status.HTTP_201_CREATED)
def create_sensor_profile(body: SensorProfileCreate, db: DatabaseDep, _: EditorDep) -> SensorProfilePublic:
    """Create a sensor profile (version 1)."""
    return profile_public(repo.create_sensor_profile(db, profile_from_create(body)))


@router.get("/{profile_id}")
def get_sensor_profile(profile_id: RowId, db: DatabaseDep) -> SensorProfilePublic:
    """One sensor profile."""
    return profile_public(repo.get_sensor_profile(db, profile_id))


@router.patch("/{profile_id}")
def update_sensor_profile(profile_id: RowId, body: SensorProfileUpdate, db: DatabaseDep, _: EditorDep) -> SensorProfilePublic:
    """Change a sensor profile; refused with 409 if ``version`` is not the stored one."""
    return profile_public(repo.update_sensor_profile(db, profile_id, body.version, lambda current: apply_update(current, body)))


@router.delete("/{profile_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_sensor_profile(
    profile_id: RowId,
    version: Annotated[int, Query(ge=1, le=MAX_INT, description="The version the deletion is based on.")],
    db: DatabaseDep,
    _: EditorDep,
) -> Response:
    """Delete a sensor profile."""
    repo.delete_sensor_profile(db, profile_id, version)
    return Response(status_code=status.HTTP_204_NO_CONTENT)

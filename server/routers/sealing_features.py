"""``/api/fitting-types/{type_id}/sealing-features``: a fitting type's sealing primitives.

Every change is a change of the fitting type: it names the type's ``version`` and
increases it, and the whole type is validated again (e.g. the centre must lie in
the part's bounds).
"""

from __future__ import annotations

import dataclasses
from typing import Annotated

from fastapi import APIRouter, Query, Response, status

from db import fitting_types as repo
from db.errors import ConflictError, NotFoundError
from planner.catalog import FittingType
from planner.errors import InputError, Problem
from server.deps import DatabaseDep, EditorDep
from server.schemas.common import ERROR_RESPONSES, MAX_INT, RowId
from server.schemas.sealing_features import (
    SealingFeatureCreate,
    SealingFeaturePublic,
    SealingFeatureUpdate,
    feature_out,
    feature_public,
    sealing_feature,
)

router = APIRouter(prefix="/fitting-types/{type_id}/sealing-features", tags=["sealing features"], responses=ERROR_RESPONSES)

VersionQuery = Annotated[int, Query(ge=1, le=MAX_INT, description="The fitting type's version the deletion is based on.")]


def _index(ft: FittingType, feature_id: str) -> int:
    for k, f in enumerate(ft.sealing_features):
        if f.id == feature_id:
            return k
    raise NotFoundError(f"sealing feature of {ft.name!r}", feature_id)


def _relative_to_feature(exc: InputError, index: int) -> InputError:
    """Problems of the edited feature at its own paths (``params.centre``), others at the type's."""
    prefix = f"sealing_features[{index}]."
    return InputError([Problem(p.path.removeprefix(prefix), p.message) for p in exc.problems])


@router.get("")
def list_sealing_features(type_id: RowId, db: DatabaseDep) -> list[SealingFeaturePublic]:
    """The fitting type's sealing features, in order."""
    stored = repo.get_fitting_type(db, type_id)
    return [feature_public(stored, f.id) for f in stored.fitting_type.sealing_features]


@router.get("/{feature_id}")
def get_sealing_feature(type_id: RowId, feature_id: str, db: DatabaseDep) -> SealingFeaturePublic:
    """One sealing feature."""
    stored = repo.get_fitting_type(db, type_id)
    _index(stored.fitting_type, feature_id)
    return feature_public(stored, feature_id)


@router.post("", status_code=status.HTTP_201_CREATED)
def create_sealing_feature(type_id: RowId, body: SealingFeatureCreate, db: DatabaseDep, _: EditorDep) -> SealingFeaturePublic:
    """Add a sealing feature at the end."""
    index = -1

    def change(current: FittingType) -> FittingType:
        nonlocal index
        index = len(current.sealing_features)
        if any(f.id == body.id for f in current.sealing_features):
            raise ConflictError([Problem("id", f"fitting type {current.name!r} already has a sealing feature {body.id!r}")])
        feature = sealing_feature(body.id, body.kind, body.params, body.leak_share, body.label)
        return dataclasses.replace(current, sealing_features=(*current.sealing_features, feature))

    try:
        stored = repo.update_fitting_type(db, type_id, body.version, change)
    except InputError as exc:
        raise _relative_to_feature(exc, index) from None
    return feature_public(stored, body.id)


@router.patch("/{feature_id}")
def update_sealing_feature(
    type_id: RowId, feature_id: str, body: SealingFeatureUpdate, db: DatabaseDep, _: EditorDep
) -> SealingFeaturePublic:
    """Change a sealing feature; omitted fields stay."""
    index = -1

    def change(current: FittingType) -> FittingType:
        nonlocal index
        index = _index(current, feature_id)
        old = feature_out(current.sealing_features[index])
        sent = body.model_fields_set
        feature = sealing_feature(
            feature_id,
            body.kind if "kind" in sent and body.kind is not None else old.kind,
            body.params if "params" in sent and body.params is not None else old.params,
            body.leak_share if "leak_share" in sent and body.leak_share is not None else old.leak_share,
            body.label if "label" in sent and body.label is not None else old.label,
        )
        if "params" not in sent and "kind" not in sent:
            feature = dataclasses.replace(feature, primitive=current.sealing_features[index].primitive)  # exact stored values
        features = list(current.sealing_features)
        features[index] = feature
        return dataclasses.replace(current, sealing_features=tuple(features))

    try:
        stored = repo.update_fitting_type(db, type_id, body.version, change)
    except InputError as exc:
        raise _relative_to_feature(exc, index) from None
    return feature_public(stored, feature_id)


@router.delete("/{feature_id}", status_code=status.HTTP_204_NO_CONTENT)
def delete_sealing_feature(type_id: RowId, feature_id: str, version: VersionQuery, db: DatabaseDep, _: EditorDep) -> Response:
    """Remove a sealing feature."""

    def change(current: FittingType) -> FittingType:
        index = _index(current, feature_id)
        return dataclasses.replace(
            current, sealing_features=current.sealing_features[:index] + current.sealing_features[index + 1 :]
        )

    repo.update_fitting_type(db, type_id, version, change)
    return Response(status_code=status.HTTP_204_NO_CONTENT)

"""Stored layouts and plans: JSON documents that remember which fitting types they use.

The web app stores uploaded layouts and computed plans here. The fitting types a
document uses are recorded in a link table (a foreign key with ON DELETE
RESTRICT), which is what lets the catalogue refuse to delete a type that is in use,
on SQLite and PostgreSQL alike. By default the names are read from the document
itself (a layout's fitting components; a plan's embedded layout).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, TypeVar

from sqlalchemy import select
from sqlalchemy.orm import Session, load_only, selectinload

from db.base import utc_now
from db.engine import Database
from db.errors import NotFoundError
from db.models import FittingTypeRow, StoredLayoutRow, StoredPlanRow
from db.records import StoredDocument, StoredPlanSummary
from planner.errors import InputError, Problem

DocumentRow = StoredLayoutRow | StoredPlanRow
D = TypeVar("D", StoredLayoutRow, StoredPlanRow)


def fitting_type_names_in(document: Any) -> set[str]:
    """The fitting-type names a layout (``components``) or plan (its embedded ``layout``) refers to."""
    if not isinstance(document, dict):
        return set()
    if isinstance(document.get("layout"), dict):
        return fitting_type_names_in(document["layout"])
    components = document.get("components")
    if not isinstance(components, list):
        return set()
    return {
        str(c["fitting_type"])
        for c in components
        if isinstance(c, dict) and c.get("type") == "fitting" and isinstance(c.get("fitting_type"), str)
    }


def _rows_for(session: Session, names: set[str]) -> list[FittingTypeRow]:
    rows = list(session.scalars(select(FittingTypeRow).where(FittingTypeRow.name.in_(sorted(names)))))
    missing = names - {r.name for r in rows}
    if missing:
        raise InputError(
            [Problem("fitting_types", f"not in the feature database: {', '.join(repr(n) for n in sorted(missing))}")]
        )
    return rows


def plan_summary_of(document: dict[str, Any]) -> dict[str, Any]:
    """What the plan list shows of a ``sniffpath.plan/1`` document, stored beside it (r0004 filled in older rows)."""
    totals = document.get("totals") or {}
    return {
        "layout_name": str(document.get("layout_name", "")),
        "sensor": str(document.get("sensor", "")),
        "min_rate_mln_min": float(document.get("min_rate_mln_min", 0.0)),
        "strategy": str(document.get("strategy", "")),
        "poses": len(document.get("poses") or []),
        "segments": len(document.get("segments") or []),
        "duration_s": float(totals.get("duration_s", 0.0)),
        "inspection_length_m": float(totals.get("inspection_length_m", 0.0)),
        "transit_length_m": float(totals.get("transit_length_m", 0.0)),
        "warnings": [str(w) for w in document.get("warnings") or []],
    }


def _record(row: DocumentRow) -> StoredDocument:
    return StoredDocument(row.id, row.name, row.created_at, dict(row.document), tuple(f.name for f in row.fitting_types))


def _create(
    db: Database, cls: type[D], name: str, document: dict[str, Any], fitting_types: Iterable[str] | None
) -> StoredDocument:
    names = set(fitting_types) if fitting_types is not None else fitting_type_names_in(document)
    if not name.strip():
        raise InputError([Problem("name", "must not be empty")])
    with db.writing() as session:
        row = cls(name=name, created_at=utc_now(), document=document)
        if isinstance(row, StoredPlanRow):
            row.summary = plan_summary_of(document)
        row.fitting_types = _rows_for(session, names)
        session.add(row)
        session.flush()
        return _record(row)


def _list(db: Database, cls: type[D]) -> list[StoredDocument]:
    with db.reading() as session:
        rows = session.scalars(select(cls).options(selectinload(cls.fitting_types)).order_by(cls.id))
        return [_record(r) for r in rows]


def _get(db: Database, cls: type[D], doc_id: int, what: str) -> StoredDocument:
    with db.reading() as session:
        row = session.get(cls, doc_id, options=[selectinload(cls.fitting_types)])
        if row is None:
            raise NotFoundError(what, doc_id)
        return _record(row)


def _delete(db: Database, cls: type[D], doc_id: int, what: str) -> None:
    with db.writing() as session:
        row = session.get(cls, doc_id)
        if row is None:
            raise NotFoundError(what, doc_id)
        session.delete(row)


def create_layout(
    db: Database, name: str, document: dict[str, Any], fitting_types: Iterable[str] | None = None
) -> StoredDocument:
    """Store a layout document; its fitting types (default: read from it) must exist in the catalogue."""
    return _create(db, StoredLayoutRow, name, document, fitting_types)


def list_layouts(db: Database) -> list[StoredDocument]:
    """All stored layouts, oldest first."""
    return _list(db, StoredLayoutRow)


def get_layout(db: Database, layout_id: int) -> StoredDocument:
    """The stored layout with that id; NotFoundError if none."""
    return _get(db, StoredLayoutRow, layout_id, "stored layout")


def delete_layout(db: Database, layout_id: int) -> None:
    """Delete a stored layout (its fitting types become deletable if nothing else uses them)."""
    _delete(db, StoredLayoutRow, layout_id, "stored layout")


def create_plan(db: Database, name: str, document: dict[str, Any], fitting_types: Iterable[str] | None = None) -> StoredDocument:
    """Store a plan document; its fitting types (default: from its embedded layout) must exist in the catalogue."""
    return _create(db, StoredPlanRow, name, document, fitting_types)


def list_plans(db: Database) -> list[StoredPlanSummary]:
    """All stored plans, oldest first, as their stored summaries: the documents are not read."""
    with db.reading() as session:
        rows = session.scalars(
            select(StoredPlanRow)
            .options(load_only(StoredPlanRow.id, StoredPlanRow.name, StoredPlanRow.created_at, StoredPlanRow.summary))
            .options(selectinload(StoredPlanRow.fitting_types))
            .order_by(StoredPlanRow.id)
        )
        return [
            StoredPlanSummary(r.id, r.name, r.created_at, dict(r.summary), tuple(f.name for f in r.fitting_types)) for r in rows
        ]


def plan_names(db: Database) -> list[tuple[int, str]]:
    """(id, name) of every stored plan, oldest first, without reading the documents (a large plan's is tens of MB)."""
    with db.reading() as session:
        return [
            (int(i), str(n)) for i, n in session.execute(select(StoredPlanRow.id, StoredPlanRow.name).order_by(StoredPlanRow.id))
        ]


def get_plan(db: Database, plan_id: int) -> StoredDocument:
    """The stored plan with that id; NotFoundError if none."""
    return _get(db, StoredPlanRow, plan_id, "stored plan")


def delete_plan(db: Database, plan_id: int) -> None:
    """Delete a stored plan."""
    _delete(db, StoredPlanRow, plan_id, "stored plan")


def layouts_using(db: Database, fitting_type: str) -> list[StoredDocument]:
    """Stored layouts that use the named fitting type (works the same on SQLite and PostgreSQL)."""
    with db.reading() as session:
        rows = session.scalars(
            select(StoredLayoutRow)
            .where(StoredLayoutRow.fitting_types.any(FittingTypeRow.name == fitting_type))
            .options(selectinload(StoredLayoutRow.fitting_types))
            .order_by(StoredLayoutRow.id)
        )
        return [_record(r) for r in rows]


def plans_using(db: Database, fitting_type: str) -> list[StoredDocument]:
    """Stored plans that use the named fitting type."""
    with db.reading() as session:
        rows = session.scalars(
            select(StoredPlanRow)
            .where(StoredPlanRow.fitting_types.any(FittingTypeRow.name == fitting_type))
            .options(selectinload(StoredPlanRow.fitting_types))
            .order_by(StoredPlanRow.id)
        )
        return [_record(r) for r in rows]

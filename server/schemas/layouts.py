"""Stored-layout bodies: what ``/api/layouts`` answers (the layout itself in its file form, ``sniffpath.layout/1``)."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel

from db.records import StoredDocument


class LayoutSummaryPublic(BaseModel):
    """A stored layout without its document: counts for lists."""

    id: int
    name: str
    created_at: datetime
    fitting_types: list[str]
    pipes: int
    fittings: int
    units: str


class LayoutPublic(LayoutSummaryPublic):
    """A stored layout with its document (as uploaded, validated; lengths in its ``units``)."""

    document: dict[str, Any]


def layout_summary(stored: StoredDocument) -> LayoutSummaryPublic:
    components = stored.document.get("components") or []
    fittings = sum(1 for c in components if isinstance(c, dict) and c.get("type") == "fitting")
    return LayoutSummaryPublic(
        id=stored.id,
        name=stored.name,
        created_at=stored.created_at,
        fitting_types=sorted(stored.fitting_types),
        pipes=len(components) - fittings,
        fittings=fittings,
        units=str(stored.document.get("units", "mm")),
    )


def layout_public(stored: StoredDocument) -> LayoutPublic:
    return LayoutPublic(**layout_summary(stored).model_dump(), document=stored.document)

"""Stored plans keep a summary beside the document, so the plan list does not read the documents.

A 5,000-fitting plan's document is over 100 MB; listing plans read them all. The
summary (what GET /api/plans shows) is filled in for the plans already stored.

Revision ID: r0004
Revises: r0003
Create Date: 2026-12-13
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "r0004"
down_revision: str | None = "r0003"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON_DOC = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")


def _summary(document: dict[str, Any]) -> dict[str, Any]:
    # A copy of db.documents.plan_summary_of as it was at r0004: a migration must not change when that does.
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


def upgrade() -> None:
    with op.batch_alter_table("stored_plans") as batch:
        batch.add_column(sa.Column("summary", JSON_DOC, nullable=True))
    plans = sa.table(
        "stored_plans", sa.column("id", sa.Integer()), sa.column("document", JSON_DOC), sa.column("summary", JSON_DOC)
    )
    conn = op.get_bind()
    # One document at a time: each may be large.
    for plan_id in conn.execute(sa.select(plans.c.id).order_by(plans.c.id)).scalars().all():
        document = conn.execute(sa.select(plans.c.document).where(plans.c.id == plan_id)).scalar_one()
        conn.execute(plans.update().where(plans.c.id == plan_id).values(summary=_summary(document)))
    with op.batch_alter_table("stored_plans") as batch:
        batch.alter_column("summary", existing_type=JSON_DOC, nullable=False)


def downgrade() -> None:
    with op.batch_alter_table("stored_plans") as batch:
        batch.drop_column("summary")

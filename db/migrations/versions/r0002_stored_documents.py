"""Stored layouts and plans, and the fitting types each uses (refuses deleting a used type).

Revision ID: r0002
Revises: r0001
Create Date: 2025-01-10
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "r0002"
down_revision: str | None = "r0001"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON_DOC = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")
TIMESTAMP = sa.DateTime(timezone=True)


def _document_table(table: str) -> None:
    op.create_table(
        table,
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("document", JSON_DOC, nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f(f"pk_{table}")),
    )


def _link_table(table: str, owner_column: str, owner_table: str) -> None:
    op.create_table(
        table,
        sa.Column(owner_column, sa.Integer(), nullable=False),
        sa.Column("fitting_type_id", sa.Integer(), nullable=False),
        sa.ForeignKeyConstraint(
            ["fitting_type_id"],
            ["fitting_types.id"],
            name=op.f(f"fk_{table}_fitting_type_id_fitting_types"),
            ondelete="RESTRICT",
        ),
        sa.ForeignKeyConstraint(
            [owner_column], [f"{owner_table}.id"], name=op.f(f"fk_{table}_{owner_column}_{owner_table}"), ondelete="CASCADE"
        ),
        sa.PrimaryKeyConstraint(owner_column, "fitting_type_id", name=op.f(f"pk_{table}")),
    )
    op.create_index(op.f(f"ix_{table}_fitting_type_id"), table, ["fitting_type_id"])


def upgrade() -> None:
    _document_table("stored_layouts")
    _document_table("stored_plans")
    _link_table("stored_layout_fitting_types", "layout_id", "stored_layouts")
    _link_table("stored_plan_fitting_types", "plan_id", "stored_plans")


def downgrade() -> None:
    for table in ("stored_plan_fitting_types", "stored_layout_fitting_types"):
        op.drop_index(op.f(f"ix_{table}_fitting_type_id"), table_name=table)
        op.drop_table(table)
    op.drop_table("stored_plans")
    op.drop_table("stored_layouts")

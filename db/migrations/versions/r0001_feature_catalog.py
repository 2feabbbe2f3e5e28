"""Feature catalogue: fitting-type registry, ports, bodies, sealing features, sensor profiles.

Revision ID: r0001
Revises:
Create Date: 2025-01-10
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "r0001"
down_revision: str | None = None
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

# Frozen copies of the types at this revision: migrations must not follow later model edits.
JSON_DOC = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")
TIMESTAMP = sa.DateTime(timezone=True)


def upgrade() -> None:
    op.create_table(
        "fitting_types",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("manufacturer", sa.String(200), nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("tube_od_m", sa.Float(), nullable=False),
        sa.Column("approximate", sa.Boolean(), nullable=False),
        sa.Column("notes", sa.Text(), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("updated_at", TIMESTAMP, nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_fitting_types")),
        sa.UniqueConstraint("name", name=op.f("uq_fitting_types_name")),
    )
    op.create_table(
        "fitting_ports",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("fitting_type_id", sa.Integer(), nullable=False),
        sa.Column("ordinal", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(100), nullable=False),
        sa.Column("position_m", JSON_DOC, nullable=False),
        sa.Column("direction", JSON_DOC, nullable=False),
        sa.ForeignKeyConstraint(
            ["fitting_type_id"],
            ["fitting_types.id"],
            name=op.f("fk_fitting_ports_fitting_type_id_fitting_types"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_fitting_ports")),
        sa.UniqueConstraint("fitting_type_id", "name", name=op.f("uq_fitting_ports_fitting_type_id")),
    )
    op.create_index(op.f("ix_fitting_ports_fitting_type_id"), "fitting_ports", ["fitting_type_id"])
    op.create_table(
        "fitting_bodies",
        sa.Column("fitting_type_id", sa.Integer(), nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("sections", JSON_DOC, nullable=True),
        sa.Column("mesh_format", sa.String(8), nullable=True),
        sa.Column("mesh_data", sa.LargeBinary(), nullable=True),
        sa.Column("mesh_sha256", sa.String(64), nullable=True),
        sa.Column("mesh_bounds_m", JSON_DOC, nullable=True),
        sa.ForeignKeyConstraint(
            ["fitting_type_id"],
            ["fitting_types.id"],
            name=op.f("fk_fitting_bodies_fitting_type_id_fitting_types"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("fitting_type_id", name=op.f("pk_fitting_bodies")),
    )
    op.create_table(
        "sealing_features",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("fitting_type_id", sa.Integer(), nullable=False),
        sa.Column("ordinal", sa.Integer(), nullable=False),
        sa.Column("feature_id", sa.String(100), nullable=False),
        sa.Column("kind", sa.String(32), nullable=False),
        sa.Column("params", JSON_DOC, nullable=False),
        sa.Column("leak_share", sa.Float(), nullable=False),
        sa.Column("label", sa.Text(), nullable=False),
        sa.ForeignKeyConstraint(
            ["fitting_type_id"],
            ["fitting_types.id"],
            name=op.f("fk_sealing_features_fitting_type_id_fitting_types"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_sealing_features")),
        sa.UniqueConstraint("fitting_type_id", "feature_id", name=op.f("uq_sealing_features_fitting_type_id")),
    )
    op.create_index(op.f("ix_sealing_features_fitting_type_id"), "sealing_features", ["fitting_type_id"])
    op.create_table(
        "sensor_profiles",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("t90_s", sa.Float(), nullable=False),
        sa.Column("delay_s", sa.Float(), nullable=False),
        sa.Column("aspirated_flow_sccm", sa.Float(), nullable=False),
        sa.Column("threshold_ppm", sa.Float(), nullable=False),
        sa.Column("output_unit", sa.String(32), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("created_at", TIMESTAMP, nullable=False),
        sa.Column("updated_at", TIMESTAMP, nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_sensor_profiles")),
        sa.UniqueConstraint("name", name=op.f("uq_sensor_profiles_name")),
    )


def downgrade() -> None:
    op.drop_table("sensor_profiles")
    op.drop_index(op.f("ix_sealing_features_fitting_type_id"), table_name="sealing_features")
    op.drop_table("sealing_features")
    op.drop_table("fitting_bodies")
    op.drop_index(op.f("ix_fitting_ports_fitting_type_id"), table_name="fitting_ports")
    op.drop_table("fitting_ports")
    op.drop_table("fitting_types")

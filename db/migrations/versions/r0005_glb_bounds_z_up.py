"""The cached bounds of GLB bodies in the +Z-up component frame.

A GLB is glTF, +Y up by its spec; the viewer, the collision bodies and the exports
turn it into SniffPath's +Z-up component frame, but the bounds cached at upload (and
the sealing-feature check against them) were taken in glTF's axes. This recomputes
them; downgrading restores the old axes. STL and OBJ bodies are untouched.

Revision ID: r0005
Revises: r0004
Create Date: 2026-12-13
"""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
import sqlalchemy as sa
import trimesh
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "r0005"
down_revision: str | None = "r0004"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

JSON_DOC = sa.JSON().with_variant(postgresql.JSONB(), "postgresql")
R_ZUP_FROM_GLTF = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""glTF +Y up to SniffPath +Z up (+90° about x), frozen here as it was at r0005."""


def _rebound(z_up: bool) -> None:
    bodies = sa.table(
        "fitting_bodies",
        sa.column("fitting_type_id", sa.Integer()),
        sa.column("mesh_format", sa.String(8)),
        sa.column("mesh_data", sa.LargeBinary()),
        sa.column("mesh_bounds_m", JSON_DOC),
    )
    conn = op.get_bind()
    glb = sa.select(bodies.c.fitting_type_id).where(bodies.c.mesh_format == "glb", bodies.c.mesh_data.is_not(None))
    for type_id in conn.execute(glb.order_by(bodies.c.fitting_type_id)).scalars().all():
        data = conn.execute(sa.select(bodies.c.mesh_data).where(bodies.c.fitting_type_id == type_id)).scalar_one()
        mesh = trimesh.load(io.BytesIO(data), file_type="glb", force="mesh")
        if not isinstance(mesh, trimesh.Trimesh):  # stored bodies were checked to hold triangles
            continue
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        if z_up:
            vertices = vertices @ R_ZUP_FROM_GLTF.T
        bounds = [vertices.min(axis=0).tolist(), vertices.max(axis=0).tolist()]
        conn.execute(bodies.update().where(bodies.c.fitting_type_id == type_id).values(mesh_bounds_m=bounds))


def upgrade() -> None:
    _rebound(z_up=True)


def downgrade() -> None:
    _rebound(z_up=False)

"""SQLAlchemy models of the feature database.

Registry and product data are kept apart (paper Sec. pipe:db, Table pipe:db_req):

- registry: ``fitting_types`` (name, manufacturer, kind, tube size) and
  ``fitting_ports`` (where tubes enter, component frame);
- product data: ``fitting_bodies`` (parametric sections or an uploaded mesh, one per
  type) and ``sealing_features`` (generic primitives: ``kind`` + JSON ``params``,
  validated through :func:`planner.catalog.primitive_from`, so a new primitive needs
  no schema change);
- ``sensor_profiles``;
- stored documents: ``stored_layouts`` and ``stored_plans`` with link tables naming
  the fitting types each uses; the link's foreign key refuses deleting a used type.

Every length is stored in metres (SI inside, see ``sniffpath.conventions``); vectors
are JSON lists of three floats. ``version`` columns carry optimistic concurrency:
each write of a fitting type (including its ports, body and features) or sensor
profile increments it, and a write that names an older version is refused.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import Boolean, Float, ForeignKey, Integer, LargeBinary, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column, relationship

from db.base import Base, JsonDocument, UtcDateTime, utc_now

NAME_LENGTH = 200


class FittingTypeRow(Base):
    """Registry entry of a fitting type; its product data hangs off it."""

    __tablename__ = "fitting_types"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH), unique=True)
    manufacturer: Mapped[str] = mapped_column(String(NAME_LENGTH), default="")
    kind: Mapped[str] = mapped_column(String(32))
    tube_od_m: Mapped[float] = mapped_column(Float)
    approximate: Mapped[bool] = mapped_column(Boolean, default=False)
    notes: Mapped[str] = mapped_column(Text, default="")
    version: Mapped[int] = mapped_column(Integer, default=1)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)

    ports: Mapped[list[PortRow]] = relationship(
        back_populates="fitting_type", cascade="all, delete-orphan", order_by="PortRow.ordinal", passive_deletes=True
    )
    body: Mapped[BodyRow | None] = relationship(back_populates="fitting_type", cascade="all, delete-orphan", passive_deletes=True)
    sealing_features: Mapped[list[SealingFeatureRow]] = relationship(
        back_populates="fitting_type", cascade="all, delete-orphan", order_by="SealingFeatureRow.ordinal", passive_deletes=True
    )


class PortRow(Base):
    """A tube port of a fitting type (registry data): position (m) and outward unit direction."""

    __tablename__ = "fitting_ports"
    __table_args__ = (UniqueConstraint("fitting_type_id", "name"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    fitting_type_id: Mapped[int] = mapped_column(ForeignKey("fitting_types.id", ondelete="CASCADE"), index=True)
    ordinal: Mapped[int] = mapped_column(Integer)
    name: Mapped[str] = mapped_column(String(100))
    position_m: Mapped[list[float]] = mapped_column(JsonDocument)
    direction: Mapped[list[float]] = mapped_column(JsonDocument)

    fitting_type: Mapped[FittingTypeRow] = relationship(back_populates="ports")


class BodyRow(Base):
    """Body geometry of a fitting type for display and collision (product data).

    ``kind`` is "parametric" (``sections``: cylinders and hex prisms, metres) or
    "mesh" (``mesh_data``: STL/OBJ/GLB bytes in the component frame, metres, checked
    to load and be watertight when stored; ``mesh_bounds_m`` caches its bounds).
    """

    __tablename__ = "fitting_bodies"

    fitting_type_id: Mapped[int] = mapped_column(ForeignKey("fitting_types.id", ondelete="CASCADE"), primary_key=True)
    kind: Mapped[str] = mapped_column(String(32))
    sections: Mapped[list[dict[str, Any]] | None] = mapped_column(JsonDocument, nullable=True)
    mesh_format: Mapped[str | None] = mapped_column(String(8), nullable=True)
    mesh_data: Mapped[bytes | None] = mapped_column(LargeBinary, nullable=True)
    mesh_sha256: Mapped[str | None] = mapped_column(String(64), nullable=True)
    mesh_bounds_m: Mapped[list[list[float]] | None] = mapped_column(JsonDocument, nullable=True)

    fitting_type: Mapped[FittingTypeRow] = relationship(back_populates="body")


class SealingFeatureRow(Base):
    """A sealing feature of a fitting type: a generic primitive ``kind`` + ``params`` (metres)."""

    __tablename__ = "sealing_features"
    __table_args__ = (UniqueConstraint("fitting_type_id", "feature_id"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    fitting_type_id: Mapped[int] = mapped_column(ForeignKey("fitting_types.id", ondelete="CASCADE"), index=True)
    ordinal: Mapped[int] = mapped_column(Integer)
    feature_id: Mapped[str] = mapped_column(String(100))
    kind: Mapped[str] = mapped_column(String(32))
    params: Mapped[dict[str, Any]] = mapped_column(JsonDocument)
    leak_share: Mapped[float] = mapped_column(Float, default=1.0)
    label: Mapped[str] = mapped_column(Text, default="")

    fitting_type: Mapped[FittingTypeRow] = relationship(back_populates="sealing_features")


class SensorProfileRow(Base):
    """A sniffer instrument (paper Table sensor_specs)."""

    __tablename__ = "sensor_profiles"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH), unique=True)
    t90_s: Mapped[float] = mapped_column(Float)
    delay_s: Mapped[float] = mapped_column(Float)
    aspirated_flow_sccm: Mapped[float] = mapped_column(Float)
    threshold_ppm: Mapped[float] = mapped_column(Float)
    output_unit: Mapped[str] = mapped_column(String(32), default="ppm")
    version: Mapped[int] = mapped_column(Integer, default=1)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    updated_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)


class StoredLayoutRow(Base):
    """An uploaded layout document (``sniffpath.layout/1`` as JSON)."""

    __tablename__ = "stored_layouts"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH))
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    document: Mapped[dict[str, Any]] = mapped_column(JsonDocument)

    fitting_types: Mapped[list[FittingTypeRow]] = relationship(
        secondary="stored_layout_fitting_types", order_by="FittingTypeRow.name"
    )


class StoredLayoutFittingType(Base):
    """Which fitting types a stored layout uses; RESTRICT keeps a used type from being deleted."""

    __tablename__ = "stored_layout_fitting_types"

    layout_id: Mapped[int] = mapped_column(ForeignKey("stored_layouts.id", ondelete="CASCADE"), primary_key=True)
    fitting_type_id: Mapped[int] = mapped_column(
        ForeignKey("fitting_types.id", ondelete="RESTRICT"), primary_key=True, index=True
    )


class StoredPlanRow(Base):
    """A stored plan document (``sniffpath.plan/1`` as JSON)."""

    __tablename__ = "stored_plans"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH))
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    document: Mapped[dict[str, Any]] = mapped_column(JsonDocument)
    summary: Mapped[dict[str, Any]] = mapped_column(JsonDocument)
    """What the plan list shows (:func:`db.documents.plan_summary_of`): the list reads it, not the document, which
    is over 100 MB for a large plant (r0004)."""

    fitting_types: Mapped[list[FittingTypeRow]] = relationship(
        secondary="stored_plan_fitting_types", order_by="FittingTypeRow.name"
    )


class StoredPlanFittingType(Base):
    """Which fitting types a stored plan uses; RESTRICT keeps a used type from being deleted."""

    __tablename__ = "stored_plan_fitting_types"

    plan_id: Mapped[int] = mapped_column(ForeignKey("stored_plans.id", ondelete="CASCADE"), primary_key=True)
    fitting_type_id: Mapped[int] = mapped_column(
        ForeignKey("fitting_types.id", ondelete="RESTRICT"), primary_key=True, index=True
    )


class ApiTokenRow(Base):
    """A stored API token: only the SHA-256 of the random secret is kept, never the secret itself.

    The token is 256 random bits (``secrets.token_urlsafe``), so a plain hash is
    enough: there is nothing to guess that a slow hash would protect. Revoking sets
    ``revoked_at`` (the row stays, so ``token list`` shows who had access).
    """

    __tablename__ = "api_tokens"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(NAME_LENGTH), default="")
    role: Mapped[str] = mapped_column(String(16))
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[datetime] = mapped_column(UtcDateTime, default=utc_now)
    revoked_at: Mapped[datetime | None] = mapped_column(UtcDateTime, nullable=True)
    expires_at: Mapped[datetime | None] = mapped_column(UtcDateTime, nullable=True)
    """From then on the token is refused (None: it lasts until revoked; r0006)."""

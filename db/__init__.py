"""The feature database: fitting types, sealing primitives, meshes, sensor profiles.

Holds the SQLAlchemy models, repositories, Alembic migrations, seed data and the
implementation of the planner's ``FeatureCatalog`` protocol.

May import: SQLAlchemy, Alembic and the core packages (``rules``, ``simulator``,
``planner``, ``sniffpath.conventions``). Never FastAPI or viser.
"""

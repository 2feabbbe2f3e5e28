"""Alembic environment: online migrations only, against the URL set in code (db.migrate)."""

from __future__ import annotations

from alembic import context
from sqlalchemy.pool import NullPool

from db.engine import create_db_engine, is_sqlite
from db.models import Base

config = context.config
url: str = config.attributes.get("sniffpath_url") or config.get_main_option("sqlalchemy.url") or ""


def run_migrations_online() -> None:
    """Run the migrations in one transaction (SQLite's DDL is transactional with our engine)."""
    engine = create_db_engine(url, enforce_foreign_keys=False, poolclass=NullPool)
    try:
        with engine.connect() as connection:
            context.configure(
                connection=connection,
                target_metadata=Base.metadata,
                render_as_batch=is_sqlite(url),
                compare_type=True,
            )
            with context.begin_transaction():
                context.run_migrations()
    finally:
        engine.dispose()


if context.is_offline_mode():
    raise SystemExit("offline (--sql) migrations are not supported; run `sniffpath db upgrade`")
run_migrations_online()

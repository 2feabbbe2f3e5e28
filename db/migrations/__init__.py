"""Alembic migration environment and revisions of the feature database."""

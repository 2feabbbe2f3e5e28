"""Alembic revisions, oldest first: r0001 feature catalogue, r0002 stored documents."""

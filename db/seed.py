"""Seed the feature database from ``sniffpath/data/seed_catalog.json`` (idempotent).

Seeding creates the seed entries that are missing, by name, and never overwrites:
a user's edits of a seeded fitting type survive ``sniffpath db seed`` and ``make run``.
"""

from __future__ import annotations

from db.engine import Database
from db.exchange import CatalogImport, merge_catalog
from planner.catalog_file import parse_catalog, seed_catalog_data


def seed(db: Database) -> CatalogImport:
    """Add the missing seed fitting types and sensor profiles in one transaction; report what was done."""
    fittings, sensors = parse_catalog(seed_catalog_data(), "seed_catalog.json")
    return merge_catalog(db, fittings, sensors, overwrite=False)

"""Where a command gets its fitting catalogue from: ``--catalog FILE``, ``--database-url URL`` or the seed."""

from __future__ import annotations

import argparse

from planner.catalog import FeatureCatalog


def add_catalog_options(p: argparse.ArgumentParser) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--catalog", help="catalogue file (sniffpath.catalog/1) with the fitting types and sensor profiles")
    g.add_argument(
        "--database-url", help="read fitting types and sensor profiles from this database (e.g. sqlite:///data/sniffpath.db)"
    )


def catalog_from_args(args: argparse.Namespace) -> FeatureCatalog:
    """The catalogue the options name; default: the built-in seed catalogue (no database needed)."""
    if getattr(args, "catalog", None):
        from planner.catalog_file import catalog_from_file

        return catalog_from_file(args.catalog)
    if getattr(args, "database_url", None):
        from db.catalog import DatabaseCatalog
        from db.engine import connect

        return DatabaseCatalog(connect(args.database_url).read_sessions)
    from planner.catalog_file import builtin_catalog

    return builtin_catalog()

"""``sniffpath run``: the main job that ``make run`` starts.

It runs the furthest the product goes on the embedded SQLite database and a demo
layout. Today: migrate and seed ``<data-dir>/sniffpath.db`` (an empty or missing
file is set up by itself; seeding never overwrites edits), write the demo layout
(the study's pipe-bend demonstrator) into the data folder, validate it against the
database's fitting catalogue and print its summary.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from sniffpath.cli.output import progress

if TYPE_CHECKING:
    from db.engine import Database


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="the main job: demo layout on the embedded database (what `make run` starts)",
        description="Prepare the data folder, load the demo layout and run the pipeline as far as it goes.",
    )
    p.add_argument("--data-dir", default="data", help="folder for the SQLite database and demo files (default: ./data)")
    p.set_defaults(func=run)


def prepare_database(data_dir: Path) -> Database:
    """Migrate and seed ``<data_dir>/sniffpath.db`` and open it."""
    from db.engine import connect, sqlite_url
    from db.migrate import upgrade
    from db.seed import seed

    url = sqlite_url(data_dir / "sniffpath.db")
    upgrade(url)
    db = connect(url)
    report = seed(db)
    progress(
        f"database: {data_dir / 'sniffpath.db'} "
        f"({len(report.fitting_types.created)} fitting types and {len(report.sensor_profiles.created)} sensor profiles seeded)"
    )
    return db


def run(args: argparse.Namespace) -> int:
    from db.catalog import DatabaseCatalog
    from planner.examples import paper_bend
    from planner.layout_io import load_layout
    from planner.model import check_fitting_types, resolve_layout, summary

    data_dir = Path(args.data_dir)
    data_dir.mkdir(parents=True, exist_ok=True)
    db = prepare_database(data_dir)
    demo = data_dir / "demo-layout.json"
    demo.write_text(json.dumps(paper_bend(), indent=1) + "\n", encoding="utf-8")
    progress(f"demo layout: {demo}")
    layout = resolve_layout(load_layout(demo))
    try:
        check_fitting_types(layout, DatabaseCatalog(db.read_sessions))
    finally:
        db.dispose()
    info = summary(layout)
    print(f"layout '{info['name']}' is valid: {info['pipes']} pipes, {info['fittings']} fittings")
    print(json.dumps(info, indent=2))
    return 0

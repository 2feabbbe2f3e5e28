"""``sniffpath run``: the main job that ``make run`` starts.

It runs the furthest the product goes on the embedded SQLite database and a demo
layout: migrate and seed ``<data-dir>/sniffpath.db`` (an empty or missing file is
set up by itself; seeding never overwrites edits), write the demo layout (the
study's pipe-bend demonstrator) into the data folder, validate it against the
database's fitting catalogue and print its summary, store it in the database with
a plan of it (once: a new user finds both in the web app), then serve the web app
and print its address (``--no-serve`` stops after the checks).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from sniffpath.cli.output import progress
from sniffpath.cli.serve import add_server_arguments

if TYPE_CHECKING:
    from db.engine import Database
    from planner.layout import LayoutFile


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="the main job: demo layout on the embedded database (what `make run` starts)",
        description="Prepare the data folder, load the demo layout and run the pipeline as far as it goes.",
    )
    p.add_argument("--data-dir", default="data", help="folder for the SQLite database and demo files (default: ./data)")
    p.add_argument("--no-serve", action="store_true", help="stop after preparing and checking (do not start the web app)")
    add_server_arguments(p)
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
    layout_file = load_layout(demo)
    layout = resolve_layout(layout_file)
    try:
        check_fitting_types(layout, DatabaseCatalog(db.read_sessions))
        store_demo(db, layout_file)
    finally:
        db.dispose()
    info = summary(layout)
    print(f"layout '{info['name']}' is valid: {info['pipes']} pipes, {info['fittings']} fittings")
    print(json.dumps(info, indent=2), flush=True)
    if args.no_serve:
        return 0
    from sniffpath.cli.serve import serve, settings_with_editor_token

    settings, token = settings_with_editor_token(database_url=db.url)
    return serve(settings, args.host, args.port, token)


def store_demo(db: Database, layout_file: LayoutFile) -> None:
    """Store the demo layout and a plan of it, unless a layout of that name is stored already."""
    from db import documents
    from planner.pipeline import plan_layout
    from planner.plan import plan_to_dict
    from web.catalog import catalog_of

    if any(s.name == layout_file.name for s in documents.list_layouts(db)):
        return
    stored = documents.create_layout(db, layout_file.name, layout_file.model_dump(mode="json", exclude_none=True))
    plan = plan_layout(layout_file, catalog_of(db))
    documents.create_plan(db, f"{layout_file.name} — {plan.sensor}, {plan.min_rate_mln_min:g} mln/min", plan_to_dict(plan))
    progress(f"demo layout and its plan stored in the database (layout {stored.id})")

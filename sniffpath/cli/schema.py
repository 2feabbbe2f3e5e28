"""``sniffpath schema NAME``: print a JSON Schema."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from sniffpath.cli.output import dumps, write_text


def _layout_schema() -> dict[str, Any]:
    from planner.layout_io import layout_json_schema

    return layout_json_schema()


def _catalog_schema() -> dict[str, Any]:
    from planner.catalog_file import CatalogFile

    return CatalogFile.model_json_schema()


def _plan_schema() -> dict[str, Any]:
    from planner.plan_schema import plan_json_schema

    return plan_json_schema()


SCHEMAS: dict[str, Callable[[], dict[str, Any]]] = {"layout": _layout_schema, "catalog": _catalog_schema, "plan": _plan_schema}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "schema", help="print the JSON Schema of a file format", description="Print the JSON Schema of a SniffPath file format."
    )
    p.add_argument("name", choices=sorted(SCHEMAS), help="which format")
    p.add_argument("-o", "--output", help="write to this file instead of stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    write_text(dumps(SCHEMAS[args.name]()), args.output)
    return 0

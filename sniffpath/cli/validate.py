"""``sniffpath validate LAYOUT``: check a layout file and print its summary."""

from __future__ import annotations

import argparse

from sniffpath.cli.output import dumps


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate",
        help="check a layout file and print its summary",
        description="Check a layout file (JSON or YAML) against the format and the fitting catalogue; print a summary.",
    )
    p.add_argument("layout", help="layout file (.json, .yaml or .yml)")
    p.add_argument(
        "--catalog",
        help="catalogue file (sniffpath.catalog/1) to check fitting types against; default: the built-in seed catalogue",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.catalog_file import builtin_catalog, catalog_from_file
    from planner.layout_io import load_layout
    from planner.model import check_fitting_types, fitting_type_counts, layout_bounds_m, resolve_layout, summary

    layout = resolve_layout(load_layout(args.layout))
    catalog = catalog_from_file(args.catalog) if args.catalog else builtin_catalog()
    check_fitting_types(layout, catalog)
    info = summary(layout)
    if args.json:
        print(dumps({"valid": True, **info}))
    else:
        lo, hi = layout_bounds_m(layout)
        print(f"{args.layout}: valid sniffpath.layout/1 '{info['name']}'")
        print(
            f"  {info['components']} components: {info['pipes']} pipes ({info['pipe_length_m']:.3f} m), {info['fittings']} fittings"
        )
        for name, n in fitting_type_counts(layout).items():
            print(f"    {n} x {name}")
        print(f"  bounds (m): {lo.round(4).tolist()} .. {hi.round(4).tolist()}")
        print(f"  strategy: {info['strategy']}, mounting surfaces: {info['mounting_surfaces']}")
    return 0

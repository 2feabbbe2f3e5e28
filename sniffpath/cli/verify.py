"""``sniffpath verify LAYOUT_OR_PLAN``: prove detection of the smallest leak at every sealing point."""

from __future__ import annotations

import argparse
from pathlib import Path

from sniffpath.cli import EXIT_FAILED_CHECK, EXIT_OK
from sniffpath.cli.catalog_args import catalog_from_args
from sniffpath.cli.output import dumps, progress


def register(sub: argparse._SubParsersAction) -> None:
    from sniffpath.cli.plan import add_plan_options

    p = sub.add_parser(
        "verify",
        help="simulate a plan against the worst-case leak ensemble",
        description=(
            "Simulate the planned trajectory against a leak at every sealing circle and pipe run, every geometry that "
            "applies there (gap; hole and slit), 8 outflow directions round it, at the minimum rate; report the worst "
            "SM_kons per feature and the straight-only scan an operator would make without SniffPath. Exits 0 when "
            "verified, 1 when not. A layout is planned first (with the plan options); a plan file is used as it is."
        ),
    )
    p.add_argument("input", metavar="LAYOUT_OR_PLAN", help="layout file, or a sniffpath.plan/1 JSON file")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.add_argument("--no-baseline", action="store_true", help="skip the straight-only baseline")
    p.add_argument("--repetitions", type=int, default=5, help="passes per leak for the scatter (default 5)")
    add_plan_options(p)
    p.set_defaults(func=run)


def _is_plan(path: str) -> bool:
    p = Path(path)
    if p.suffix.lower() != ".json" or not p.is_file():
        return False
    try:
        with p.open("rb") as fh:
            head = fh.read(4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    return '"sniffpath.plan/1"' in head


def run(args: argparse.Namespace) -> int:
    from planner.layout_io import load_layout
    from planner.pipeline import plan_layout
    from planner.verify import VerifyOptions, verify_plan
    from sniffpath.cli import CliError
    from sniffpath.cli.export import load_plan_file
    from sniffpath.cli.plan import plan_options_from

    if args.repetitions < 2:
        raise CliError(f"--repetitions must be at least 2 (the scatter needs them), got {args.repetitions}")
    catalog = catalog_from_args(args)
    if _is_plan(args.input):
        plan = load_plan_file(args.input)
    else:
        plan = plan_layout(load_layout(args.input), catalog, plan_options_from(args), progress)  # type: ignore[arg-type]
    options = VerifyOptions(required_margin=args.margin, repetitions=args.repetitions, baseline=not args.no_baseline)
    report = verify_plan(plan, catalog, options, progress)  # type: ignore[arg-type]
    data = report.to_dict()
    if args.json:
        print(dumps(data))
    else:
        _print_report(data)
    return EXIT_OK if report.verified else EXIT_FAILED_CHECK


def _print_report(data: dict[str, object]) -> None:
    features = data["features"]
    assert isinstance(features, list)
    base = data.get("baseline_straight")
    base_by = {}
    if isinstance(base, dict):
        base_by = {(f["component_id"], f["feature_id"]): f for f in base["features"]}
    req = data["required_sm_kons"]
    print(f"{'component':<24} {'feature':<12} {'SM_kons':>8} {'dir':>5} {'P(det)':>7}   {'straight-only':>13}")
    for f in features:
        b = base_by.get((f["component_id"], f["feature_id"]))
        mark = "" if f["worst_sm_kons"] >= req else "  FAIL"
        bm = "" if b is None else f"{b['worst_sm_kons']:>8.2f}{'' if b['worst_sm_kons'] >= req else ' FAIL'}"
        print(
            f"{f['component_id']:<24} {f['feature_id']:<12} {f['worst_sm_kons']:>8.2f} {f['worst_direction_deg']:>5.0f} {f['detection_probability']:>7.2f}{mark}   {bm}"
        )
    n_fail = sum(1 for f in features if f["worst_sm_kons"] < req)
    verdict = "VERIFIED" if data["verified"] else f"NOT VERIFIED ({n_fail} of {len(features)} features below SM_kons {req})"
    print(f"plan: {verdict} for {data['sensor']} at {data['min_rate_mln_min']} mln/min")
    if isinstance(base, dict):
        nb = sum(1 for f in base["features"] if f["worst_sm_kons"] < req)
        print(
            f"straight-only scan at the same speeds: {'verified' if base['verified'] else f'{nb} of {len(features)} features below SM_kons {req}'}"
        )

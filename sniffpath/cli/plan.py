"""``sniffpath plan LAYOUT``: plan one continuous, rule-conformant trajectory for a layout."""

from __future__ import annotations

import argparse

from sniffpath.cli import CliError
from sniffpath.cli.catalog_args import add_catalog_options, catalog_from_args
from sniffpath.cli.output import progress


def add_plan_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--sensor", default="XXS-H2", help="sensor profile name (default XXS-H2; see the catalogue for others)")
    p.add_argument(
        "--min-rate",
        type=float,
        default=20.0,
        metavar="MLN_MIN",
        help="smallest leak to detect, mln/min forming gas (default 20)",
    )
    p.add_argument("--strategy", choices=("nearest", "bottom_up", "manual"), help="visiting order (default: the layout's)")
    p.add_argument("--margin", type=float, default=1.0, help="SM_kons every sealing feature must reach (default 1)")
    p.add_argument(
        "--standoff-mm",
        type=float,
        default=2.0,
        help="tip to surface gap of plunging paths and loops in the near-surface zone, mm (default 2)",
    )
    p.add_argument(
        "--straight-standoff-mm", type=float, default=5.0, help="tip to surface gap of straight passes, mm (default 5)"
    )
    p.add_argument(
        "--probe-length-mm", type=float, default=120.0, help="probe rod length checked for collision, mm (default 120)"
    )
    p.add_argument("--force", action="store_true", help="accept every mode override that breaks the rules (recorded as warnings)")
    p.add_argument(
        "--no-repair",
        action="store_true",
        help="keep the planned speeds: do not verify the plan and slow down (or dwell at) what misses --margin",
    )
    p.add_argument("--repair-rounds", type=int, default=4, help="at most this many verify-and-repair rounds (default 4)")
    p.add_argument(
        "--speed-floor-mm-s",
        type=float,
        default=5.0,
        help="slowest inspection speed, mm/s (default 5): below it a segment holds a dwell instead",
    )
    add_catalog_options(p)


def plan_options_from(args: argparse.Namespace) -> object:
    from planner.collision import ProbeBody
    from planner.generation import GenerationOptions
    from planner.pipeline import PlanOptions

    for name in ("standoff_mm", "straight_standoff_mm"):
        if not getattr(args, name) > 0:
            raise CliError(f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name)}")
    if not args.probe_length_mm > 0:
        raise CliError(f"--probe-length-mm must be > 0, got {args.probe_length_mm}")
    if not args.speed_floor_mm_s > 0:
        raise CliError(f"--speed-floor-mm-s must be > 0, got {args.speed_floor_mm_s}")
    if args.repair_rounds < 1:
        raise CliError(f"--repair-rounds must be at least 1, got {args.repair_rounds}")
    return PlanOptions(
        sensor=args.sensor,
        min_rate_mln_min=args.min_rate,
        strategy=args.strategy,
        required_margin=args.margin,
        speed_floor_m_s=args.speed_floor_mm_s / 1000.0,
        repair=not args.no_repair,
        repair_rounds=args.repair_rounds,
        generation=GenerationOptions(
            standoff_m=args.standoff_mm / 1000.0,
            straight_standoff_m=args.straight_standoff_mm / 1000.0,
            probe=ProbeBody(length_m=args.probe_length_mm / 1000.0),
            force=args.force,
        ),
    )


def register(sub: argparse._SubParsersAction) -> None:
    from sniffpath.cli.export import add_export_options

    p = sub.add_parser(
        "plan",
        help="plan the inspection trajectory of a layout",
        description=(
            "Plan one continuous inspection trajectory: order the components, generate the rule-conformant path of "
            "each (straight, plunging, loops), drop unreachable poses, link with collision-checked transits and give "
            "every segment its admissible speed. Then verify the plan against the worst-case leak ensemble and repair "
            "what misses --margin: slow those segments down (not below the floor), else hold a dwell at the pose nearest "
            "the site; every repair is a warning in the plan (--no-repair keeps the planned speeds). "
            "Writes sniffpath.plan/1 JSON (or another --format)."
        ),
    )
    p.add_argument("layout", help="layout file (.json, .yaml or .yml)")
    p.add_argument("-o", "--output", help="file to write; default: stdout")
    p.add_argument(
        "--format", "-f", default="json", help="output format: json (default), csv, ros-posearray, ros-path, urscript, glb"
    )
    add_plan_options(p)
    add_export_options(p, with_format=False, with_catalog=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.exports import FORMATS, export_plan
    from planner.layout_io import load_layout
    from planner.pipeline import plan_layout
    from sniffpath.cli.export import export_kwargs, write_export

    if args.format not in FORMATS:
        raise CliError(f"--format must be one of {', '.join(FORMATS)}, got {args.format!r}")
    layout = load_layout(args.layout)
    catalog = catalog_from_args(args)
    plan = plan_layout(layout, catalog, plan_options_from(args), progress)  # type: ignore[arg-type]
    totals = plan.totals()
    progress(
        f"plan: {plan.n_poses} poses in {len(plan.segments)} segments; inspection {totals['inspection_length_m']:.2f} m, "
        f"transit {totals['transit_length_m']:.2f} m, {totals['duration_s'] / 60:.1f} min"
    )
    for w in plan.warnings[:20]:
        progress(f"warning: {w}")
    if len(plan.warnings) > 20:
        progress(f"... and {len(plan.warnings) - 20} more warnings (see the plan's 'warnings')")
    kwargs = export_kwargs(args)
    kwargs["catalog"] = catalog if args.format == "glb" else None
    write_export(export_plan(plan, args.format, **kwargs), args.output, args.sidecar)  # type: ignore[arg-type]
    return 0

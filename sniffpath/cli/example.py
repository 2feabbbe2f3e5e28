"""``sniffpath example NAME``: write an example layout (JSON, or YAML for .yaml/.yml)."""

from __future__ import annotations

import argparse
import json

import yaml

from sniffpath.cli import CliError
from sniffpath.cli.output import progress, write_text

NAMES = ("paper-union", "paper-bend", "electrolyzer")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "example",
        help="write an example layout",
        description=(
            "Write an example layout: 'paper-union' and 'paper-bend' are the study's two validation "
            "cases; 'electrolyzer' generates a modular-electrolyzer-like plant (deterministic for a seed)."
        ),
    )
    p.add_argument("name", choices=NAMES, help="which example")
    p.add_argument("-o", "--output", help="file to write (.json, .yaml or .yml); default: JSON to stdout")
    p.add_argument("--fittings", type=int, default=100, help="electrolyzer: number of fittings (default 100)")
    p.add_argument("--seed", type=int, default=0, help="electrolyzer: random seed (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.examples import EXAMPLES, electrolyzer

    if args.name == "electrolyzer":
        if args.fittings < 1:
            raise CliError(f"--fittings must be at least 1, got {args.fittings}")
        if args.fittings > 200_000:
            raise CliError(f"--fittings must be at most 200000, got {args.fittings}")
        data = electrolyzer(args.fittings, args.seed)
        progress(f"generated {len(data['components'])} components ({args.fittings} fittings, seed {args.seed})")
    else:
        data = EXAMPLES[args.name]()
    out = args.output
    if out and out.lower().endswith((".yaml", ".yml")):
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120)
    else:
        text = json.dumps(data, indent=1)
    write_text(text, out)
    return 0

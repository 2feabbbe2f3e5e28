"""``sniffpath settings``: the table of settings (environment variables), or a check of the current environment.

``--markdown`` prints ``docs/settings.md`` (generated from :class:`sniffpath.settings.Settings`);
``--check`` builds the settings from the environment and exits 2 naming the bad
variable (``docker/start.sh`` runs it first, so a container with a placeholder
secret stops before it serves anything).
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "settings",
        help="list the settings (environment variables), or check the current ones",
        description="Print every SNIFFPATH_* setting with its default and meaning, or validate the environment.",
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument("--markdown", action="store_true", help="print docs/settings.md (the default output)")
    group.add_argument("--check", action="store_true", help="validate the settings of the current environment")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from sniffpath.cli import CliError
    from sniffpath.cli.output import progress
    from sniffpath.settings import env_name, get_settings, settings_markdown

    if not args.check:
        print(settings_markdown(), end="")
        return 0
    try:
        settings = get_settings()
    except ValidationError as exc:
        problems = []
        for err in exc.errors(include_url=False):
            where = ".".join(str(p) for p in err.get("loc", ()))
            problems.append(f"{env_name(where) if where else 'settings'}: {err['msg']}")
        raise CliError("; ".join(problems)) from None
    progress(f"settings are valid ({settings.environment})")
    return 0

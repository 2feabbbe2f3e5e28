"""The ``sniffpath`` command line.

One module per command group; each exposes ``register(subparsers)`` and sets
``func`` on its parser to a function ``(args) -> int``. Exit codes: 0 success,
1 a failed check (e.g. a plan that does not verify), 2 bad input; messages go to
stderr, results to stdout.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from planner.errors import InputError

EXIT_OK = 0
EXIT_FAILED_CHECK = 1
EXIT_BAD_INPUT = 2

# Command modules under sniffpath.cli, in the order --help lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "run",
    "example",
    "schema",
    "validate",
    "plan",
    "verify",
    "db",
    "export",
    "simulate",
    "fv",
    "settings",
    "token",
    "serve",
)


class CliError(Exception):
    """A user-facing failure: printed without a traceback, exits with ``code``."""

    def __init__(self, message: str, code: int = EXIT_BAD_INPUT) -> None:
        super().__init__(message)
        self.code = code


def build_parser() -> argparse.ArgumentParser:
    from sniffpath import __version__

    parser = argparse.ArgumentParser(
        prog="sniffpath",
        description="Plan, verify and guide tracer-gas sniffer inspection trajectories for hydrogen piping.",
    )
    parser.add_argument("--version", action="version", version=f"sniffpath {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(f"sniffpath.cli.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
        return code
    except InputError as exc:
        print(f"error: {exc.render()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CliError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())

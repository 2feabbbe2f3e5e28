"""Small helpers for command output: JSON to stdout or a file, progress to stderr."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def write_text(text: str, out: str | None) -> None:
    """Write to the file ``out`` (created or replaced), or to stdout when ``out`` is None or "-"."""
    if out is None or out == "-":
        sys.stdout.write(text)
        if not text.endswith("\n"):
            sys.stdout.write("\n")
        return
    path = Path(out)
    if path.parent and not path.parent.exists():
        from sniffpath.cli import CliError

        raise CliError(f"{out}: folder {path.parent} does not exist")
    path.write_text(text if text.endswith("\n") else text + "\n", encoding="utf-8")
    progress(f"wrote {out}")


def dumps(data: Any) -> str:
    return json.dumps(data, indent=2, ensure_ascii=False)


def progress(message: str) -> None:
    """A progress or status line for the person at the terminal (stderr, so stdout stays clean)."""
    print(message, file=sys.stderr, flush=True)

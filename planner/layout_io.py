"""Read layout files (JSON or YAML) into :class:`planner.layout.LayoutFile`, with clear errors.

Every failure is an :class:`planner.errors.InputError`: malformed text with its line
and column, a file over the size limit, and each schema problem with its field path.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from planner.errors import InputError, Problem, problems_from_validation_error
from planner.layout import DuplicateIdError, LayoutFile

MAX_LAYOUT_BYTES = 64 * 1024 * 1024
"""Default size limit of a layout file; the generated 20,000-fitting plant is about 10 MB."""

_UNION_TAGS = frozenset({"pipe", "fitting"})


def parse_text(text: str, kind: str, source: str | None = None) -> Any:
    """Parse JSON (``kind="json"``) or YAML text into Python data; errors carry line and column."""
    if kind == "json":
        try:
            return json.loads(text, object_pairs_hook=_no_duplicate_keys, parse_constant=_keep_constant)
        except json.JSONDecodeError as exc:
            raise InputError(
                [Problem("", f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}")], source
            ) from None
        except _DuplicateKeyError as exc:
            raise InputError([Problem("", f"malformed JSON: duplicate key {exc.key!r}")], source) from None
    try:
        return yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        reason = exc.problem or exc.context or "syntax error"
        raise InputError([Problem("", f"malformed YAML{where}: {reason}")], source) from None
    except yaml.YAMLError as exc:
        raise InputError([Problem("", f"malformed YAML: {exc}")], source) from None


class _DuplicateKeyError(ValueError):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _DuplicateKeyError(k)
        out[k] = v
    return out


def _keep_constant(name: str) -> float:
    # NaN and Infinity are not JSON; Python accepts them. Keep them as floats so the
    # schema can refuse them with the field path instead of a bare parse error.
    return float(name)


def detect_kind(data: bytes, filename: str | None) -> str:
    """ "json" or "yaml", from the file name's extension, else from the first character."""
    if filename:
        suffix = Path(filename).suffix.lower()
        if suffix == ".json":
            return "json"
        if suffix in (".yaml", ".yml"):
            return "yaml"
    head = data.lstrip()[:1]
    return "json" if head in (b"{", b"[") else "yaml"


def decode(data: bytes, source: str | None, max_bytes: int) -> str:
    if len(data) > max_bytes:
        raise InputError([Problem("", f"file is {len(data):,} bytes, over the limit of {max_bytes:,} bytes")], source)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError([Problem("", f"not UTF-8 text (byte {exc.start}: {exc.reason})")], source) from None


def layout_from_data(data: Any, source: str | None = None) -> LayoutFile:
    """Validate already-parsed data as a layout."""
    if not isinstance(data, dict):
        got = "nothing" if data is None else type(data).__name__
        raise InputError([Problem("", f"a layout must be an object (mapping) at the top level, got {got}")], source)
    try:
        return LayoutFile.model_validate(data)
    except ValidationError as exc:
        problems = []
        for err in exc.errors(include_url=False):
            cause = (err.get("ctx") or {}).get("error")
            if isinstance(cause, DuplicateIdError):
                problems.append(Problem(f"components[{cause.index}].id", str(cause)))
        if not problems:
            problems = problems_from_validation_error(exc, union_tags=_UNION_TAGS)
        raise InputError(problems, source) from None


def load_layout_bytes(data: bytes, filename: str | None = None, max_bytes: int = MAX_LAYOUT_BYTES) -> LayoutFile:
    """Parse and validate layout bytes (an upload or a file's content)."""
    text = decode(data, filename, max_bytes)
    return layout_from_data(parse_text(text, detect_kind(data, filename), filename), filename)


def load_layout(path: str | Path, max_bytes: int = MAX_LAYOUT_BYTES) -> LayoutFile:
    """Read and validate a layout file."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except FileNotFoundError:
        raise InputError([Problem("", "no such file")], str(p)) from None
    except OSError as exc:
        raise InputError([Problem("", f"cannot read: {exc.strerror}")], str(p)) from None
    if size > max_bytes:
        raise InputError([Problem("", f"file is {size:,} bytes, over the limit of {max_bytes:,} bytes")], str(p))
    if p.is_dir():
        raise InputError([Problem("", "is a directory, not a layout file")], str(p))
    return load_layout_bytes(p.read_bytes(), str(p), max_bytes)


def layout_json_schema() -> dict[str, Any]:
    """The JSON Schema of ``sniffpath.layout/1``."""
    return LayoutFile.model_json_schema()

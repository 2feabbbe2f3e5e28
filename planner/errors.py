"""Input errors that name the field path and the reason, for files, uploads and API bodies.

Every rejection of user input in SniffPath is an :class:`InputError` holding one or
more :class:`Problem` s such as ``components[3].axis: needs at least 2 points, got 1``.
The CLI prints them and exits 2; the REST API returns them as a 422 body.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError


@dataclass(frozen=True)
class Problem:
    path: str
    message: str

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message


class InputError(ValueError):
    """Bad user input; ``problems`` says what and where. ``source`` names the file, if any."""

    def __init__(self, problems: Sequence[Problem], source: str | None = None) -> None:
        self.problems = list(problems)
        self.source = source
        super().__init__(self.render())

    def render(self) -> str:
        head = f"{self.source}: " if self.source else ""
        if len(self.problems) == 1:
            return head + str(self.problems[0])
        lines = [f"{head}{len(self.problems)} problems:"] + [f"  {p}" for p in self.problems]
        return "\n".join(lines)

    def as_dicts(self) -> list[dict[str, str]]:
        return [{"path": p.path, "message": p.message} for p in self.problems]


def format_loc(loc: Iterable[int | str], union_tags: frozenset[str] = frozenset()) -> str:
    """``('components', 3, 'pipe', 'axis')`` -> ``components[3].axis``; drops discriminated-union tags."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in union_tags:
            continue
        elif part == "":
            # An empty key would vanish from a dotted path.
            out += '[""]'
        else:
            out += f".{part}" if out else str(part)
    return out


def _describe_input(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return repr(value if len(value) <= 40 else value[:37] + "...")
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return repr(value)


def message_for(error: Any) -> str:
    """A user-facing message for one pydantic error dict."""
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "missing":
        return "field required"
    if kind == "extra_forbidden":
        return "unknown field"
    if kind == "finite_number":
        return f"must be a finite number, got {_describe_input(value)}"
    if kind in ("too_short", "too_long"):
        n = ctx.get("actual_length")
        if kind == "too_short":
            what = "points" if isinstance(value, list) and value and isinstance(value[0], list) else "items"
            return f"needs at least {ctx.get('min_length')} {what}, got {n}"
        return f"takes at most {ctx.get('max_length')} items, got {n}"
    if kind == "literal_error":
        return f"must be {ctx.get('expected')}, got {_describe_input(value)}"
    if kind == "union_tag_invalid":
        return f"must be {ctx.get('expected_tags')}, got {_describe_input(ctx.get('tag'))}"
    if kind == "union_tag_not_found":
        return f"field required (one of the discriminator {ctx.get('discriminator')})"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}[kind]
        bound = next(iter(v for k, v in ctx.items() if k in ("gt", "ge", "lt", "le")), "?")
        shown = f"{bound:g}" if isinstance(bound, float) else str(bound)
        return f"must be {op} {shown}, got {_describe_input(value)}"
    if kind in ("float_parsing", "float_type", "int_parsing", "int_type", "int_from_float"):
        want = "a whole number" if kind.startswith("int") else "a number"
        return f"must be {want}, got {_describe_input(value)}"
    if kind in ("list_type", "dict_type", "model_type", "model_attributes_type"):
        want = "a list" if kind == "list_type" else "an object"
        return f"must be {want}, got {_describe_input(value)}"
    if kind in ("string_type",):
        return f"must be a string, got {_describe_input(value)}"
    if kind == "bool_parsing" or kind == "bool_type":
        return f"must be true or false, got {_describe_input(value)}"
    if kind == "value_error":
        exc = ctx.get("error")
        return str(exc) if exc is not None else str(error.get("msg", "invalid value"))
    return str(error.get("msg", kind))


def problems_from_validation_error(
    exc: ValidationError, prefix: str = "", union_tags: frozenset[str] = frozenset()
) -> list[Problem]:
    """Turn a pydantic ValidationError into :class:`Problem` s with readable paths and messages."""
    problems: list[Problem] = []
    seen: set[tuple[str, str]] = set()
    for err in exc.errors(include_url=False):
        path = format_loc(err["loc"], union_tags)
        if prefix:
            path = f"{prefix}.{path}" if path else prefix
        msg = message_for(err)
        if (path, msg) not in seen:
            seen.add((path, msg))
            problems.append(Problem(path, msg))
    return problems

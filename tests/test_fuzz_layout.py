"""Hypothesis on the layout parser: arbitrary and mutated input raises nothing but InputError, naming a path.

``layout_from_data`` (parsed data) and ``load_layout_bytes`` (bytes as uploaded)
must refuse bad input with :class:`planner.errors.InputError` only, never a
TypeError, KeyError, RecursionError or a pydantic error leaking through; and every
problem must say where: a field path for a problem inside a mapping (its first
segment a key of the document, or a required one that is missing), the empty path
only for the document as a whole (not a mapping, not UTF-8, malformed, too large).
"""

from __future__ import annotations

import copy
import json
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.errors import InputError
from planner.layout_io import layout_from_data, load_layout_bytes
from tests.conftest import EXAMPLES

VALID: dict[str, Any] = json.loads((EXAMPLES / "paper-bend.json").read_text(encoding="utf-8"))
TOP_LEVEL_KEYS = frozenset({"format", "name", "units", "strategy", "start", "mounting_surfaces", "components"})
FUZZ = settings(max_examples=300, deadline=None, derandomize=True, database=None, suppress_health_check=[HealthCheck.too_slow])

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.sampled_from(["pipe", "fitting", "mm", "m", "HyLok CUA-4-STEL", "sniffpath.layout/1", "nearest", ""]),
)
KEYS = st.text(min_size=1, max_size=12)
"""Mapping keys; the empty key has its own test below (test_an_empty_key_is_named)."""
json_like = st.recursive(
    scalars,
    lambda children: st.one_of(st.lists(children, max_size=5), st.dictionaries(KEYS, children, max_size=5)),
    max_leaves=30,
)


def _check(exc: InputError, data: Any) -> None:
    assert exc.problems, "an InputError must hold at least one problem"
    for problem in exc.problems:
        assert isinstance(problem.path, str) and problem.message, problem
        if isinstance(data, dict):
            assert problem.path, f"a problem inside a mapping must name its path: {problem}"
            keys = {str(k) for k in data} | TOP_LEVEL_KEYS
            assert any(problem.path == k or problem.path.startswith((k + ".", k + "[")) for k in keys), (
                f"path {problem.path!r} names nothing in the document"
            )


def _parse(data: Any) -> None:
    try:
        layout_from_data(data, "fuzz")
    except InputError as exc:
        _check(exc, data)


@FUZZ
@given(json_like)
def test_arbitrary_data_raises_only_input_errors(data: Any) -> None:
    _parse(data)


@FUZZ
@given(st.dictionaries(st.sampled_from([*sorted(TOP_LEVEL_KEYS), "extra"]), json_like, max_size=8))
def test_arbitrary_documents_raise_only_input_errors(data: dict[str, Any]) -> None:
    _parse(data)


def _nodes(value: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Paths of every container node and leaf of ``value``."""
    out = [path]
    if isinstance(value, dict):
        for k, v in value.items():
            out += _nodes(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out += _nodes(v, (*path, i))
    return out


def _mutate(doc: dict[str, Any], data: st.DataObject) -> dict[str, Any]:
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 4), label="mutations")):
        paths = _nodes(doc)[1:]
        if not paths:
            break
        path = data.draw(st.sampled_from(paths), label="where")
        parent: Any = doc
        for part in path[:-1]:
            parent = parent[part]
        key = path[-1]
        action = data.draw(st.sampled_from(["replace", "delete", "duplicate", "add_key", "scale"]), label="how")
        if action == "replace":
            parent[key] = data.draw(json_like, label="value")
        elif action == "delete":
            del parent[key]
        elif action == "duplicate" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(parent[key]))
        elif action == "add_key" and isinstance(parent, dict):
            parent[data.draw(KEYS, label="key")] = data.draw(json_like, label="value")
        elif action == "scale" and isinstance(parent[key], int | float) and not isinstance(parent[key], bool):
            parent[key] = parent[key] * data.draw(st.sampled_from([0, -1, 1e-9, 1e12, float("nan")]), label="factor")
    return doc


@FUZZ
@given(st.data())
def test_mutated_valid_layouts_raise_only_input_errors(data: st.DataObject) -> None:
    _parse(_mutate(VALID, data))


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    st.one_of(st.binary(max_size=200), st.text(max_size=200).map(str.encode)),
    st.sampled_from([None, "x.json", "x.yaml", "x.txt"]),
)
def test_arbitrary_bytes_raise_only_input_errors(raw: bytes, filename: str | None) -> None:
    try:
        load_layout_bytes(raw, filename)
    except InputError as exc:
        assert exc.problems and all(isinstance(p.path, str) and p.message for p in exc.problems)


@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(st.data(), st.sampled_from(["json", "yaml"]))
def test_mutated_files_raise_only_input_errors(data: st.DataObject, kind: str) -> None:
    import yaml

    doc = _mutate(VALID, data)
    try:
        text = json.dumps(doc) if kind == "json" else yaml.safe_dump(doc)
    except (ValueError, yaml.YAMLError):
        return
    cut = data.draw(st.integers(0, len(text)), label="truncate at")
    raw = (text if data.draw(st.booleans(), label="whole") else text[:cut]).encode()
    try:
        load_layout_bytes(raw, f"fuzz.{kind}")
    except InputError as exc:
        assert exc.problems and all(isinstance(p.path, str) and p.message for p in exc.problems)


def test_an_empty_key_is_named() -> None:
    doc = {**copy.deepcopy(VALID), "": 1}
    with pytest.raises(InputError) as info:
        layout_from_data(doc)
    _check(info.value, doc)
    assert str(info.value) == '[""]: unknown field'


def test_the_valid_layout_parses() -> None:
    assert layout_from_data(copy.deepcopy(VALID)).name

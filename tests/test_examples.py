"""Example layouts: the paper's validation cases and the generated electrolyzer."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.catalog_file import builtin_catalog
from planner.examples import electrolyzer, paper_bend, paper_union
from planner.layout_io import layout_from_data, load_layout
from planner.model import FittingSpec, Layout, PipeSpec, check_fitting_types, resolve_layout
from sniffpath.conventions import transform_points

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_example_files_match_the_generators() -> None:
    assert yaml.safe_load((EXAMPLES / "paper-union.yaml").read_text()) == paper_union()
    assert yaml.safe_load((EXAMPLES / "paper-bend.yaml").read_text()) == paper_bend()
    assert json.loads((EXAMPLES / "paper-bend.json").read_text()) == paper_bend()
    for p in EXAMPLES.glob("*.*"):
        if p.suffix in (".json", ".yaml"):
            check_fitting_types(resolve_layout(load_layout(p)), builtin_catalog())


def test_bend_demonstrator_has_the_papers_structure() -> None:
    layout = resolve_layout(layout_from_data(paper_bend()))
    assert len(layout.pipes) == 3 and len(layout.fittings) == 2
    bend = layout.component("pipe_bend")
    assert isinstance(bend, PipeSpec)
    d = np.diff(bend.axis_world_m, axis=0)
    # horizontal, vertical, horizontal
    assert d[0][2] == 0 and d[1][0] == 0 and d[1][2] > 0 and d[2][2] == 0
    modes = {f.id: f.attributes.mode for f in layout.fittings}
    assert modes == {"union_low": "plunging", "union_high": "straight"}


def _port_positions(layout: Layout) -> list[tuple[str, np.ndarray]]:
    catalog = builtin_catalog()
    out = []
    for f in layout.fittings:
        ft = catalog.fitting_type(f.fitting_type)
        assert ft is not None
        for port in ft.ports:
            out.append((f.id, transform_points(f.T_world_component, np.asarray(port.position_m))))
    return out


def _check_connected(layout: Layout) -> None:
    ports = _port_positions(layout)
    port_xyz = np.array([p for _, p in ports])
    ends = np.array([e for p in layout.pipes for e in (p.axis_world_m[0], p.axis_world_m[-1])])
    # Every fitting port meets exactly one pipe end.
    d = np.linalg.norm(port_xyz[:, None, :] - ends[None, :, :], axis=2)
    assert np.all((d < 1e-9).sum(axis=1) == 1), "a fitting port is not met by exactly one pipe end"
    # Every pipe end meets a port or stands free (an open stub), never half-way.
    nearest = d.min(axis=0)
    assert np.all((nearest < 1e-9) | (nearest > 0.01))


@pytest.mark.parametrize("n", [1, 3, 4, 5, 17, 250])
def test_generator_gives_exactly_n_fittings_all_connected(n: int) -> None:
    layout = resolve_layout(layout_from_data(electrolyzer(n, seed=1)))
    assert len(layout.fittings) == n
    check_fitting_types(layout, builtin_catalog())
    _check_connected(layout)


def test_generator_is_deterministic_for_a_seed() -> None:
    assert electrolyzer(300, seed=7) == electrolyzer(300, seed=7)
    assert electrolyzer(300, seed=7) != electrolyzer(300, seed=8)


def test_generator_has_vertical_and_horizontal_lines_with_all_three_types() -> None:
    layout = resolve_layout(layout_from_data(electrolyzer(500, seed=2)))
    types = {f.fitting_type for f in layout.fittings}
    assert types == {"HyLok CUA-4-STEL", "HyLok CUL-4-STEL", "HyLok CUT-4-STEL"}
    vertical = [f for f in layout.fittings if isinstance(f, FittingSpec) and abs(f.axis_world[2]) > 0.99]
    horizontal = [f for f in layout.fittings if abs(f.axis_world[2]) < 0.01]
    assert vertical and horizontal
    ids = [c.id for c in layout.components]
    assert len(ids) == len(set(ids))


@settings(max_examples=15, deadline=None)
@given(st.integers(1, 120), st.integers(0, 2**16))
def test_generated_layouts_are_always_valid(n: int, seed: int) -> None:
    layout = resolve_layout(layout_from_data(electrolyzer(n, seed)))
    assert len(layout.fittings) == n
    _check_connected(layout)


def test_generator_refuses_zero() -> None:
    with pytest.raises(ValueError, match="fittings must be >= 1, got 0"):
        electrolyzer(0)

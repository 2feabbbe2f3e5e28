"""The layout format: what it accepts, and the message for every kind of bad input."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.catalog_file import builtin_catalog
from planner.errors import InputError
from planner.examples import paper_bend, paper_union
from planner.layout_io import layout_from_data, load_layout, load_layout_bytes
from planner.model import FittingSpec, PipeSpec, check_fitting_types, resolve_layout


def problems(data: Any) -> list[str]:
    with pytest.raises(InputError) as info:
        layout_from_data(data)
    return [str(p) for p in info.value.problems]


def one_problem(data: Any) -> str:
    found = problems(data)
    assert len(found) == 1, found
    return found[0]


@pytest.fixture
def union() -> dict[str, Any]:
    return copy.deepcopy(paper_union())


def test_examples_are_valid_and_resolve_to_si() -> None:
    layout = resolve_layout(layout_from_data(paper_bend()))
    assert [type(c) for c in layout.components] == [PipeSpec, FittingSpec, PipeSpec, FittingSpec, PipeSpec]
    bend = layout.component("pipe_bend")
    assert isinstance(bend, PipeSpec)
    np.testing.assert_allclose(bend.axis_world_m[1], [0.2, 0.0, 0.1])
    assert bend.outer_diameter_m == pytest.approx(0.00635)
    assert bend.bend_radius_m == pytest.approx(0.03)
    f = layout.component("union_high")
    assert isinstance(f, FittingSpec)
    np.testing.assert_allclose(f.position_world_m, [0.4226, 0.0, 0.4])
    np.testing.assert_allclose(f.axis_world, [1.0, 0.0, 0.0])


def test_metres_are_not_scaled(union: dict[str, Any]) -> None:
    union["units"] = "m"
    union["components"][0]["outer_diameter"] = 0.00635
    union["components"][0]["axis"] = [[-0.2, 0, 0.05], [-0.0226, 0, 0.05]]
    layout = resolve_layout(layout_from_data(union))
    pipe = layout.components[0]
    assert isinstance(pipe, PipeSpec)
    assert pipe.outer_diameter_m == pytest.approx(0.00635)


def test_quaternion_pose_equals_axis_pose(union: dict[str, Any]) -> None:
    a = resolve_layout(layout_from_data(union)).component("union")
    union["components"][1]["pose"] = {"position": [0, 0, 50], "quaternion_wxyz": [1, 0, 0, 0]}
    b = resolve_layout(layout_from_data(union)).component("union")
    assert isinstance(a, FittingSpec) and isinstance(b, FittingSpec)
    np.testing.assert_allclose(a.T_world_component, b.T_world_component, atol=1e-12)


def test_too_few_axis_points_names_path_and_count(union: dict[str, Any]) -> None:
    union["components"][2]["axis"] = [[0, 0, 0]]
    assert one_problem(union) == "components[2].axis: needs at least 2 points, got 1"


def test_wrong_format_version(union: dict[str, Any]) -> None:
    union["format"] = "sniffpath.layout/2"
    assert one_problem(union) == (
        "format: unsupported format 'sniffpath.layout/2'; this version of SniffPath reads 'sniffpath.layout/1'"
    )


def test_missing_and_extra_fields(union: dict[str, Any]) -> None:
    del union["components"][0]["outer_diameter"]
    union["components"][1]["colour"] = "red"
    assert sorted(problems(union)) == ["components[0].outer_diameter: field required", "components[1].colour: unknown field"]


def test_missing_format() -> None:
    data = paper_union()
    del data["format"]
    assert one_problem(data) == "format: field required"


def test_unknown_component_type(union: dict[str, Any]) -> None:
    union["components"][1]["type"] = "valve"
    assert one_problem(union) == "components[1]: must be 'pipe', 'fitting', got 'valve'"


def test_duplicate_ids(union: dict[str, Any]) -> None:
    union["components"][2]["id"] = "pipe_left"
    assert one_problem(union) == "components[2].id: duplicate id 'pipe_left' (first used by components[0])"


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_numbers(union: dict[str, Any], bad: float) -> None:
    union["components"][0]["axis"][1][2] = bad
    assert one_problem(union) == f"components[0].axis[1][2]: must be a finite number, got {bad!r}"


def test_nan_in_json_text_is_refused_with_path(union: dict[str, Any]) -> None:
    text = json.dumps(union).replace('"outer_diameter": 6.35', '"outer_diameter": NaN', 1)
    with pytest.raises(InputError, match=r"components\[0\]\.outer_diameter: must be a finite number, got nan"):
        load_layout_bytes(text.encode(), "x.json")


def test_zero_length_segment(union: dict[str, Any]) -> None:
    union["components"][0]["axis"] = [[0, 0, 0], [0, 0, 0], [10, 0, 0]]
    assert one_problem(union) == "components[0]: segment 0->1 has zero length (points 0 and 1 coincide)"


def test_doubled_back_polyline(union: dict[str, Any]) -> None:
    union["components"][0]["axis"] = [[0, 0, 0], [100, 0, 0], [50, 0, 0]]
    assert one_problem(union) == "components[0]: the polyline doubles back on itself at point 1"


def test_bend_radius_too_large_for_the_runs() -> None:
    data = paper_bend()
    data["components"][2]["bend_radius"] = 250.0
    assert "bend_radius 250 needs 250 of straight run on each side of point 1, only 150 available" in one_problem(data)


def test_zero_and_non_unit_vectors(union: dict[str, Any]) -> None:
    union["components"][1]["attributes"]["access_direction"] = [0, 0, 0]
    assert one_problem(union) == "components[1].attributes.access_direction: access_direction must not be the zero vector"
    union["components"][1]["attributes"]["access_direction"] = [0, 0, 2]
    assert (
        one_problem(union) == "components[1].attributes.access_direction: access_direction must have norm 1 (± 0.001), got norm 2"
    )
    union["components"][1]["attributes"]["access_direction"] = [0, 0.7071, 0.7071]
    layout_from_data(union)  # four digits are fine


def test_non_unit_quaternion(union: dict[str, Any]) -> None:
    union["components"][1]["pose"] = {"position": [0, 0, 0], "quaternion_wxyz": [1, 1, 0, 0]}
    assert one_problem(union) == "components[1].pose.quaternion_wxyz: quaternion must have norm 1 (± 0.001), got norm 1.414"


def test_pose_needs_exactly_one_orientation(union: dict[str, Any]) -> None:
    union["components"][1]["pose"] = {"position": [0, 0, 0]}
    assert one_problem(union) == "components[1].pose: give exactly one of 'quaternion_wxyz' or 'axis' (with optional 'roll_deg')"
    union["components"][1]["pose"] = {"position": [0, 0, 0], "quaternion_wxyz": [1, 0, 0, 0], "roll_deg": 5}
    assert one_problem(union) == "components[1].pose: 'roll_deg' goes with 'axis', not with 'quaternion_wxyz'"


def test_unknown_units(union: dict[str, Any]) -> None:
    union["units"] = "inch"
    assert one_problem(union) == "units: must be 'mm' or 'm', got 'inch'"


def test_wrong_types_and_bounds(union: dict[str, Any]) -> None:
    union["components"][0]["outer_diameter"] = -1
    union["components"][2]["axis"] = "up"
    union["components"][1]["attributes"]["mode"] = "zigzag"
    assert sorted(problems(union)) == [
        "components[0].outer_diameter: must be > 0, got -1",
        "components[1].attributes.mode: must be 'auto', 'straight' or 'plunging', got 'zigzag'",
        "components[2].axis: must be a list, got 'up'",
    ]


def test_point_with_two_coordinates(union: dict[str, Any]) -> None:
    union["components"][0]["axis"][0] = [1, 2]
    assert one_problem(union) == "components[0].axis[0]: needs at least 3 items, got 2"


def test_top_level_must_be_an_object() -> None:
    with pytest.raises(InputError, match="a layout must be an object"):
        layout_from_data([1, 2])


def test_malformed_json_has_line_and_column(tmp_path: Path) -> None:
    p = tmp_path / "bad.json"
    p.write_text('{\n  "format": "sniffpath.layout/1",\n  "name": "x"\n  "units": "mm"\n}\n')
    with pytest.raises(InputError) as info:
        load_layout(p)
    assert str(info.value) == f"{p}: malformed JSON at line 4, column 3: Expecting ',' delimiter"


def test_malformed_yaml_has_line_and_column(tmp_path: Path) -> None:
    p = tmp_path / "bad.yaml"
    p.write_text("format: sniffpath.layout/1\nname: x\ncomponents:\n  - id: a\n   type: pipe\n")
    with pytest.raises(InputError, match=r"bad\.yaml: malformed YAML at line 5, column 4: expected <block end>"):
        load_layout(p)


def test_duplicate_json_keys_are_refused() -> None:
    with pytest.raises(InputError, match="duplicate key 'name'"):
        load_layout_bytes(b'{"format": "sniffpath.layout/1", "name": "a", "name": "b"}', "x.json")


def test_file_over_the_size_limit(tmp_path: Path) -> None:
    p = tmp_path / "big.json"
    p.write_text(json.dumps(paper_union()))
    with pytest.raises(InputError, match=r"file is [\d,]+ bytes, over the limit of 100 bytes"):
        load_layout(p, max_bytes=100)
    with pytest.raises(InputError, match="over the limit of 100 bytes"):
        load_layout_bytes(p.read_bytes(), "big.json", max_bytes=100)


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such file"):
        load_layout(tmp_path / "nope.json")
    with pytest.raises(InputError, match="is a directory"):
        load_layout(tmp_path)


def test_yaml_and_json_give_the_same_layout(tmp_path: Path) -> None:
    import yaml

    data = paper_bend()
    (tmp_path / "a.json").write_text(json.dumps(data))
    (tmp_path / "a.yaml").write_text(yaml.safe_dump(data))
    assert load_layout(tmp_path / "a.json") == load_layout(tmp_path / "a.yaml")


def test_unknown_fitting_type_lists_the_known_ones(union: dict[str, Any]) -> None:
    union["components"][1]["fitting_type"] = "Swagelok SS-400-6"
    layout = resolve_layout(layout_from_data(union))
    with pytest.raises(InputError) as info:
        check_fitting_types(layout, builtin_catalog())
    assert str(info.value) == (
        "components[1].fitting_type: unknown fitting type 'Swagelok SS-400-6'; "
        "known: HyLok CUA-4-STEL, HyLok CUL-4-STEL, HyLok CUT-4-STEL"
    )


def test_several_problems_are_reported_together(union: dict[str, Any]) -> None:
    union["components"][0]["outer_diameter"] = 0
    union["components"][2]["outer_diameter"] = 0
    with pytest.raises(InputError) as info:
        layout_from_data(union, source="plant.json")
    text = str(info.value)
    assert text.startswith("plant.json: 2 problems:")
    assert "components[0].outer_diameter: must be > 0, got 0" in text
    assert "components[2].outer_diameter: must be > 0, got 0" in text

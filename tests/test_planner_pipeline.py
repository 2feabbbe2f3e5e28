"""The planning pipeline on the study's validation cases and on generated plants."""

from __future__ import annotations

import copy
import re
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.catalog_file import builtin_catalog
from planner.collision import ObstacleIndex
from planner.errors import InputError
from planner.examples import electrolyzer, paper_bend, paper_union
from planner.layout_io import layout_from_data
from planner.pipeline import PlanOptions, plan_layout, prepare
from planner.plan import Plan, plan_from_dict, plan_to_dict
from rules.orientation import check_orientation
from rules.table import TOPOLOGY_RULES
from sniffpath.conventions import PROBE_AXIS_PROBE, matrix_from_quat_wxyz

CATALOG = builtin_catalog()


def plan_of(data: dict[str, Any], **options: Any) -> Plan:
    return plan_layout(layout_from_data(data), CATALOG, PlanOptions(**options))


@pytest.fixture(scope="module")
def union_plan() -> Plan:
    return plan_of(paper_union())


@pytest.fixture(scope="module")
def bend_plan() -> Plan:
    return plan_of(paper_bend())


def inspection_segments(plan: Plan, component_id: str) -> list[Any]:
    return [s for s in plan.segments if s.component_id == component_id and s.kind != "transit"]


def assert_continuous(plan: Plan) -> None:
    """One trajectory: segments tile the pose list in order, time never runs back, speeds are set."""
    assert plan.n_poses > 0
    assert plan.segments[0].pose_start == 0 and plan.segments[-1].pose_stop == plan.n_poses
    for a, b in zip(plan.segments, plan.segments[1:], strict=False):
        assert a.pose_stop == b.pose_start
    assert np.all(np.diff(plan.t_s) >= 0)
    for s in plan.segments:
        assert np.all(plan.segment_of_pose[s.pose_start : s.pose_stop] == s.index)
        if s.kind != "dwell":
            assert s.v_max_m_s > 0
    # Arrival times follow from distance and speed.
    step = np.linalg.norm(np.diff(plan.positions_world_m, axis=0), axis=1)
    moving = plan.v_m_s[1:] > 0
    np.testing.assert_allclose(np.diff(plan.t_s)[moving], step[moving] / plan.v_m_s[1:][moving], rtol=1e-9, atol=1e-9)


def test_union_case_is_one_continuous_trajectory_covering_each_object_once(union_plan: Plan) -> None:
    assert_continuous(union_plan)
    assert [o.component_id for o in union_plan.order] == ["pipe_left", "union", "pipe_right"] or [
        o.component_id for o in union_plan.order
    ] == ["pipe_right", "union", "pipe_left"]
    # Each object's inspection poses form one contiguous block: it is not visited twice.
    comp = [c for c in union_plan.component_of_pose if c is not None]
    blocks = [c for i, c in enumerate(comp) if i == 0 or comp[i - 1] != c]
    assert sorted(blocks) == sorted(set(blocks))


def test_union_case_pipes_are_horizontal_straight_and_features_come_from_the_catalog(union_plan: Plan) -> None:
    for pid in ("pipe_left", "pipe_right"):
        segs = inspection_segments(union_plan, pid)
        assert segs and all(s.topology == "horizontal_pipe" and s.kind == "straight" for s in segs)
        assert all(s.v_max_m_s == pytest.approx(TOPOLOGY_RULES["horizontal_pipe"].v_max_m_s) for s in segs)
    union = inspection_segments(union_plan, "union")
    assert union and all(s.topology == "horizontal_fitting" and s.kind == "straight" for s in union)
    features = {f for c, f in zip(union_plan.component_of_pose, union_plan.feature_of_pose, strict=True) if c == "union" and f}
    catalog_ids = {f.id for f in CATALOG.fitting_type("HyLok CUA-4-STEL").sealing_features}  # type: ignore[union-attr]
    assert features == catalog_ids


def test_bend_case_classifies_every_run_and_applies_the_fitting_modes(bend_plan: Plan) -> None:
    assert_continuous(bend_plan)
    bend = inspection_segments(bend_plan, "pipe_bend")
    kinds = [(s.topology, s.kind) for s in bend]
    assert ("horizontal_pipe", "straight") in kinds
    assert ("vertical_pipe", "plunging") in kinds
    assert ("transition", "plunging") in kinds  # the bends: neither horizontal nor vertical
    assert {t for t, _ in kinds} == {"horizontal_pipe", "vertical_pipe", "transition"}
    # The vertical run is plunging only; the horizontal runs straight only.
    assert all(k == "plunging" for t, k in kinds if t in ("vertical_pipe", "transition"))
    assert all(k == "straight" for t, k in kinds if t == "horizontal_pipe")
    low = inspection_segments(bend_plan, "union_low")
    high = inspection_segments(bend_plan, "union_high")
    assert low and all(s.kind == "loop" for s in low)  # assigned the plunging path
    assert {s.feature_id for s in low} == {"nut_a_tube", "nut_a_body", "nut_b_body", "nut_b_tube"}
    assert high and all(s.kind == "straight" for s in high)  # assigned the straight pass


def test_plunging_path_is_about_13_percent_longer_than_the_run(bend_plan: Plan) -> None:
    vertical = [s for s in inspection_segments(bend_plan, "pipe_bend") if s.topology == "vertical_pipe"]
    run_length = 0.3 - 2 * 0.03  # the vertical leg between the two 30 mm bends
    assert sum(s.length_m for s in vertical) == pytest.approx(1.13 * run_length, rel=0.05)


@pytest.mark.parametrize("name", ["union", "bend"])
def test_no_pose_or_transit_collides(name: str, union_plan: Plan, bend_plan: Plan) -> None:
    plan = union_plan if name == "union" else bend_plan
    data = paper_union() if name == "union" else paper_bend()
    layout, world = prepare(layout_from_data(data), CATALOG)
    obstacles = ObstacleIndex(world.bodies, layout.mounting_planes)
    pointing = matrix_from_quat_wxyz(plan.wxyz) @ PROBE_AXIS_PROBE
    probe = PlanOptions().generation.probe
    assert not obstacles.rod_collides(plan.positions_world_m, -pointing, probe).any()
    # Along every move, not only at the poses.
    for i in range(1, plan.n_poses):
        a, b = plan.positions_world_m[i - 1], plan.positions_world_m[i]
        n = max(2, int(np.linalg.norm(b - a) / 0.004) + 2)
        s = np.linspace(0, 1, n)[:, None]
        d = (1 - s) * pointing[i - 1] + s * pointing[i]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        assert not obstacles.rod_collides(a + s * (b - a), -d, probe).any(), f"move into pose {i} collides"


def test_every_inspection_pose_passes_the_orientation_rule(bend_plan: Plan) -> None:
    _layout, world = prepare(layout_from_data(paper_bend()), CATALOG)
    pointing = matrix_from_quat_wxyz(bend_plan.wxyz) @ PROBE_AXIS_PROBE
    features = {(f.component_id, f.feature_id): f for fs in world.features.values() for f in fs}
    checked = 0
    for s in bend_plan.segments:
        if s.kind in ("transit", "dwell"):
            continue
        for i in range(s.pose_start, s.pose_stop):
            tip = bend_plan.positions_world_m[i]
            if (s.component_id, s.feature_id) in features:
                f = features[(s.component_id, s.feature_id)]
                axis_point, axis_dir, radius = f.centre_world_m, f.axis_world, f.radius_m
            else:
                cyl = min(world.bodies[s.component_id], key=lambda c: float(c.signed_distance_m(tip[None])[0]))
                axis_point, axis_dir, radius = np.asarray(cyl.start_m), cyl.axis, cyl.radius_m
            result = check_orientation(tip, pointing[i], axis_point, axis_dir, radius)
            assert result.ok, (s.component_id, s.kind, i, result.reason)
            checked += 1
    assert checked > 100


def test_mode_that_breaks_the_rules_is_refused_unless_forced() -> None:
    data = paper_bend()
    data["components"][2]["attributes"] = {"mode": "straight"}
    with pytest.raises(InputError) as info:
        plan_of(data)
    msg = str(info.value)
    assert re.match(
        r"components\[2\]\.attributes\.mode: mode 'straight' breaks the rules for the (transition|vertical pipe) run \d", msg
    )
    assert "set attributes.force: true to accept it" in msg
    data["components"][2]["attributes"]["force"] = True
    forced = plan_of(data)
    assert any("forced mode 'straight'" in w and "pipe_bend" in w for w in forced.warnings)
    # The forced path is kept; repair may only hold dwells on it (a hold is not a path).
    assert {s.kind for s in inspection_segments(forced, "pipe_bend")} - {"dwell"} == {"straight"}


def test_admissible_alternative_needs_no_force() -> None:
    data = paper_union()
    data["components"][1]["attributes"]["mode"] = "plunging"  # the loop on a horizontal fitting
    plan = plan_of(data)
    assert all(s.kind == "loop" for s in inspection_segments(plan, "union"))
    assert not any("forced" in w for w in plan.warnings)


def test_unknown_sensor_and_bad_options_are_named() -> None:
    with pytest.raises(InputError, match=r"sensor: unknown sensor profile 'Nose'; known: ASM-310, XXS-H2"):
        plan_of(paper_union(), sensor="Nose")
    with pytest.raises(InputError, match=r"min_rate_mln_min: must be > 0, got -5"):
        plan_of(paper_union(), min_rate_mln_min=-5)
    with pytest.raises(InputError, match=r"strategy: must be one of nearest, bottom_up, manual, got 'random'"):
        plan_of(paper_union(), strategy="random")


def test_unknown_fitting_type_at_plan_time() -> None:
    data = paper_union()
    data["components"][1]["fitting_type"] = "Acme X"
    with pytest.raises(InputError, match=r"components\[1\]\.fitting_type: unknown fitting type 'Acme X'; known: HyLok"):
        plan_of(data)


def test_each_fitting_type_is_read_from_the_catalog_once_per_plan() -> None:
    """A database catalog reads per call; a plant has hundreds of fittings of a few types."""
    from collections import Counter

    inner = builtin_catalog()
    asked: Counter[str] = Counter()

    class Counting:
        def fitting_type(self, name: str) -> Any:
            asked[name] += 1
            return inner.fitting_type(name)

        def __getattr__(self, attr: str) -> Any:
            return getattr(inner, attr)

    layout = layout_from_data(electrolyzer(60, seed=2))
    fittings = [c for c in layout.components if c.type == "fitting"]
    n_types, n_fittings = len({c.fitting_type for c in fittings}), len(fittings)
    assert n_fittings > 3 * n_types  # the case that matters: many fittings, few types
    plan_layout(layout, Counting(), PlanOptions(repair=False))  # type: ignore[arg-type]
    assert set(asked.values()) == {1} and len(asked) == n_types


def test_access_direction_from_above_keeps_the_handle_above(bend_plan: Plan) -> None:
    pointing = matrix_from_quat_wxyz(bend_plan.wxyz) @ PROBE_AXIS_PROBE
    for s in inspection_segments(bend_plan, "union_low"):
        handle = -pointing[s.pose_start : s.pose_stop]
        assert np.all(handle[:, 2] >= np.cos(np.radians(100.0)) - 1e-9)


def test_plan_round_trips_through_its_file_format(bend_plan: Plan) -> None:
    import jsonschema

    from planner.plan_schema import plan_json_schema

    data = plan_to_dict(bend_plan)
    jsonschema.validate(data, plan_json_schema())
    back = plan_from_dict(copy.deepcopy(data))
    np.testing.assert_allclose(back.positions_world_m, bend_plan.positions_world_m, atol=1e-9)
    np.testing.assert_allclose(back.t_s, bend_plan.t_s, atol=1e-9)
    assert [s.kind for s in back.segments] == [s.kind for s in bend_plan.segments]
    assert data["totals"]["inspection_length_m"] > 0 and data["totals"]["transit_length_m"] > 0


def test_tee_with_branch_up_gets_a_straight_pass_on_its_run_and_loops_on_its_branch() -> None:
    plan = plan_of(electrolyzer(4, seed=0))
    tee = next(c for c in dict.fromkeys(plan.component_of_pose) if c and c.endswith("_tee"))
    segs = inspection_segments(plan, tee)
    assert {(s.topology, s.kind) for s in segs} >= {("horizontal_fitting", "straight"), ("vertical_fitting", "loop")}
    branch_loops = {s.feature_id for s in segs if s.kind == "loop" and s.topology == "vertical_fitting"}
    assert branch_loops == {"nut_c_tube", "nut_c_body"}
    # Run nuts next to the rising branch may be out of the vertical probe's reach from
    # above; those, and only those, get a loop of their own.
    on_pass = {f for s in segs if s.kind == "straight" for f in plan.feature_of_pose[s.pose_start : s.pose_stop] if f}
    run_loops = {s.feature_id for s in segs if s.kind == "loop" and s.topology == "horizontal_fitting"}
    assert run_loops.isdisjoint(on_pass)
    assert on_pass | run_loops | branch_loops == {f"nut_{n}_{p}" for n in "abc" for p in ("tube", "body")}
    assert not [w for w in plan.warnings if tee in w and "not inspected" in w]


def test_a_tee_run_nut_the_straight_pass_cannot_reach_gets_a_loop_unless_the_mode_is_chosen() -> None:
    """Generated plants put a branch beside the run's body nuts: the vertical probe cannot get over them."""
    data = electrolyzer(60, seed=1)
    plan = plan_of(data)
    assert not [w for w in plan.warnings if "not inspected" in w]
    run_loops = [s for s in plan.segments if s.kind == "loop" and s.topology == "horizontal_fitting"]
    assert run_loops, "expected loops round run nuts of tees in this plant"
    tee = run_loops[0].component_id
    assert tee is not None
    # With the straight mode chosen by the user the pass is kept as it is, and the gap is reported.
    for c in data["components"]:
        if c["id"] == tee:
            c.setdefault("attributes", {}).update(mode="straight", force=True)  # force: the branch line too
    chosen = plan_of(data)
    assert not [
        s
        for s in chosen.segments
        if s.component_id == run_loops[0].component_id and s.kind == "loop" and s.topology == "horizontal_fitting"
    ]
    assert any(run_loops[0].component_id in w and "not inspected" in w for w in chosen.warnings)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 10), st.integers(0, 10_000), st.sampled_from(["nearest", "bottom_up", "manual"]))
def test_generated_layouts_cover_every_feature_with_one_continuous_trajectory(n: int, seed: int, strategy: str) -> None:
    data = electrolyzer(n, seed)
    plan = plan_of(data, strategy=strategy)
    assert_continuous(plan)
    layout, world = prepare(layout_from_data(data), CATALOG)
    assert sorted(o.component_id for o in plan.order) == sorted(c.id for c in layout.components)
    covered = {(c, f) for c, f in zip(plan.component_of_pose, plan.feature_of_pose, strict=True) if f}
    covered |= {(s.component_id, s.feature_id) for s in plan.segments if s.feature_id}
    for fid, feats in world.features.items():
        for f in feats:
            if (fid, f.feature_id) not in covered:
                assert any(fid in w and f.feature_id in w and "not inspected" in w for w in plan.warnings)
    # Every pipe carries inspection poses.
    for p in layout.pipes:
        assert inspection_segments(plan, p.id), p.id


def test_stage_one_classifies_fittings_by_their_main_axis() -> None:
    _, world = prepare(layout_from_data(electrolyzer(12, seed=3)), CATALOG)
    for cid, orientation in world.orientations.items():
        axis = world.layout.component(cid).axis_world  # type: ignore[union-attr]
        assert orientation == ("vertical" if abs(axis[2]) > 0.99 else "horizontal"), cid
    assert {"vertical", "horizontal"} <= set(world.orientations.values())

"""Speeds and verification: the guarantee against the worst-case leak ensemble."""

from __future__ import annotations

import numpy as np
import pytest

from planner.catalog import InMemoryCatalog
from planner.catalog_file import builtin_catalog
from planner.examples import paper_bend, paper_union
from planner.layout_io import layout_from_data
from planner.pipeline import PlanOptions, plan_layout
from planner.plan import Plan
from planner.verify import VerifyOptions, verify_plan
from rules.table import TOPOLOGY_RULES
from simulator.sensor import SensorProfile

SEED = builtin_catalog()


def catalog_with(*sensors: SensorProfile) -> InMemoryCatalog:
    fittings = [SEED.fitting_type(n) for n in SEED.fitting_type_names()]
    return InMemoryCatalog(
        [f for f in fittings if f is not None], [*(SEED.sensor_profile(n) for n in SEED.sensor_profile_names()), *sensors]
    )  # type: ignore[misc]


SENSITIVE = SensorProfile("Sensitive", t90_s=7.9, delay_s=9.4, aspirated_flow_sccm=500.0, threshold_ppm=2.0)
DEAF = SensorProfile("Deaf", t90_s=7.9, delay_s=9.4, aspirated_flow_sccm=500.0, threshold_ppm=1e6)
SLUGGISH = SensorProfile("Sluggish", t90_s=60.0, delay_s=20.0, aspirated_flow_sccm=500.0, threshold_ppm=100.0)


def test_xxs_h2_speeds_are_the_rule_table(tmp_path: object) -> None:
    # The speed design as planned; repair may only lower these (tests/test_planner_repair.py).
    plan = plan_layout(layout_from_data(paper_bend()), SEED, PlanOptions(repair=False))
    for s in plan.segments:
        if s.kind in ("straight", "plunging", "loop"):
            rule = TOPOLOGY_RULES[s.topology]  # type: ignore[index]
            allowed = {rule.v_max_m_s, *(v for _, _, v in rule.alternatives)}
            assert any(s.v_max_m_s == pytest.approx(v) for v in allowed), (s.topology, s.kind, s.v_max_m_s)
    # Every pose carries what the issue lists.
    assert plan.wxyz.shape == (plan.n_poses, 4)
    np.testing.assert_allclose(np.linalg.norm(plan.wxyz, axis=1), 1.0, atol=1e-9)
    assert len(plan.component_of_pose) == len(plan.feature_of_pose) == plan.n_poses


def test_other_sensors_get_model_speeds_capped_by_the_table() -> None:
    catalog = catalog_with(SENSITIVE)
    plan = plan_layout(layout_from_data(paper_union()), catalog, PlanOptions(sensor="Sensitive"))
    for s in plan.segments:
        if s.kind in ("straight", "loop", "plunging"):
            cap = max([TOPOLOGY_RULES[s.topology].v_max_m_s, *(v for _, _, v in TOPOLOGY_RULES[s.topology].alternatives)])  # type: ignore[index]
            assert 0 < s.v_max_m_s <= cap + 1e-12


def test_a_sluggish_sensor_gets_dwell_points() -> None:
    catalog = catalog_with(SLUGGISH)
    # The speed designer's dwells (repair adds its own, shorter ones, tests/test_planner_repair.py).
    plan = plan_layout(layout_from_data(paper_union()), catalog, PlanOptions(sensor="Sluggish", repair=False))
    dwells = [s for s in plan.segments if s.kind == "dwell"]
    assert dwells, "a 60 s sensor cannot clear the margin at any acceptable speed; the plan must hold still"
    for d in dwells:
        assert d.pose_stop - d.pose_start == 1
        i = d.pose_start
        assert plan.v_m_s[i] == 0.0
        np.testing.assert_allclose(plan.positions_world_m[i], plan.positions_world_m[i - 1])
        assert plan.t_s[i] - plan.t_s[i - 1] > SLUGGISH.delay_s  # the hold covers at least the transport delay
    assert all(s.v_max_m_s >= PlanOptions().speed_floor_m_s - 1e-12 for s in plan.segments if s.kind != "dwell")


@pytest.fixture(scope="module")
def union_plans() -> dict[str, Plan]:
    out = {}
    for sensor in (SENSITIVE, DEAF):
        out[sensor.name] = plan_layout(
            layout_from_data(paper_union()), catalog_with(SENSITIVE, DEAF), PlanOptions(sensor=sensor.name)
        )
    return out


def test_report_names_every_feature_and_the_baseline(union_plans: dict[str, Plan]) -> None:
    report = verify_plan(union_plans["Sensitive"], catalog_with(SENSITIVE, DEAF), VerifyOptions(repetitions=3))
    data = report.to_dict()
    ids = {(f["component_id"], f["feature_id"]) for f in data["features"]}
    assert ids == {
        ("pipe_left", "run0"),
        ("pipe_right", "run0"),
        ("union", "nut_a_tube"),
        ("union", "nut_a_body"),
        ("union", "nut_b_body"),
        ("union", "nut_b_tube"),
    }
    for f in data["features"]:
        assert set(f) >= {"component_id", "feature_id", "worst_sm_kons", "worst_direction_deg", "detection_probability"}
        assert f["worst_direction_deg"] in [i * 45.0 for i in range(8)]
    assert {(f["component_id"], f["feature_id"]) for f in data["baseline_straight"]["features"]} == ids
    # A 2 ppm threshold is cleared everywhere.
    assert data["verified"] is True
    assert all(f["detection_probability"] == 1.0 for f in data["features"])


def test_a_plan_that_cannot_detect_is_not_verified(union_plans: dict[str, Plan]) -> None:
    report = verify_plan(union_plans["Deaf"], catalog_with(SENSITIVE, DEAF), VerifyOptions(repetitions=3, baseline=False))
    assert report.verified is False
    assert all(f.worst_sm_kons < 1.0 for f in report.plan.features)
    assert report.baseline_straight is None


def test_moving_the_probe_away_breaks_verification(union_plans: dict[str, Plan]) -> None:
    catalog = catalog_with(SENSITIVE, DEAF)
    plan = union_plans["Sensitive"]
    far = Plan(**{**plan.__dict__, "positions_world_m": plan.positions_world_m + np.array([0.0, 1.0, 0.0])})
    report = verify_plan(far, catalog, VerifyOptions(repetitions=3, baseline=False))
    assert not report.verified
    assert all(f.detection_probability == 0.0 for f in report.plan.features)


def test_required_margin_is_applied() -> None:
    catalog = catalog_with(SENSITIVE)
    plan = plan_layout(layout_from_data(paper_union()), catalog, PlanOptions(sensor="Sensitive"))
    easy = verify_plan(plan, catalog, VerifyOptions(repetitions=3, baseline=False))
    worst = min(f.worst_sm_kons for f in easy.plan.features)
    strict = verify_plan(plan, catalog, VerifyOptions(repetitions=3, baseline=False, required_margin=worst * 1.01))
    assert easy.verified and not strict.verified

"""Verify and repair (planner.repair): a plan the product writes passes its own verification where it physically can.

No SM_kons value is hard-coded: the plume model is recalibrated from time to time,
so the tests assert verdicts and relations. The bend demonstrator is checked at the
default margin while it fails there as planned; should a recalibration make it pass
unrepaired, at the smallest margin above its worst feature instead.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from planner.catalog import InMemoryCatalog
from planner.catalog_file import builtin_catalog
from planner.errors import InputError
from planner.examples import electrolyzer, paper_union
from planner.layout import LayoutFile
from planner.layout_io import layout_from_data, load_layout
from planner.leak_ensemble import Site
from planner.pipeline import PlanOptions, plan_layout, prepare, straight_only
from planner.plan import Plan, pose_steps
from planner.repair import PlanEdits, apply_edits, repair_plan
from planner.verify import VerificationReport, VerifyOptions, verify_plan
from rules.table import TOPOLOGY_RULES
from simulator.sensor import SensorProfile
from tests.conftest import EXAMPLES, run_cli

CATALOG = builtin_catalog()
BEND = EXAMPLES / "paper-bend.yaml"
IMPOSSIBLE = 1000.0
"""SM_kons 1000 at the XXS-H2's 100 ppm is 100,000 ppm H2: more than forming gas (5 vol%) holds. No repair can reach it."""
INSPECTION = ("straight", "plunging", "loop")


def bend() -> LayoutFile:
    return load_layout(str(BEND))


def check(plan: Plan, margin: float) -> VerificationReport:
    return verify_plan(plan, CATALOG, VerifyOptions(required_margin=margin, baseline=False))


@pytest.fixture(scope="module")
def margin() -> float:
    """The default margin while the unrepaired bend fails it, else just above its worst feature."""
    raw = check(plan_layout(bend(), CATALOG, PlanOptions(repair=False)), 1.0)
    return 1.0 if not raw.verified else round(1.05 * min(f.worst_sm_kons for f in raw.plan.features), 3)


@pytest.fixture(scope="module")
def plans(margin: float) -> dict[str, Plan]:
    return {
        "raw": plan_layout(bend(), CATALOG, PlanOptions(required_margin=margin, repair=False)),
        "repaired": plan_layout(bend(), CATALOG, PlanOptions(required_margin=margin)),
    }


def failing(report: VerificationReport, margin: float) -> list[tuple[str, str]]:
    return [(f.component_id, f.feature_id) for f in report.plan.features if f.worst_sm_kons < margin]


def test_repair_makes_the_bend_demonstrator_verified(plans: dict[str, Plan], margin: float) -> None:
    raw, repaired = check(plans["raw"], margin), check(plans["repaired"], margin)
    assert not raw.verified and failing(raw, margin)
    assert repaired.verified, failing(repaired, margin)
    # Every feature ends no worse off than it started below the margin; the repaired ones now clear it.
    before = {(f.component_id, f.feature_id): f.worst_sm_kons for f in raw.plan.features}
    for f in repaired.plan.features:
        if before[(f.component_id, f.feature_id)] < margin:
            assert f.worst_sm_kons >= margin
    # The same trajectory, only slower (or holding still) in places.
    assert plans["repaired"].totals()["duration_s"] > plans["raw"].totals()["duration_s"]
    assert plans["repaired"].totals()["inspection_length_m"] == pytest.approx(plans["raw"].totals()["inspection_length_m"])


def _by_feature(plan: Plan) -> dict[tuple[str | None, str | None, str], list[float]]:
    out: dict[tuple[str | None, str | None, str], list[float]] = {}
    for s in plan.segments:
        if s.kind in INSPECTION:
            out.setdefault((s.component_id, s.feature_id, s.kind), []).append(s.v_max_m_s)
    return out


def test_repaired_segments_are_slower_than_the_table_never_faster_and_each_is_explained(plans: dict[str, Plan]) -> None:
    raw, repaired = _by_feature(plans["raw"]), _by_feature(plans["repaired"])
    assert raw.keys() == repaired.keys()
    slower = []
    for key, speeds in repaired.items():
        rule = TOPOLOGY_RULES[
            next(s.topology for s in plans["repaired"].segments if (s.component_id, s.feature_id, s.kind) == key)
        ]  # type: ignore[index]
        table = max([rule.v_max_m_s, *(v for _, _, v in rule.alternatives)])
        v_raw = max(raw[key])
        assert v_raw <= table + 1e-12
        for v in speeds:
            assert 0 < v <= v_raw + 1e-12, key
            if v < v_raw - 1e-12:
                slower.append((key, v_raw, v))
    dwells_added = sum(s.kind == "dwell" for s in plans["repaired"].segments) - sum(
        s.kind == "dwell" for s in plans["raw"].segments
    )
    assert slower or dwells_added > 0
    new = [w for w in plans["repaired"].warnings if w not in plans["raw"].warnings]
    for (cid, fid, _), v_raw, v in slower:
        name = f"{cid} {fid}" if fid else f"{cid} "
        assert any(w.startswith(name) and f"{v_raw * 1000:.3g} → {v * 1000:.3g} mm/s" in w and "SM_kons ≥" in w for w in new), (
            cid,
            fid,
            new,
        )
    assert sum("dwell" in w for w in new) >= dwells_added
    assert all(s.v_max_m_s >= PlanOptions().speed_floor_m_s - 1e-12 for s in plans["repaired"].segments if s.kind in INSPECTION)


def test_every_feature_that_failed_is_named_in_a_warning(plans: dict[str, Plan], margin: float) -> None:
    new = [w for w in plans["repaired"].warnings if w not in plans["raw"].warnings]
    for cid, fid in failing(check(plans["raw"], margin), margin):
        assert any(w.startswith(cid) and fid in w for w in new), (cid, fid, new)


def test_the_repaired_plan_keeps_the_timing_rule(plans: dict[str, Plan]) -> None:
    p = plans["repaired"]
    dt = np.diff(p.t_s, prepend=0.0)
    _, expected = pose_steps(p.positions_world_m, p.v_m_s, np.where(p.v_m_s > 0, 0.0, dt))
    np.testing.assert_allclose(p.t_s, np.cumsum(expected), atol=1e-9)
    for s in p.segments:
        assert np.all(p.segment_of_pose[s.pose_start : s.pose_stop] == s.index)
        assert s.duration_s == pytest.approx(float(dt[s.pose_start : s.pose_stop].sum()), abs=1e-9)
        if s.kind in INSPECTION:
            assert np.allclose(p.v_m_s[s.pose_start : s.pose_stop], s.v_max_m_s)


def test_an_edit_changes_what_it_says_and_nothing_else() -> None:
    raw = plan_layout(bend(), CATALOG, PlanOptions(repair=False))
    s = next(x for x in raw.segments if x.kind == "straight" and x.component_id == "pipe_in")
    k = (s.pose_start + s.pose_stop) // 2
    out = apply_edits(raw, PlanEdits({s.index: s.v_max_m_s / 2}, {k: 3.0}), ["note"])
    assert out.n_poses == raw.n_poses + 1 and len(out.segments) == len(raw.segments) + 2
    dwell = next(x for x in out.segments if x.kind == "dwell")
    assert dwell.pose_stop - dwell.pose_start == 1 and dwell.duration_s == pytest.approx(3.0)
    np.testing.assert_allclose(out.positions_world_m[dwell.pose_start], raw.positions_world_m[k])
    # The slowed segment takes twice as long, the dwell adds its hold, everything else is as it was.
    assert out.totals()["duration_s"] == pytest.approx(raw.totals()["duration_s"] + s.duration_s + 3.0)
    assert out.warnings[-1] == "note"
    kinds = [x.kind for x in raw.segments]
    assert [x.kind for x in out.segments if x.kind != "dwell"] == [*kinds[: s.index + 1], s.kind, *kinds[s.index + 1 :]]


def test_the_loop_bookkeeping_is_what_verification_finds_and_repairs_stay_local(plans: dict[str, Plan], margin: float) -> None:
    layout, world = prepare(bend(), CATALOG)
    result = repair_plan(plans["raw"], layout, world, CATALOG, PlanOptions(required_margin=margin))
    assert result.rounds >= 1
    fresh = {(f.component_id, f.feature_id): f.worst_sm_kons for f in check(result.plan, margin).plan.features}
    assert fresh.keys() == result.after.keys() == result.before.keys()
    for key, value in fresh.items():
        assert result.after[key] == pytest.approx(value, abs=1e-9), key
    assert result.verified == all(v >= margin for v in fresh.values())
    # Verification credits a site with its own component's poses only: components no repair touched read the same.
    touched = {s.component_id for s in result.plan.segments if s.kind == "dwell"}
    raw_speeds = _by_feature(plans["raw"])
    touched |= {key[0] for key, v in _by_feature(result.plan).items() if min(v) < min(raw_speeds[key]) - 1e-12}
    untouched = [k for k in fresh if k[0] not in touched]
    assert untouched and touched
    for key in untouched:
        assert fresh[key] == pytest.approx(result.before[key], abs=1e-9), key


def test_where_slowing_down_is_not_allowed_the_repair_holds_a_dwell(margin: float) -> None:
    # A floor above every table speed: no segment may get slower, so only dwells can repair.
    options = PlanOptions(required_margin=margin, speed_floor_m_s=0.03)
    plan = plan_layout(bend(), CATALOG, options)
    raw = plan_layout(bend(), CATALOG, replace(options, repair=False))
    assert not check(raw, margin).verified and check(plan, margin).verified
    assert {k: set(v) for k, v in _by_feature(plan).items()} == {k: set(v) for k, v in _by_feature(raw).items()}
    dwells = [s for s in plan.segments if s.kind == "dwell"]
    assert len(dwells) > sum(s.kind == "dwell" for s in raw.segments)
    for d in dwells:
        i = d.pose_start
        assert d.pose_stop == i + 1 and plan.v_m_s[i] == 0.0 and d.duration_s > 0
        np.testing.assert_array_equal(plan.positions_world_m[i], plan.positions_world_m[i - 1])
        assert plan.segments[d.index - 1].component_id == d.component_id == plan.segments[d.index + 1].component_id
        assert any(
            w.startswith(f"{d.component_id} {d.feature_id}:" if d.feature_id else d.component_id) and "s dwell at" in w
            for w in plan.warnings
        )
    assert plan.totals()["duration_s"] == pytest.approx(raw.totals()["duration_s"] + sum(d.duration_s for d in dwells))


def _union(mode: str) -> LayoutFile:
    data = paper_union()
    for c in data["components"]:
        if c["id"] == "union":
            c["attributes"]["mode"] = mode
    return layout_from_data(data)


def _union_margin_at_floor(mode: str) -> float:
    """The union's worst SM_kons when its segments run at the speed floor."""
    raw = plan_layout(_union(mode), CATALOG, PlanOptions(repair=False))
    floor = PlanOptions().speed_floor_m_s
    slow = apply_edits(
        raw, PlanEdits({s.index: floor for s in raw.segments if s.component_id == "union" and s.kind in INSPECTION}), []
    )
    return min(f.worst_sm_kons for f in check(slow, 1.0).plan.features if f.component_id == "union")


def test_a_straight_pass_slowing_cannot_repair_becomes_the_rules_loops() -> None:
    straight, loops = _union_margin_at_floor("straight"), _union_margin_at_floor("plunging")
    assert loops > straight  # the table's rationale: the loop raises the margin
    margin = 0.5 * (straight + loops)
    plan = plan_layout(_union("auto"), CATALOG, PlanOptions(required_margin=margin))
    assert {s.kind for s in plan.segments if s.component_id == "union" and s.kind in INSPECTION} == {"loop"}
    assert any(w.startswith("union: straight pass → plunging loops") for w in plan.warnings)
    assert all(f.worst_sm_kons >= margin for f in check(plan, margin).plan.features if f.component_id == "union")
    # The plan keeps the user's layout (mode auto), so a re-plan from it repairs the same way.
    assert plan.layout == _union("auto").model_dump(mode="json", exclude_none=True)
    # A mode the user chose is kept: the straight pass is slowed and held, never switched.
    kept = plan_layout(_union("straight"), CATALOG, PlanOptions(required_margin=margin))
    assert {s.kind for s in kept.segments if s.component_id == "union" and s.kind in INSPECTION} == {"straight"}
    assert not any("plunging loops" in w for w in kept.warnings)


def test_a_verified_plan_is_left_as_it_is(plans: dict[str, Plan], margin: float) -> None:
    # Repairing the repaired plan again changes nothing.
    layout, world = prepare(bend(), CATALOG)
    again = repair_plan(plans["repaired"], layout, world, CATALOG, PlanOptions(required_margin=margin))
    assert again.verified and again.rounds == 0
    assert again.plan is plans["repaired"]
    # A plan verified as planned gets no repair at all: a sensor with a 2 ppm threshold on the union.
    sensitive = SensorProfile("Sensitive", t90_s=7.9, delay_s=9.4, aspirated_flow_sccm=500.0, threshold_ppm=2.0)
    catalog = InMemoryCatalog(
        [f for f in (CATALOG.fitting_type(n) for n in CATALOG.fitting_type_names()) if f is not None],
        [*(p for p in (CATALOG.sensor_profile(n) for n in CATALOG.sensor_profile_names()) if p is not None), sensitive],
    )
    union = layout_from_data(paper_union())
    a = plan_layout(union, catalog, PlanOptions(sensor="Sensitive", repair=False))
    b = plan_layout(union, catalog, PlanOptions(sensor="Sensitive"))
    np.testing.assert_array_equal(a.positions_world_m, b.positions_world_m)
    np.testing.assert_array_equal(a.t_s, b.t_s)
    np.testing.assert_array_equal(a.v_m_s, b.v_m_s)
    assert a.segments == b.segments and a.warnings == b.warnings


def test_an_impossible_margin_is_not_repaired_named_and_the_loop_ends() -> None:
    lines: list[str] = []
    options = PlanOptions(required_margin=IMPOSSIBLE, repair_rounds=3)
    plan = plan_layout(bend(), CATALOG, options, progress=lines.append)
    raw = plan_layout(bend(), CATALOG, replace(options, repair=False))
    assert 1 <= sum(line.startswith("repair round") for line in lines) <= options.repair_rounds
    # Nothing could help, so nothing was changed: the planner's speeds stand.
    np.testing.assert_array_equal(plan.t_s, raw.t_s)
    assert [s.v_max_m_s for s in plan.segments] == [s.v_max_m_s for s in raw.segments]
    report = check(plan, IMPOSSIBLE)
    assert not report.verified
    for f in report.plan.features:
        assert any(
            w.startswith(f"{f.component_id} {f.feature_id}:") and "cannot be repaired" in w and "NOT VERIFIED" in w
            for w in plan.warnings
        ), f


def test_options_are_checked() -> None:
    with pytest.raises(InputError, match="repair_rounds: must be at least 1, got 0"):
        plan_layout(bend(), CATALOG, PlanOptions(repair_rounds=0))
    with pytest.raises(InputError, match="speed_floor_m_s: must be > 0, got 0"):
        plan_layout(bend(), CATALOG, PlanOptions(speed_floor_m_s=0.0))
    with pytest.raises(InputError, match="repair_max_dwell_s: must be > 0"):
        plan_layout(bend(), CATALOG, PlanOptions(repair_max_dwell_s=-1.0))


def _verify_cli(plan_file: Path, margin: float) -> tuple[int, dict[str, object]]:
    r = run_cli("verify", str(plan_file), "--json", "--no-baseline", "--margin", str(margin))
    assert r.code in (0, 1), r.stderr
    return r.code, json.loads(r.stdout)


def test_cli_repairs_by_default_and_not_with_no_repair(tmp_path: Path, margin: float) -> None:
    repaired, raw = tmp_path / "repaired.json", tmp_path / "raw.json"
    r = run_cli("plan", str(BEND), "--margin", str(margin), "-o", str(repaired))
    assert r.code == 0, r.stderr
    assert "repair round 1:" in r.stderr and "repair: VERIFIED after" in r.stderr
    assert "warning: " in r.stderr and "mm/s to reach SM_kons" in r.stderr
    n = run_cli("plan", str(BEND), "--margin", str(margin), "--no-repair", "-o", str(raw))
    assert n.code == 0, n.stderr
    assert "repair round" not in n.stderr and "repair:" not in n.stderr
    code, report = _verify_cli(repaired, margin)
    assert code == 0 and report["verified"] is True
    code, report = _verify_cli(raw, margin)
    assert code == 1 and report["verified"] is False
    # The repair is in the plan file, for anyone who reads it later.
    assert any("mm/s to reach SM_kons" in w or "dwell" in w for w in json.loads(repaired.read_text())["warnings"])


def test_cli_impossible_margin_ends_not_verified_naming_the_features(tmp_path: Path) -> None:
    out = tmp_path / "plan.json"
    r = run_cli("plan", str(BEND), "--margin", str(IMPOSSIBLE), "--repair-rounds", "2", "-o", str(out))
    assert r.code == 0, r.stderr
    assert "repair: NOT VERIFIED" in r.stderr and "cannot be repaired" in r.stderr
    code, report = _verify_cli(out, IMPOSSIBLE)
    assert code == 1 and report["verified"] is False
    warnings = json.loads(out.read_text())["warnings"]
    features = report["features"]
    assert isinstance(features, list)
    for f in features:
        assert any(w.startswith(f"{f['component_id']} {f['feature_id']}:") and "cannot be repaired" in w for w in warnings)
    bad = run_cli("plan", str(BEND), "--repair-rounds", "0")
    assert bad.code == 2 and "--repair-rounds must be at least 1, got 0" in bad.stderr


def test_a_group_whose_later_feature_gives_up_keeps_no_dwell_of_its_earlier_ones(
    margin: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Dwells found for one feature of a group are dropped with the group when a later feature cannot be repaired.

    (They were once left in the bookkeeping, and writing the repair notes failed on them.)
    Only dwells can repair here (the floor is above every table speed); in each group the
    second dwell asked for is refused, as if no hold were long enough.
    """
    from planner import repair

    in_group: list[int] = []
    refused: list[int] = []
    repair_group, least_hold = repair._Repairer.repair_group, repair._Repairer._least_hold

    def counting_groups(self: repair._Repairer, sites: list[Site], segments: list[int]) -> str:
        in_group.clear()
        return repair_group(self, sites, segments)

    def refuse_the_second(self: repair._Repairer, site: Site, edits: PlanEdits, pose: int) -> float | None:
        in_group.append(pose)
        if len(in_group) == 2:
            refused.append(pose)
            return None
        return least_hold(self, site, edits, pose)

    monkeypatch.setattr(repair._Repairer, "repair_group", counting_groups)
    monkeypatch.setattr(repair._Repairer, "_least_hold", refuse_the_second)
    # Everything straight (no loop alternative to switch to): a tee's sealing circles share one pass.
    plant = straight_only(layout_from_data(electrolyzer(12, seed=3)))
    plan = plan_layout(plant, CATALOG, PlanOptions(required_margin=margin, speed_floor_m_s=0.03))
    assert refused, "no group asked for two dwells: the case is not exercised"
    assert any("cannot be repaired" in w for w in plan.warnings)
    dwell_poses = [s.pose_start for s in plan.segments if s.kind == "dwell"]
    assert len([w for w in plan.warnings if "s dwell at" in w]) <= len(dwell_poses)


def test_a_fittings_failing_features_are_repaired_as_one_group() -> None:
    """Each feature of a fitting is evaluated over all of its loops, so its features are repaired together;
    pipe runs, each evaluated over its own run, stay apart."""
    from planner import repair

    layout_file = _union("plunging")
    plan = plan_layout(layout_file, CATALOG, PlanOptions(repair=False))
    layout, world = prepare(layout_file, CATALOG)
    repairer = repair._Repairer(plan, layout, world, CATALOG, PlanOptions())
    groups = repairer.groups(repairer.sites)
    union = [g for g in groups if any(s.component_id == "union" for s in g[0])]
    assert len(union) == 1
    sites, segments = union[0]
    assert {s.feature_id for s in sites} == {f.feature_id for f in world.features["union"]}
    loops = {s.index for s in plan.segments if s.component_id == "union" and s.kind == "loop"}
    assert len(loops) > 1 and loops <= set(segments)
    pipes = [g for g in groups if all(s.component_id != "union" for s in g[0])]
    assert len(pipes) == len(layout.pipes)  # one group per pipe run here

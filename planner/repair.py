"""Verify and repair: a plan the product writes passes its own verification where that is physically possible.

After planning, the plan is simulated against the worst-case leak ensemble exactly
as :mod:`planner.verify` does (same evaluator, same seeds). Every site whose worst
SM_kons misses the required margin has its inspecting segments repaired, in rounds:

1. slow down: the largest speed between the floor and the segment's present speed
   at which the site's own worst case clears the margin, found by bisection
   (:func:`rules.velocity.max_speed_for_margin`) over the site's field along the
   re-timed inspection — monotone, a segment never gets faster than it was;
2. switch to loops: where even the floor is not enough on the straight pass of a
   horizontal fitting in ``auto`` mode, the fitting is planned again with the
   rules' loop alternative (the table keeps the loop for what the straight pass
   cannot cover), and the loop carries on with that plan;
3. hold still: where even the floor is not enough, the segment runs at the floor
   and a dwell is held at its pose nearest the worst-case leak, the shortest that clears the
   margin (bisection up to ``repair_max_dwell_s``, by default three T90, when a held
   reading has all but reached its static value);
4. give up: what none of these lifts keeps the planner's speeds, and the plan records a
   warning naming the feature (it stays NOT VERIFIED).

Verification credits a site with its own component's poses only (a pipe run:
its own segments; a fitting: its inspection from first to last pose), and only
times relative to the start of that range matter, so a repair is local: after a
round only the repaired components are simulated again. Edits are kept against
the plan as planned (segment speeds, dwells after poses) and laid out once at the
end; every change becomes a plan warning saying why a segment is slower than the
table. Timing follows :func:`planner.plan.pose_steps`.

The rules list no plunging alternative for a horizontal pipe (its alternative, a
horizontal probe, is slower), so pipe runs are slowed and held, never re-pathed.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from planner.catalog import FeatureCatalog
from planner.geometry import WorldLayout
from planner.layout import LayoutFile
from planner.leak_ensemble import Site
from planner.model import Layout
from planner.pipeline import PlanOptions, plan_world, prepare, sensor_from, sites_of
from planner.plan import Plan, Segment, pose_steps
from planner.verify import FeatureResult, SiteEvaluator, VerifyOptions, inspection_ranges, probe_axes
from rules.table import TOPOLOGY_RULES
from rules.velocity import max_speed_for_margin
from sniffpath.conventions import FloatArray

INSPECTION_KINDS = ("straight", "plunging", "loop")
TARGET_SLACK = 0.01
"""Repairs aim this share above the required margin, so that re-verifying the written plan (rounded in JSON) agrees."""
SPEED_TOL_M_S = 2.5e-4
"""Resolution of the speed bisection (0.25 mm/s)."""
DWELL_TOL_S = 0.25
"""Resolution of the dwell bisection."""

Key = tuple[str, str]
"""A site: (component id, feature id)."""


@dataclass
class RepairResult:
    plan: Plan
    verified: bool
    rounds: int
    before: dict[Key, float]
    """Worst SM_kons of every site as planned."""
    after: dict[Key, float]
    """... and after repair."""
    notes: list[str] = field(default_factory=list)


@dataclass
class PlanEdits:
    """Changes against the plan as planned: speed of a segment, dwell (s) held after a pose."""

    speed_m_s: dict[int, float] = field(default_factory=dict)
    dwell_s: dict[int, float] = field(default_factory=dict)

    def with_speed(self, segments: list[int], v_m_s: float, current: Callable[[int], float]) -> PlanEdits:
        return PlanEdits({**self.speed_m_s, **{s: min(current(s), v_m_s) for s in segments}}, dict(self.dwell_s))

    def with_dwell(self, pose: int, hold_s: float) -> PlanEdits:
        return PlanEdits(dict(self.speed_m_s), {**self.dwell_s, pose: hold_s})


def edited_poses(plan: Plan, lo: int, hi: int, edits: PlanEdits) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
    """Poses ``lo .. hi-1`` of ``plan`` with the edits applied.

    Returns the planned pose each comes from ``(M,)`` int, whether it is an inserted
    dwell ``(M,)`` bool, speeds ``(M,)`` m/s and durations ``(M,)`` s into each pose
    (the plan's timing rule; the first pose's duration is relative to nothing).
    """
    seg = plan.segment_of_pose[lo:hi]
    v = plan.v_m_s[lo:hi].copy()
    for s in np.unique(seg):
        if int(s) in edits.speed_m_s:
            v[(seg == s) & (v > 0)] = edits.speed_m_s[int(s)]
    dt_planned = np.diff(plan.t_s[lo:hi], prepend=0.0 if lo == 0 else plan.t_s[lo - 1])
    hold = np.where(v > 0, 0.0, dt_planned)
    after = sorted(k for k in edits.dwell_s if lo <= k < hi)
    at = np.array(after, dtype=np.int64) - lo + 1
    src = np.insert(np.arange(lo, hi), at, after)
    is_dwell = np.insert(np.zeros(hi - lo, dtype=bool), at, True)
    v = np.insert(v, at, 0.0)
    hold = np.insert(hold, at, [edits.dwell_s[k] for k in after])
    _, dt = pose_steps(plan.positions_world_m[src], v, hold)
    return src, is_dwell, v, dt


def apply_edits(plan: Plan, edits: PlanEdits, notes: list[str]) -> Plan:
    """The plan with the edits laid out: speeds changed, dwells inserted as their own segments, times redone."""
    if not edits.speed_m_s and not edits.dwell_s:
        return replace(plan, warnings=list(dict.fromkeys([*plan.warnings, *notes])))
    src, is_dwell, v, dt = edited_poses(plan, 0, plan.n_poses, edits)
    step, _ = pose_steps(plan.positions_world_m[src], v, np.zeros(len(src)))
    base = plan.segment_of_pose[src]
    start = np.r_[True, (base[1:] != base[:-1]) | is_dwell[1:] | is_dwell[:-1]]
    starts = np.flatnonzero(start)
    stops = np.r_[starts[1:], len(src)]
    seg_len = np.add.reduceat(step, starts)
    seg_dur = np.add.reduceat(dt, starts)
    segments = []
    for i, (a, b) in enumerate(zip(starts, stops, strict=True)):
        old = plan.segments[int(base[a])]
        dwell = bool(is_dwell[a])
        segments.append(
            Segment(
                i,
                old.component_id,
                old.feature_id,
                old.topology,
                "dwell" if dwell else old.kind,
                0.0 if dwell else edits.speed_m_s.get(old.index, old.v_max_m_s),
                float(seg_len[i]),
                float(seg_dur[i]),
                int(a),
                int(b),
            )
        )
    return replace(
        plan,
        segments=segments,
        positions_world_m=plan.positions_world_m[src],
        wxyz=plan.wxyz[src],
        v_m_s=v,
        t_s=np.cumsum(dt),
        segment_of_pose=np.cumsum(start) - 1,
        component_of_pose=[plan.component_of_pose[k] for k in src],
        feature_of_pose=[plan.feature_of_pose[k] for k in src],
        warnings=list(dict.fromkeys([*plan.warnings, *notes])),
    )


def inspecting_segments(plan: Plan, site: Site, is_pipe: bool, own: list[Segment] | None = None) -> list[int]:
    """Indices of the segments that inspect a site: a pipe run's own; a fitting's over or round the feature.

    ``own``: the component's inspection segments, when the caller has them at hand.
    """
    if own is None:
        own = [s for s in plan.segments if s.component_id == site.component_id and s.kind in INSPECTION_KINDS]
    if is_pipe:
        return [s.index for s in own if s.feature_id == site.feature_id]
    near = [
        s for s in own if s.feature_id == site.feature_id or site.feature_id in plan.feature_of_pose[s.pose_start : s.pose_stop]
    ]
    return [s.index for s in (near or own)]


def _mm_s(v_m_s: float) -> str:
    return f"{v_m_s * 1000:.3g}"


def _where(r: FeatureResult) -> str:
    return f"the {r.worst_direction_deg:.0f}° {r.worst_geometry}" if r.worst_geometry else "the worst direction"


def _worst_leak_m(site: Site, result: FeatureResult) -> FloatArray:
    """Where the site's worst-case leak comes out ``(3,)``: the leak of the result's direction and geometry."""
    for leak, deg in zip(site.leaks, site.directions_deg, strict=True):
        if leak.geometry == result.worst_geometry and deg == result.worst_direction_deg:
            return np.asarray(leak.position_world_m, dtype=np.float64)
    return site.centre_world_m


def _segment_label(s: Segment, is_pipe: bool) -> str:
    if is_pipe:
        return f"{s.component_id} {s.feature_id}"
    return f"{s.component_id} {s.kind} round {s.feature_id}" if s.feature_id else f"{s.component_id} {s.kind} pass"


class _Repairer:
    """The loop's state: the plan as planned, its sites, the edits so far, the latest result of every site."""

    def __init__(
        self,
        plan: Plan,
        layout: Layout,
        world: WorldLayout,
        catalog: FeatureCatalog,
        options: PlanOptions,
        evaluator: SiteEvaluator | None = None,
        switchable: frozenset[str] = frozenset(),
    ) -> None:
        self.plan = plan
        self.options = options
        self.sensor = sensor_from(catalog, plan.sensor)
        self.evaluator = evaluator or SiteEvaluator(
            self.sensor,
            VerifyOptions(options.required_margin, options.n_directions, options.repetitions, options.seed, baseline=False),
        )
        self.switchable = switchable
        """Fittings in ``auto`` mode whose straight pass may become the rules' loop alternative."""
        self.switch: dict[str, tuple[Key, FeatureResult, FeatureResult]] = {}
        """Fitting -> the site that asked for loops, its result as planned and at the floor."""
        self.sites = [s for c in layout.components for s in sites_of(c.id, world, options)]
        self.pipes = {p.id for p in layout.pipes}
        self.axes = probe_axes(plan)
        ranges = inspection_ranges(plan)
        self.range_of = {
            self.key(s): ranges.get(
                (s.component_id, s.feature_id) if s.component_id in self.pipes else (s.component_id, None), (0, 0)
            )
            for s in self.sites
        }
        self.own: dict[str, list[Segment]] = {}
        for seg in plan.segments:
            if seg.component_id is not None and seg.kind in INSPECTION_KINDS:
                self.own.setdefault(seg.component_id, []).append(seg)
        self.edits = PlanEdits()
        self.results: dict[Key, FeatureResult] = {}
        self.first_failure: dict[Key, FeatureResult] = {}
        self.changed_by: dict[int, Key] = {}
        """Segment -> the site whose repair slowed it first."""
        self.dwell_by: dict[int, Key] = {}
        """Pose a dwell follows -> the site it is held for."""
        self.gave_up: dict[Key, str] = {}
        self.floor_m_s = options.speed_floor_m_s
        self.max_dwell_s = options.repair_max_dwell_s if options.repair_max_dwell_s is not None else 3.0 * self.sensor.t90_s
        self.target = options.required_margin * (1.0 + TARGET_SLACK)

    @staticmethod
    def key(site: Site) -> Key:
        return (site.component_id, site.feature_id)

    def evaluate(self, site: Site, edits: PlanEdits) -> FeatureResult:
        lo, hi = self.range_of[self.key(site)]
        if hi <= lo:
            return self.evaluator.evaluate(site, np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)))
        src, _, _, dt = edited_poses(self.plan, lo, hi, edits)
        return self.evaluator.evaluate(site, self.plan.positions_world_m[src], np.cumsum(dt), self.axes[src])

    def speed(self, segment: int, edits: PlanEdits | None = None) -> float:
        return (edits or self.edits).speed_m_s.get(segment, self.plan.segments[segment].v_max_m_s)

    def failing(self) -> list[Site]:
        req = self.options.required_margin
        return [s for s in self.sites if self.results[self.key(s)].worst_sm_kons < req and self.key(s) not in self.gave_up]

    def groups(self, failing: list[Site]) -> list[tuple[list[Site], list[int]]]:
        """Failing sites joined where they share an inspecting segment, with the union of their segments.

        A fitting's sites are also joined with each other: each is evaluated over all of
        the fitting's inspection poses, so slowing one loop moves its neighbours' margins,
        and repaired one by one they can keep undoing each other until the rounds run out.
        """
        groups: list[tuple[list[Site], set[int], set[str]]] = []
        for site in failing:
            own = self.own.get(site.component_id, [])
            segs = set(inspecting_segments(self.plan, site, site.component_id in self.pipes, own))
            fittings = set() if site.component_id in self.pipes else {site.component_id}
            joined = [g for g in groups if g[1] & segs or g[2] & fittings]
            for g in joined:
                groups.remove(g)
            groups.append(
                (
                    [*(s for g in joined for s in g[0]), site],
                    segs.union(*(g[1] for g in joined)),
                    fittings.union(*(g[2] for g in joined)),
                )
            )
        return [(sites, sorted(segs)) for sites, segs, _ in groups]

    def repair_group(self, sites: list[Site], segments: list[int]) -> str:
        """Slow the group's segments, else ask for loops or add dwells; returns 'slowed', 'switch', 'dwell' or 'gave_up'."""
        if not segments:
            for s in sites:
                self.gave_up[self.key(s)] = "it has no inspecting segment (not reachable), so there is nothing to slow down"
            return "gave_up"

        def worst(edits: PlanEdits) -> float:
            return min(self.evaluate(s, edits).worst_sm_kons for s in sites)

        v_now = max(self.speed(k) for k in segments)
        if v_now > self.floor_m_s:
            thr = self.sensor.threshold_ppm
            v, margin = max_speed_for_margin(
                lambda v: thr * worst(self.edits.with_speed(segments, v, self.speed)),
                thr,
                self.target,
                self.floor_m_s,
                max(self.floor_m_s, v_now - SPEED_TOL_M_S),
                SPEED_TOL_M_S,
            )
            if margin >= self.target:
                # In 0.1 mm/s steps where that still clears (the margin is not strictly monotone in speed).
                v_round = max(self.floor_m_s, float(np.floor(v * 1e4)) / 1e4)
                if v_round < v and worst(self.edits.with_speed(segments, v_round, self.speed)) >= self.target:
                    v = v_round
            else:
                v = self.floor_m_s
        else:
            v, margin = self.floor_m_s, worst(self.edits.with_speed(segments, self.floor_m_s, self.speed))
        trial = self.edits.with_speed(segments, v, self.speed)
        if margin >= self.target:
            self._mark(segments, sites)
            self.edits = trial
            return "slowed"
        # Even the floor is not enough. A horizontal fitting's straight pass has the rules' loop alternative:
        # re-plan it with loops (the table's rationale: the loop is for what the straight pass cannot cover).
        switch = {self.plan.segments[k].component_id for k in segments if self._may_switch(self.plan.segments[k])}
        if switch:
            for cid in sorted(c for c in switch if c is not None):
                site = next(s for s in sites if s.component_id == cid)
                self.switch.setdefault(cid, (self.key(site), self.results[self.key(site)], self.evaluate(site, trial)))
            return "switch"
        # Hold still at the pose nearest the worst leak of each site that still fails. The dwells
        # are booked only once the whole group is repaired: a later site that gives up drops them.
        dwells: dict[int, Key] = {}
        for site in sites:
            at_floor = self.evaluate(site, trial)
            if at_floor.worst_sm_kons >= self.target:
                continue
            pose = self._nearest_pose(_worst_leak_m(site, at_floor), segments)
            hold = self._least_hold(site, trial, pose)
            if hold is None:
                best = self.evaluate(site, trial.with_dwell(pose, self.max_dwell_s)).worst_sm_kons
                self.gave_up[self.key(site)] = (
                    f"even at the floor of {_mm_s(self.floor_m_s)} mm/s with a {self.max_dwell_s:.0f} s dwell it reaches only {best:.2f}"
                )
                for s in sites:
                    self.gave_up.setdefault(self.key(s), "it shares its segments with a feature that cannot be repaired")
                self._revert(segments)
                return "gave_up"
            trial = trial.with_dwell(pose, hold)
            dwells.setdefault(pose, self.key(site))
        for pose, key in dwells.items():
            self.dwell_by.setdefault(pose, key)
        self._mark(segments, sites)
        self.edits = trial
        return "dwell"

    def _may_switch(self, s: Segment) -> bool:
        if s.kind != "straight" or s.topology is None or s.component_id not in self.switchable:
            return False
        rule = TOPOLOGY_RULES[s.topology]
        return any(path in ("loop", "plunging") for path, _, _ in rule.alternatives)

    def _revert(self, segments: list[int]) -> None:
        """The group keeps the planner's speeds: earlier rounds' changes to its segments are undone."""
        for k in segments:
            self.edits.speed_m_s.pop(k, None)
            self.changed_by.pop(k, None)
            seg = self.plan.segments[k]
            for pose in [p for p in self.edits.dwell_s if seg.pose_start <= p < seg.pose_stop]:
                del self.edits.dwell_s[pose]
                self.dwell_by.pop(pose, None)

    def _mark(self, segments: list[int], sites: list[Site]) -> None:
        for k in segments:
            self.changed_by.setdefault(k, self.key(sites[0]))

    def _nearest_pose(self, point_m: FloatArray, segments: list[int]) -> int:
        """The planned pose of these segments nearest ``point_m`` ``(3,)``."""
        idx = np.concatenate([np.arange(self.plan.segments[k].pose_start, self.plan.segments[k].pose_stop) for k in segments])
        d = np.linalg.norm(self.plan.positions_world_m[idx] - point_m, axis=1)
        return int(idx[int(np.argmin(d))])

    def _least_hold(self, site: Site, edits: PlanEdits, pose: int) -> float | None:
        """Shortest dwell (s, in steps of :data:`DWELL_TOL_S`) after ``pose`` that lifts the site to the target, or None.

        Bisection on the steps; the hold returned is one that was simulated and cleared.
        """
        base = edits.dwell_s.get(pose, 0.0)

        def ok(steps: int) -> bool:
            return self.evaluate(site, edits.with_dwell(pose, base + steps * DWELL_TOL_S)).worst_sm_kons >= self.target

        lo, hi = 0, max(1, int(np.ceil(self.max_dwell_s / DWELL_TOL_S)))
        if not ok(hi):
            return None
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (lo, mid) if ok(mid) else (mid, hi)
        return base + hi * DWELL_TOL_S

    def notes(self) -> list[str]:
        """Why each repaired segment is slower than planned, where each dwell is, which features stay below."""
        req = self.options.required_margin
        out = []
        for k, key in sorted(self.changed_by.items()):
            s = self.plan.segments[k]
            if self.speed(k) >= s.v_max_m_s:
                continue  # already at the floor: its dwell says the rest
            first, now = self.first_failure[key], self.results[key]
            pipe = key[0] in self.pipes
            at = _where(first) if pipe else f"{key[1]}'s {_where(first)[4:]}"
            out.append(
                f"{_segment_label(s, pipe)}: {_mm_s(s.v_max_m_s)} → {_mm_s(self.speed(k))} mm/s to reach SM_kons ≥ {req:g} "
                f"at {at} ({first.worst_sm_kons:.2f} → {now.worst_sm_kons:.2f})"
            )
        for pose, key in sorted(self.dwell_by.items()):
            first, now = self.first_failure[key], self.results[key]
            p_mm = ", ".join(f"{x * 1000:.0f}" for x in self.plan.positions_world_m[pose])
            v = self.speed(int(self.plan.segment_of_pose[pose]))
            out.append(
                f"{key[0]} {key[1]}: {self.edits.dwell_s[pose]:.2f} s dwell at ({p_mm}) mm, the pose nearest the leak, "
                f"as {_mm_s(v)} mm/s alone is not enough for SM_kons ≥ {req:g} at {_where(first)} "
                f"({first.worst_sm_kons:.2f} → {now.worst_sm_kons:.2f})"
            )
        for key, why in self.gave_up.items():
            first = self.first_failure.get(key, self.results[key])
            out.append(
                f"{key[0]} {key[1]}: SM_kons {first.worst_sm_kons:.2f} < {req:g} at {_where(first)} cannot be repaired: {why}; "
                "it keeps the planned speed and the plan is NOT VERIFIED there"
            )
        return out


def _with_loops(layout_data: dict[str, object], fittings: set[str]) -> LayoutFile:
    """The layout with these fittings' mode set to ``plunging`` (loops round every sealing circle)."""
    data = copy.deepcopy(layout_data)
    components = data["components"]
    assert isinstance(components, list)
    for c in components:
        if c["id"] in fittings:
            c.setdefault("attributes", {})["mode"] = "plunging"
    return LayoutFile.model_validate(data)


def repair_plan(
    plan: Plan,
    layout: Layout,
    world: WorldLayout,
    catalog: FeatureCatalog,
    options: PlanOptions,
    progress: Callable[[str], None] = lambda _: None,
) -> RepairResult:
    """Verify ``plan`` and repair what misses the margin, at most ``options.repair_rounds`` rounds.

    A fitting in ``auto`` mode whose straight pass misses the margin even at the floor
    is planned again with loops (the plan keeps the user's layout), and the loop
    carries on with that plan; the evaluator's cache keeps what did not change.
    """
    req = options.required_margin
    switchable = (
        frozenset(f.id for f in layout.fittings if f.attributes.mode == "auto") if plan.layout is not None else frozenset()
    )
    evaluator: SiteEvaluator | None = None
    before: dict[Key, float] | None = None
    switch_notes: list[str] = []
    current, rounds = plan, 0
    while True:
        r = _Repairer(current, layout, world, catalog, options, evaluator, switchable)
        evaluator = r.evaluator
        t0 = time.perf_counter()
        r.results = {r.key(s): r.evaluate(s, r.edits) for s in r.sites}
        before = before if before is not None else {k: v.worst_sm_kons for k, v in r.results.items()}
        failing = r.failing()
        progress(
            f"repair: verified {len(r.sites)} sites in {time.perf_counter() - t0:.1f} s, {len(failing)} below SM_kons {req:g}"
        )
        while failing and rounds < options.repair_rounds and not r.switch:
            rounds += 1
            t1 = time.perf_counter()
            for s in failing:
                r.first_failure.setdefault(r.key(s), r.results[r.key(s)])
            names = ", ".join(f"{s.component_id} {s.feature_id} {r.results[r.key(s)].worst_sm_kons:.2f}" for s in failing[:6])
            names += " ..." if len(failing) > 6 else ""
            done = [r.repair_group(sites, segs) for sites, segs in r.groups(failing)]
            touched = {s.component_id for s in failing}
            for s in r.sites:
                if s.component_id in touched:
                    r.results[r.key(s)] = r.evaluate(s, r.edits)
            failing = r.failing()
            progress(
                f"repair round {rounds}: {names} -> {done.count('slowed')} slowed, "
                f"{done.count('dwell')} with a dwell, {done.count('switch')} to loops, {done.count('gave_up')} not repairable; "
                f"{len(failing)} left to repair, {time.perf_counter() - t1:.1f} s"
            )
        if not r.switch or plan.layout is None:
            break
        t2 = time.perf_counter()
        layout, world = prepare(_with_loops(plan.layout, set(r.switch)), catalog)
        current = plan_world(layout, world, catalog, options, layout_data=plan.layout)
        switchable = switchable - set(r.switch)
        for cid, (key, first, at_floor) in sorted(r.switch.items()):
            switch_notes.append(
                f"{cid}: straight pass → plunging loops, the rules' alternative for a horizontal fitting, as even "
                f"{_mm_s(r.floor_m_s)} mm/s reaches only {at_floor.worst_sm_kons:.2f} < {req:g} at {key[1]}'s {_where(first)[4:]} "
                f"(planned {first.worst_sm_kons:.2f})"
            )
        progress(f"repair: {', '.join(sorted(r.switch))} re-planned with loops in {time.perf_counter() - t2:.1f} s")
    notes = switch_notes + r.notes()
    if failing:
        left = ", ".join(f"{s.component_id} {s.feature_id}" for s in failing[:10])
        notes.append(
            f"repair: {len(failing)} feature(s) still below SM_kons {req:g} after {rounds} round(s): {left}; the plan is NOT VERIFIED"
        )
    changed = current is not plan or notes or r.edits.speed_m_s or r.edits.dwell_s
    out = apply_edits(current, r.edits, notes) if changed else plan
    verified = all(v.worst_sm_kons >= req for v in r.results.values())
    if rounds:
        d0, d1 = plan.totals()["duration_s"], out.totals()["duration_s"]
        progress(f"repair: {'VERIFIED' if verified else 'NOT VERIFIED'} after {rounds} round(s); duration {d0:.1f} → {d1:.1f} s")
    return RepairResult(out, verified, rounds, before, {k: v.worst_sm_kons for k, v in r.results.items()}, notes)

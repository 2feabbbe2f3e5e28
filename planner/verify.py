"""Verification: does the planned trajectory detect the smallest specified leak at every site?

The guarantee no existing procedure gives (paper Sec. disc:unknown): the plan is
simulated against the worst-case leak ensemble (:mod:`planner.leak_ensemble`) — every
sealing circle and every pipe run, every geometry that applies there, outflow
directions all round, at the minimum specified rate — with the plan's own timing
and probe axes and the sensor's delay and lag. For each site it reports the worst
SM_kons over the ensemble, the direction where it occurs, and the detection
probability there; the plan is ``verified`` only if every site clears the
required margin.

The same ensemble is run against the straight-only scan an operator would make
without SniffPath at the plan's speeds (paper Sec. disc:practice), so the report
shows the safety gap on the user's own layout.

Identical local configurations (a fitting type at the same orientation with the
same poses round it, a straight run of the same tube) are simulated once: results
are cached by a key of the poses and leaks relative to the site, rounded to 0.1 mm.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.catalog import FeatureCatalog
from planner.collector import collector_paused
from planner.layout import LayoutFile
from planner.leak_ensemble import Site, site_key
from planner.pipeline import PlanOptions, plan_world, prepare, sensor_from, sites_of, straight_only
from planner.plan import Plan, pose_steps
from rules.margin import sm_kons
from simulator.ensemble import detection_rate, ensemble_peaks
from simulator.sensor import SensorProfile
from sniffpath.conventions import PROBE_AXIS_PROBE, FloatArray, matrix_from_quat_wxyz

LEAVE_M = 10.0
"""How far the probe is taken after a component's last pose: out of every field (they reach ~0.2 m)."""

LOOKUP = "direct"
"""Field evaluation for verification; measured here the direct puff sums beat the lazily filled grid on sparse paths."""


@dataclass(frozen=True)
class VerifyOptions:
    required_margin: float = 1.0
    n_directions: int = 8
    repetitions: int = 5
    seed: int = 0
    k_sigma: float = 1.0
    baseline: bool = True


@dataclass(frozen=True)
class FeatureResult:
    component_id: str
    feature_id: str
    worst_sm_kons: float
    worst_direction_deg: float
    worst_geometry: str
    detection_probability: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "component_id": self.component_id,
            "feature_id": self.feature_id,
            "worst_sm_kons": round(self.worst_sm_kons, 4),
            "worst_direction_deg": self.worst_direction_deg,
            "worst_geometry": self.worst_geometry,
            "detection_probability": round(self.detection_probability, 4),
        }


@dataclass
class Verdict:
    verified: bool
    features: list[FeatureResult]

    def to_dict(self) -> dict[str, Any]:
        return {"verified": self.verified, "features": [f.to_dict() for f in self.features]}


@dataclass
class VerificationReport:
    plan: Verdict
    baseline_straight: Verdict | None
    sensor: str
    min_rate_mln_min: float
    required_margin: float
    stats: dict[str, float] = field(default_factory=dict)

    @property
    def verified(self) -> bool:
        return self.plan.verified

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "verified": self.plan.verified,
            "sensor": self.sensor,
            "min_rate_mln_min": self.min_rate_mln_min,
            "required_sm_kons": self.required_margin,
            "features": [f.to_dict() for f in self.plan.features],
        }
        if self.baseline_straight is not None:
            out["baseline_straight"] = self.baseline_straight.to_dict()
        return out


class SiteEvaluator:
    """Runs a site's leak ensemble against the poses near it, with a geometric cache."""

    def __init__(self, sensor: SensorProfile, options: VerifyOptions) -> None:
        self.sensor = sensor
        self.options = options
        self.cache: dict[str, tuple[float, int, float]] = {}
        self.simulated = 0
        self.lookups = 0

    def evaluate(self, site: Site, positions: FloatArray, t_s: FloatArray, axes: FloatArray) -> FeatureResult:
        """Simulate the site's ensemble over the given poses (the component's own inspection, in order).

        After the last pose the probe is taken out of the field at once, so the
        sensor finishes registering on clean air: what the inspection of this
        component itself registers, and nothing a later pass might add.
        """
        self.lookups += 1
        if len(positions) < 2:
            return self._result(site, (0.0, 0, 0.0))
        leave = positions[-1] + np.array([0.0, 0.0, LEAVE_M])
        pos = np.vstack([positions, leave])
        t = np.r_[t_s - t_s[0], t_s[-1] - t_s[0] + 1e-3]
        ax = np.vstack([axes, axes[-1:]])
        key = self._key(site, pos, t, ax)
        hit = self.cache.get(key)
        if hit is None:
            self.simulated += 1
            peaks = ensemble_peaks(
                pos,
                t,
                list(site.leaks),
                self.sensor,
                self.options.repetitions,
                self.options.seed,
                probe_axes_world=ax,
                lookup=LOOKUP,
            )
            margins = np.array([sm_kons(row, self.sensor.threshold_ppm, self.options.k_sigma) for row in peaks])
            worst = int(np.argmin(margins))
            hit = (float(margins[worst]), worst, float(detection_rate(peaks[worst : worst + 1], self.sensor.threshold_ppm)[0]))
            self.cache[key] = hit
        return self._result(site, hit)

    def _key(self, site: Site, pos: FloatArray, t: FloatArray, ax: FloatArray) -> str:
        return site_key(site, pos, t, ax)

    def _result(self, site: Site, hit: tuple[float, int, float]) -> FeatureResult:
        margin, worst, prob = hit
        return FeatureResult(
            component_id=site.component_id,
            feature_id=site.feature_id,
            worst_sm_kons=margin,
            worst_direction_deg=site.directions_deg[worst] if site.directions_deg else 0.0,
            worst_geometry=site.leaks[worst].geometry if site.leaks else "",
            detection_probability=prob,
        )


def probe_axes(plan: Plan) -> FloatArray:
    if plan.n_poses == 0:
        return np.zeros((0, 3))
    R = matrix_from_quat_wxyz(plan.wxyz)
    return np.asarray(R @ PROBE_AXIS_PROBE, dtype=np.float64)


def inspection_ranges(plan: Plan) -> dict[tuple[str, str | None], tuple[int, int]]:
    """Pose range ``[start, stop)`` of each component's inspection, and of each pipe run's segment.

    A fitting's range runs from its first to its last inspection pose, transits
    between its own loops included; a pipe run's range is its own segment(s).
    """
    ranges: dict[tuple[str, str | None], tuple[int, int]] = {}

    def widen(key: tuple[str, str | None], a: int, b: int) -> None:
        lo, hi = ranges.get(key, (a, b))
        ranges[key] = (min(lo, a), max(hi, b))

    for s in plan.segments:
        if s.component_id is None or s.pose_stop <= s.pose_start:
            continue
        widen((s.component_id, None), s.pose_start, s.pose_stop)
        if s.feature_id is not None:
            widen((s.component_id, s.feature_id), s.pose_start, s.pose_stop)
    return ranges


def _verdict(plan: Plan, sites: list[Site], pipes: set[str], evaluator: SiteEvaluator, required: float) -> Verdict:
    """Each site is credited with what its own component's inspection registers (conservative, and cacheable)."""
    axes = probe_axes(plan)
    ranges = inspection_ranges(plan)
    results = []
    for site in sites:
        key = (site.component_id, site.feature_id) if site.component_id in pipes else (site.component_id, None)
        lo, hi = ranges.get(key, (0, 0))
        results.append(evaluator.evaluate(site, plan.positions_world_m[lo:hi], plan.t_s[lo:hi], axes[lo:hi]))
    return Verdict(all(r.worst_sm_kons >= required for r in results), results)


@collector_paused()
def verify_plan(
    plan: Plan,
    catalog: FeatureCatalog,
    options: VerifyOptions | None = None,
    progress: Callable[[str], None] = lambda _: None,
) -> VerificationReport:
    """Simulate a plan against the worst-case leak ensemble and the straight-only baseline."""
    options = options or VerifyOptions()
    if plan.layout is None:
        from planner.errors import InputError, Problem

        raise InputError([Problem("layout", "the plan holds no layout; plan it again with this version of SniffPath")])
    layout_file = LayoutFile.model_validate(plan.layout)
    sensor = sensor_from(catalog, plan.sensor)
    layout, world = prepare(layout_file, catalog)
    plan_options = PlanOptions(
        sensor=plan.sensor, min_rate_mln_min=plan.min_rate_mln_min, strategy=plan.strategy, n_directions=options.n_directions
    )
    t0 = time.perf_counter()
    sites = [s for c in layout.components for s in sites_of(c.id, world, plan_options)]
    evaluator = SiteEvaluator(sensor, options)
    pipes = {p.id for p in layout.pipes}
    verdict = _verdict(plan, sites, pipes, evaluator, options.required_margin)
    t1 = time.perf_counter()
    progress(f"verify: {len(sites)} sites, {evaluator.simulated} distinct configurations simulated in {t1 - t0:.1f} s")
    baseline = None
    if options.baseline:
        straight = straight_only(layout_file)
        b_layout, b_world = prepare(straight, catalog)
        b_plan = plan_world(b_layout, b_world, catalog, plan_options)
        _match_speeds(b_plan, plan)
        baseline = _verdict(b_plan, sites, pipes, evaluator, options.required_margin)
        progress(f"baseline straight scan: simulated in {time.perf_counter() - t1:.1f} s")
    return VerificationReport(
        plan=verdict,
        baseline_straight=baseline,
        sensor=plan.sensor,
        min_rate_mln_min=plan.min_rate_mln_min,
        required_margin=options.required_margin,
        stats={"sites": float(len(sites)), "simulated": float(evaluator.simulated), "seconds": time.perf_counter() - t0},
    )


def _match_speeds(baseline: Plan, plan: Plan) -> None:
    """Run the baseline at the plan's speed limit for each component (the fastest the plan allows there)."""
    limit: dict[str, float] = {}
    for s in plan.segments:
        if s.component_id is not None and s.kind != "dwell":
            limit[s.component_id] = max(limit.get(s.component_id, 0.0), s.v_max_m_s)
    v = baseline.v_m_s.copy()
    for s in baseline.segments:
        if s.component_id is not None and s.component_id in limit and s.kind != "dwell":
            v[s.pose_start : s.pose_stop] = limit[s.component_id]
    _, dt = pose_steps(baseline.positions_world_m, v, np.r_[0.0, np.diff(baseline.t_s)])
    baseline.v_m_s = v
    baseline.t_s = np.cumsum(dt)


def verify_layout(
    layout_file: LayoutFile,
    catalog: FeatureCatalog,
    plan_options: PlanOptions,
    options: VerifyOptions | None = None,
    progress: Callable[[str], None] = lambda _: None,
) -> tuple[Plan, VerificationReport]:
    from planner.pipeline import plan_layout

    plan = plan_layout(layout_file, catalog, plan_options, progress)
    return plan, verify_plan(plan, catalog, options, progress)

"""Admissible speed of every inspection segment (paper Sec. rules:kinematic, rules:model).

For the XXS-H2 cell the rule table's speeds apply directly. For any other
instrument the table's speeds do not transfer; the segment's speed is the largest
at which the reduction model, run over the simulated field along that very segment
for its worst-case leak, still clears the required margin — capped by the table.
Where that speed would fall below a floor, the segment runs at the floor and a dwell
is held at the pose where the worst case reads highest.

Segments that are the same shape round the same kind of site give the same answer,
so results are cached by a geometric key (poses relative to the site, rounded).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.generation import PathSegment
from planner.leak_ensemble import Site, site_key
from planner.plan import pose_steps
from rules.table import TABLE_SENSOR, TOPOLOGY_RULES
from rules.velocity import dwell_time_for_margin, max_speed_for_margin
from simulator.ensemble import ensemble_peaks, reach_m
from simulator.fields import AnalyticLeakField
from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray

SLOWEST_VALIDATED_M_S = 0.01
"""The slowest speed of the study's passes (10 mm/s): the limit of a forced path the table does not admit."""


def table_speed_for(segment: PathSegment) -> float:
    """The rule table's XXS-H2 speed for the segment's topology and path kind."""
    rule = TOPOLOGY_RULES[segment.topology]
    loops = {"plunging", "loop"}
    for path, _probe, v in ((rule.preferred_path, rule.probe_orientation, rule.v_max_m_s), *rule.alternatives):
        if path == segment.kind or (path in loops and segment.kind in loops):
            return v
    return SLOWEST_VALIDATED_M_S


@dataclass(frozen=True)
class SpeedDesign:
    v_m_s: float
    margin: float | None
    """Worst-case SM-like margin (peak / threshold) reached, None when the table was used as is."""
    dwell_pose: int | None = None
    dwell_s: float = 0.0


def _timed(positions_m: FloatArray, v_m_s: float) -> FloatArray:
    """Arrival times ``(N,)`` of poses ``(N, 3)`` run at one speed."""
    n = len(positions_m)
    return np.cumsum(pose_steps(positions_m, np.full(n, v_m_s), np.zeros(n))[1])


def _key(segment: PathSegment, site: Site, sensor: SensorProfile, margin: float) -> str:
    return site_key(site, segment.positions_m, segment.pointing, f"{sensor}|{margin:.6g}")


class SpeedDesigner:
    """Designs segment speeds for one sensor; caches by geometry."""

    def __init__(
        self,
        sensor: SensorProfile,
        required_margin: float,
        floor_m_s: float,
        repetitions: int = 5,
        seed: int = 0,
        k_sigma: float = 1.0,
    ) -> None:
        self.sensor = sensor
        self.required_margin = required_margin
        self.floor_m_s = floor_m_s
        self.repetitions = repetitions
        self.seed = seed
        self.k_sigma = k_sigma
        self.cache: dict[str, SpeedDesign] = {}

    def design(self, segment: PathSegment, sites: Sequence[Site]) -> SpeedDesign:
        cap = table_speed_for(segment)
        if self.sensor.name == TABLE_SENSOR or not sites:
            return SpeedDesign(cap, None)
        designs = [self._design_for_site(segment, site, cap) for site in sites]
        # The segment must serve its hardest site.
        return min(designs, key=lambda d: (d.v_m_s, -d.dwell_s))

    def _design_for_site(self, segment: PathSegment, site: Site, cap: float) -> SpeedDesign:
        key = _key(segment, site, self.sensor, self.required_margin) + f"{cap:.6g}"
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        reach = reach_m(site.leaks[0], self.sensor)
        near = np.linalg.norm(segment.positions_m - site.centre_world_m, axis=1) < reach
        if not near.any():
            out = SpeedDesign(cap, None)
            self.cache[key] = out
            return out
        lo, hi = int(np.argmax(near)), len(near) - int(np.argmax(near[::-1]))
        pos = segment.positions_m[lo:hi]
        axes = segment.pointing[lo:hi]

        def worst_peak(v: float) -> float:
            if len(pos) < 2:
                return 0.0
            peaks = ensemble_peaks(
                pos,
                _timed(pos, v),
                list(site.leaks),
                self.sensor,
                self.repetitions,
                self.seed,
                probe_axes_world=axes,
                lookup="direct",
            )
            conservative = peaks.mean(axis=1) - self.k_sigma * peaks.std(axis=1, ddof=1 if peaks.shape[1] > 1 else 0)
            return float(conservative.min())

        v, margin = max_speed_for_margin(
            worst_peak, self.sensor.threshold_ppm, self.required_margin, self.floor_m_s, max(cap, self.floor_m_s)
        )
        out = SpeedDesign(min(v, cap), margin)
        if margin < self.required_margin:
            # Too slow a sensor for any acceptable speed here: hold still where the worst case reads highest.
            static = np.array([AnalyticLeakField(leak, self.sensor).concentration(pos) for leak in site.leaks])
            worst = static.min(axis=0)
            k = int(np.argmax(worst))
            dwell = dwell_time_for_margin(float(worst[k]), self.sensor, self.sensor.threshold_ppm, self.required_margin)
            out = SpeedDesign(
                self.floor_m_s, margin, dwell_pose=lo + k, dwell_s=float(dwell) if dwell is not None else float("nan")
            )
        self.cache[key] = out
        return out

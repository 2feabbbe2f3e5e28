"""Stage 3's last step and stage 4: order a component's segments, then link components by transits.

Within a component the segments are few (a pipe's runs, a fitting's loops), so a
greedy pass from the entry point plus pairwise swaps (a small local search) orders
them; open segments may run either way, a loop may start at any of its poses.

Between segments and components the probe moves in transit. A transit is checked
for collision of the probe rod along the whole move, not only at its ends; when the
straight move is blocked the probe backs off along its handle direction, crosses
at that clearance and comes down again, with growing clearance until it is free.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.collision import ObstacleIndex, ProbeBody
from planner.generation import PathSegment
from sniffpath.conventions import UP_WORLD, FloatArray


def _end_cost(here: FloatArray, seg: PathSegment) -> tuple[float, PathSegment]:
    """The cheapest way to enter ``seg`` from ``here``: the segment oriented or rotated for it."""
    if seg.closed:
        k = int(np.argmin(np.linalg.norm(seg.positions_m - here, axis=1)))
        return float(np.linalg.norm(seg.positions_m[k] - here)), seg.rotated(k)
    d0 = float(np.linalg.norm(seg.positions_m[0] - here))
    d1 = float(np.linalg.norm(seg.positions_m[-1] - here))
    return (d0, seg) if d0 <= d1 else (d1, seg.reversed())


def _sequence_cost(here: FloatArray, segs: list[PathSegment]) -> tuple[float, list[PathSegment]]:
    total = 0.0
    out = []
    for s in segs:
        c, oriented = _end_cost(here, s)
        total += c
        out.append(oriented)
        here = oriented.positions_m[-1]
    return total, out


def order_segments(entry_m: FloatArray, segments: list[PathSegment]) -> list[PathSegment]:
    """Order and orient a component's segments for the shortest transit from ``entry_m``."""
    if len(segments) <= 1:
        return [_end_cost(entry_m, s)[1] for s in segments]
    remaining = list(segments)
    seq: list[PathSegment] = []
    here = entry_m
    while remaining:
        costs = [_end_cost(here, s)[0] for s in remaining]
        k = int(np.argmin(costs))
        seq.append(remaining.pop(k))
        here = _end_cost(here if len(seq) == 1 else seq[-2].positions_m[-1], seq[-1])[1].positions_m[-1]
    best_cost, best = _sequence_cost(entry_m, seq)
    improved = True
    while improved:
        improved = False
        for i in range(len(seq)):
            for j in range(i + 1, len(seq)):
                trial = seq[:]
                trial[i], trial[j] = trial[j], trial[i]
                cost, oriented = _sequence_cost(entry_m, trial)
                if cost < best_cost - 1e-12:
                    seq, best_cost, best = trial, cost, oriented
                    improved = True
    return best


@dataclass(frozen=True)
class TransitOptions:
    step_m: float = 0.005
    """Spacing at which a move is checked for collision."""
    clearances_m: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2)
    """Back-off distances tried, in order, when the straight move is blocked."""


def _interpolate(a: FloatArray, b: FloatArray, da: FloatArray, db: FloatArray, step_m: float) -> tuple[FloatArray, FloatArray]:
    """Points ``(K, 3)`` and pointing directions ``(K, 3)`` along a straight move (directions blended)."""
    n = max(2, int(np.ceil(float(np.linalg.norm(b - a)) / step_m)) + 1)
    s = np.linspace(0.0, 1.0, n)[:, None]
    p = a + s * (b - a)
    d = (1 - s) * da + s * db
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    # Opposite directions blend through zero: fall back to the start direction there.
    d = np.where(norm > 1e-6, d / np.where(norm > 1e-6, norm, 1.0), da)
    return p, d


def _move_clear(
    a: FloatArray, b: FloatArray, da: FloatArray, db: FloatArray, obstacles: ObstacleIndex, probe: ProbeBody, step_m: float
) -> bool:
    p, d = _interpolate(a, b, da, db, step_m)
    return not bool(obstacles.rod_collides(p, -d, probe).any())


@dataclass
class Transit:
    """Waypoints of a transit move ``(K, 3)`` and their pointing directions ``(K, 3)``, ends included."""

    positions_m: FloatArray
    pointing: FloatArray
    clear: bool

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.positions_m, axis=0), axis=1).sum())


def straight_moves_clear(
    a: FloatArray, da: FloatArray, b: FloatArray, db: FloatArray, obstacles: ObstacleIndex, probe: ProbeBody, step_m: float
) -> np.ndarray:
    """For M straight moves (all ``(M, 3)``): whether the rod stays clear along each, in one batched query."""
    m = len(a)
    if m == 0:
        return np.zeros(0, dtype=bool)
    n = np.maximum(2, np.ceil(np.linalg.norm(b - a, axis=1) / step_m).astype(np.int64) + 1)
    move = np.repeat(np.arange(m), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    s = (k / (n[move] - 1))[:, None]
    p = a[move] + s * (b[move] - a[move])
    d = (1 - s) * da[move] + s * db[move]
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(norm > 1e-6, d / np.where(norm > 1e-6, norm, 1.0), da[move])
    hit = obstacles.rod_collides(p, -d, probe)
    return ~np.logical_or.reduceat(hit, np.r_[0, np.cumsum(n)[:-1]])


def plan_transit(
    a: FloatArray,
    da: FloatArray,
    b: FloatArray,
    db: FloatArray,
    obstacles: ObstacleIndex,
    probe: ProbeBody,
    options: TransitOptions,
    straight_clear: bool | None = None,
) -> Transit:
    """A collision-checked move from pose (a, da) to pose (b, db): straight, backed off, or round an obstacle.

    ``straight_clear`` passes in a batched check of the straight move. When the
    straight move is blocked, the probe backs off along its handle by a growing
    clearance, crosses there and comes down; failing that it detours sideways or
    over the top through a via point beside the move's middle.
    """
    if straight_clear is None:
        straight_clear = _move_clear(a, b, da, db, obstacles, probe, options.step_m)
    if straight_clear:
        return Transit(np.stack([a, b]), np.stack([da, db]), True)
    for h in options.clearances_m:
        a_up = a - da * h
        b_up = b - db * h
        legs = [(a, a_up, da, da), (a_up, b_up, da, db), (b_up, b, db, db)]
        if all(_move_clear(p, q, dp, dq, obstacles, probe, options.step_m) for p, q, dp, dq in legs):
            return Transit(np.stack([a, a_up, b_up, b]), np.stack([da, da, db, db]), True)
    back = options.clearances_m[0]
    a_up, b_up = a - da * back, b - db * back
    move = b_up - a_up
    side = np.cross(move, UP_WORLD)
    if np.linalg.norm(side) < 1e-9:
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    mid = 0.5 * (a_up + b_up)
    for h in options.clearances_m[1:]:
        for e in (UP_WORLD, side, -side):
            via = mid + e * h
            dv = da if float(np.dot(da, db)) > 0 else db
            legs = [(a, a_up, da, da), (a_up, via, da, dv), (via, b_up, dv, db), (b_up, b, db, db)]
            if all(_move_clear(p, q, dp, dq, obstacles, probe, options.step_m) for p, q, dp, dq in legs):
                return Transit(np.stack([a, a_up, via, b_up, b]), np.stack([da, da, dv, db, db]), True)
    back = options.clearances_m[0]
    a_up, b_up = a - da * back, b - db * back
    side = np.cross(b_up - a_up, UP_WORLD)
    if np.linalg.norm(side) < 1e-9:
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    mid = 0.5 * (a_up + b_up)
    dv = da if float(np.dot(da, db)) > 0 else db
    for h in options.clearances_m[1:]:
        for e in (UP_WORLD, side, -side):
            via = mid + e * h
            legs = [(a, a_up, da, da), (a_up, via, da, dv), (via, b_up, dv, db), (b_up, b, db, db)]
            if all(_move_clear(p, q, dp, dq, obstacles, probe, options.step_m) for p, q, dp, dq in legs):
                return Transit(np.stack([a, a_up, via, b_up, b]), np.stack([da, da, dv, db, db]), True)
    return Transit(np.stack([a, b]), np.stack([da, db]), False)

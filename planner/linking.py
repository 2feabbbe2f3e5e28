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
from rules.path_shapes import polyline_length_m
from sniffpath.conventions import UP_WORLD, FloatArray


def _entry(here: FloatArray, seg: PathSegment) -> tuple[float, int, FloatArray]:
    """Cost of entering ``seg`` from ``here``: (distance, entry pose index, exit point ``(3,)``).

    A loop is entered at its nearest pose and left there after one round; an open
    segment at its nearer end and left at the other.
    """
    if seg.closed:
        k = int(np.argmin(np.linalg.norm(seg.positions_m - here, axis=1)))
        return float(np.linalg.norm(seg.positions_m[k] - here)), k, seg.positions_m[k]
    d0 = float(np.linalg.norm(seg.positions_m[0] - here))
    d1 = float(np.linalg.norm(seg.positions_m[-1] - here))
    return (d0, 0, seg.positions_m[-1]) if d0 <= d1 else (d1, len(seg.positions_m) - 1, seg.positions_m[0])


def _sequence_cost(here: FloatArray, segs: list[PathSegment]) -> float:
    total = 0.0
    for s in segs:
        c, _, here = _entry(here, s)
        total += c
    return total


def _oriented(here: FloatArray, segs: list[PathSegment]) -> list[PathSegment]:
    out = []
    for s in segs:
        _, k, here = _entry(here, s)
        out.append(s.rotated(k) if s.closed else (s if k == 0 else s.reversed()))
    return out


def order_segments(entry_m: FloatArray, segments: list[PathSegment]) -> list[PathSegment]:
    """Order and orient a component's segments for the shortest transit from ``entry_m``.

    Greedy from the entry point, then pairwise swaps while they shorten the transit.
    """
    if len(segments) <= 1:
        return _oriented(entry_m, segments)
    remaining = list(segments)
    seq: list[PathSegment] = []
    here = entry_m
    while remaining:
        costs = [_entry(here, s) for s in remaining]
        k = int(np.argmin([c[0] for c in costs]))
        here = costs[k][2]
        seq.append(remaining.pop(k))
    best_cost = _sequence_cost(entry_m, seq)
    improved = True
    while improved:
        improved = False
        for i in range(len(seq)):
            for j in range(i + 1, len(seq)):
                trial = seq[:]
                trial[i], trial[j] = trial[j], trial[i]
                cost = _sequence_cost(entry_m, trial)
                if cost < best_cost - 1e-12:
                    seq, best_cost = trial, cost
                    improved = True
    return _oriented(entry_m, seq)


@dataclass(frozen=True)
class TransitOptions:
    step_m: float = 0.005
    """Spacing at which a move is checked for collision."""
    clearances_m: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2)
    """Back-off distances tried, in order, when the straight move is blocked."""


@dataclass
class Transit:
    """Waypoints of a transit move ``(K, 3)`` and their pointing directions ``(K, 3)``, ends included."""

    positions_m: FloatArray
    pointing: FloatArray
    clear: bool

    @property
    def length_m(self) -> float:
        return polyline_length_m(self.positions_m)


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


def _legs_clear(
    legs: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
    obstacles: ObstacleIndex,
    probe: ProbeBody,
    step_m: float,
    per: int,
) -> np.ndarray:
    """Check many moves made of ``per`` legs each (legs listed move by move) in one batch."""
    a, b, da, db = (np.array([leg[k] for leg in legs]).reshape(-1, 3) for k in range(4))
    ok = straight_moves_clear(a, da, b, db, obstacles, probe, step_m)
    return np.asarray(ok.reshape(-1, per).all(axis=1))


def plan_transits(
    a: FloatArray,
    da: FloatArray,
    b: FloatArray,
    db: FloatArray,
    obstacles: ObstacleIndex,
    probe: ProbeBody,
    options: TransitOptions,
) -> list[Transit]:
    """Collision-checked moves from poses (a, da) to (b, db), all ``(M, 3)``, checked in batches.

    Each move is straight if it can be; else the probe backs off along its handle by
    a growing clearance, crosses there and comes down; else it detours over the top
    or to either side through a via point beside the move's middle. A move with no
    clear way is kept straight and marked not clear.
    """
    m = len(a)
    out: list[Transit | None] = [None] * m
    clear = straight_moves_clear(a, da, b, db, obstacles, probe, options.step_m)
    for k in np.flatnonzero(clear).tolist():
        out[k] = Transit(np.stack([a[k], b[k]]), np.stack([da[k], db[k]]), True)
    pending = [int(i) for i in np.flatnonzero(~clear)]
    for h in options.clearances_m:
        if not pending:
            break
        legs = []
        for i in pending:
            au, bu = a[i] - da[i] * h, b[i] - db[i] * h
            legs += [(a[i], au, da[i], da[i]), (au, bu, da[i], db[i]), (bu, b[i], db[i], db[i])]
        ok = _legs_clear(legs, obstacles, probe, options.step_m, 3)
        for i, good in zip(pending, ok, strict=True):
            if good:
                out[i] = Transit(
                    np.stack([a[i], a[i] - da[i] * h, b[i] - db[i] * h, b[i]]), np.stack([da[i], da[i], db[i], db[i]]), True
                )
        pending = [i for i, good in zip(pending, ok, strict=True) if not good]
    back = options.clearances_m[0]
    for h in options.clearances_m[1:]:
        for side_sign in (0.0, 1.0, -1.0):
            if not pending:
                break
            legs = []
            vias = []
            for i in pending:
                au, bu = a[i] - da[i] * back, b[i] - db[i] * back
                side = np.cross(bu - au, UP_WORLD)
                side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1.0, 0.0, 0.0])
                e = UP_WORLD if side_sign == 0.0 else side_sign * side
                via = 0.5 * (au + bu) + e * h
                dv = da[i] if float(np.dot(da[i], db[i])) > 0 else db[i]
                vias.append((au, via, bu, dv))
                legs += [(a[i], au, da[i], da[i]), (au, via, da[i], dv), (via, bu, dv, db[i]), (bu, b[i], db[i], db[i])]
            ok = _legs_clear(legs, obstacles, probe, options.step_m, 4)
            for i, good, (au, via, bu, dv) in zip(pending, ok, vias, strict=True):
                if good:
                    out[i] = Transit(np.stack([a[i], au, via, bu, b[i]]), np.stack([da[i], da[i], dv, db[i], db[i]]), True)
            pending = [i for i, good in zip(pending, ok, strict=True) if not good]
    for i in pending:
        out[i] = Transit(np.stack([a[i], b[i]]), np.stack([da[i], db[i]]), False)
    return [t for t in out if t is not None]

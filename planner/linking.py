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

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.collision import ObstacleIndex, ProbeBody
from planner.generation import PathSegment
from rules.path_shapes import polyline_length_m
from sniffpath.conventions import UP_WORLD, FloatArray


class _Costs:
    """Entry costs of a component's few segments, in plain floats (numpy per 3-vector is slower here)."""

    def __init__(self, segments: list[PathSegment]) -> None:
        self.segments = segments
        self.ends = [(tuple(s.positions_m[0].tolist()), tuple(s.positions_m[-1].tolist())) for s in segments]

    def entry(self, here: tuple[float, ...], i: int) -> tuple[float, int, tuple[float, ...]]:
        """Cost of entering segment ``i`` from ``here``: (distance, entry pose index, exit point).

        A loop is entered at its nearest pose and left there after one round; an open
        segment at its nearer end and left at the other.
        """
        seg = self.segments[i]
        if seg.closed:
            d = seg.positions_m - np.asarray(here)
            d2 = np.einsum("ij,ij->i", d, d)
            k = int(np.argmin(d2))
            return math.sqrt(float(d2[k])), k, tuple(seg.positions_m[k].tolist())
        first, last = self.ends[i]
        d0, d1 = math.dist(here, first), math.dist(here, last)
        return (d0, 0, last) if d0 <= d1 else (d1, len(seg.positions_m) - 1, first)

    def sequence(self, here: tuple[float, ...], seq: list[int]) -> float:
        total = 0.0
        for i in seq:
            c, _, here = self.entry(here, i)
            total += c
        return total

    def oriented(self, here: tuple[float, ...], seq: list[int]) -> list[PathSegment]:
        out = []
        for i in seq:
            _, k, here = self.entry(here, i)
            s = self.segments[i]
            out.append(s.rotated(k) if s.closed else (s if k == 0 else s.reversed()))
        return out


def order_segments(entry_m: FloatArray, segments: list[PathSegment]) -> list[PathSegment]:
    """Order and orient a component's segments for the shortest transit from ``entry_m``.

    Greedy from the entry point, then pairwise swaps while they shorten the transit.
    """
    costs = _Costs(segments)
    start = tuple(np.asarray(entry_m, dtype=np.float64).tolist())
    if len(segments) <= 1:
        return costs.oriented(start, list(range(len(segments))))
    remaining = list(range(len(segments)))
    seq: list[int] = []
    here = start
    while remaining:
        options = [costs.entry(here, i) for i in remaining]
        k = min(range(len(options)), key=lambda j: options[j][0])
        here = options[k][2]
        seq.append(remaining.pop(k))
    best_cost = costs.sequence(start, seq)
    improved = True
    while improved:
        improved = False
        for i in range(len(seq)):
            for j in range(i + 1, len(seq)):
                trial = seq[:]
                trial[i], trial[j] = trial[j], trial[i]
                cost = costs.sequence(start, trial)
                if cost < best_cost - 1e-12:
                    seq, best_cost = trial, cost
                    improved = True
    return costs.oriented(start, seq)


@dataclass(frozen=True)
class TransitOptions:
    step_m: float = 0.005
    """Spacing at which a move is checked for collision."""
    clearances_m: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2)
    """Back-off distances tried, in order, when the straight move is blocked."""
    lift_backs_m: tuple[float, ...] = (0.0, 0.02, 0.05)
    """Back-off distances before a lift (see :func:`plan_transits`)."""
    lifts_m: tuple[float, ...] = (0.01, 0.02, 0.05, 0.1)
    """Heights of a lift, up or down, over or under a tube lying beside the probe."""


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
    a: FloatArray,
    da: FloatArray,
    b: FloatArray,
    db: FloatArray,
    obstacles: ObstacleIndex,
    probe: ProbeBody,
    step_m: float,
    skip_start: bool = False,
    skip_end: bool | np.ndarray = False,
) -> np.ndarray:
    """For M straight moves (all ``(M, 3)``): whether the rod stays clear along each, in one batched query.

    ``skip_start`` / ``skip_end`` (a bool or ``(M,)``) leave out a move's first / last
    pose, for callers that know it is clear (a checked pose, or the end of a checked leg).
    """
    m = len(a)
    if m == 0:
        return np.zeros(0, dtype=bool)
    n = np.maximum(2, np.ceil(np.linalg.norm(b - a, axis=1) / step_m).astype(np.int64) + 1)
    move = np.repeat(np.arange(m), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    keep = np.ones(len(k), dtype=bool)
    if skip_start:
        keep &= k > 0
    keep &= ~(np.broadcast_to(skip_end, (m,))[move] & (k == n[move] - 1))
    move, k = move[keep], k[keep]
    s = (k / (n[move] - 1))[:, None]
    p = a[move] + s * (b[move] - a[move])
    d = (1 - s) * da[move] + s * db[move]
    norm = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(norm > 1e-6, d / np.where(norm > 1e-6, norm, 1.0), da[move])
    hit = obstacles.rod_collides(p, -d, probe)
    blocked = np.zeros(m, dtype=bool)
    blocked[move[hit]] = True
    return ~blocked


def _legs_clear(
    legs: list[tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
    obstacles: ObstacleIndex,
    probe: ProbeBody,
    step_m: float,
    per: int,
) -> np.ndarray:
    """Check many moves made of ``per`` legs each (legs listed move by move) in one batch.

    A move's first pose and last pose are known clear (planned poses), and each leg
    starts where the last one ended: so every leg leaves out its start, and the last
    leg its end too.
    """
    a, b, da, db = (np.array([leg[k] for leg in legs]).reshape(-1, 3) for k in range(4))
    last_leg = (np.arange(len(a)) % per) == per - 1
    ok = straight_moves_clear(a, da, b, db, obstacles, probe, step_m, skip_start=True, skip_end=last_leg)
    return np.asarray(ok.reshape(-1, per).all(axis=1))


Route = tuple[FloatArray, FloatArray]
"""Waypoints ``(K, 3)`` of one move and the probe's pointing ``(K, 3)`` at each."""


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

    Both ends are planned poses that the caller has found clear (reachability), so
    they are not checked again.

    Each move is straight if it can be. Else, in this order, the first route that is
    clear: back off along the handle by a growing clearance, cross there and come
    down; lift (or lower) the probe vertically, cross, and come back — the way round
    a tube that lies along the handle beside the pose, where the removed poses of a
    loop are; detour over the top or to either side through a via point beside the
    move's middle. A move with no clear way is kept straight and marked not clear.
    """
    out: list[Transit | None] = [None] * len(a)
    pending = list(range(len(a)))

    def attempt(route: Callable[[int], Route]) -> None:
        nonlocal pending
        if not pending:
            return
        routes = [route(i) for i in pending]
        legs = [(pos[k], pos[k + 1], ptg[k], ptg[k + 1]) for pos, ptg in routes for k in range(len(pos) - 1)]
        ok = _legs_clear(legs, obstacles, probe, options.step_m, len(routes[0][0]) - 1)
        for i, good, (pos, ptg) in zip(pending, ok, routes, strict=True):
            if good:
                out[i] = Transit(pos, ptg, True)
        pending = [i for i, good in zip(pending, ok, strict=True) if not good]

    attempt(lambda i: (np.stack([a[i], b[i]]), np.stack([da[i], db[i]])))
    for h in options.clearances_m:
        attempt(functools.partial(_back_off_route, a, da, b, db, h))
    for back in options.lift_backs_m:
        for h in options.lifts_m:
            for e in (UP_WORLD, -UP_WORLD):
                attempt(functools.partial(_lift_route, a, da, b, db, back, h * e))
    back = options.clearances_m[0]
    for h in options.clearances_m[1:]:
        for side_sign in (0.0, 1.0, -1.0):
            attempt(functools.partial(_via_route, a, da, b, db, back, h, side_sign))
    for i in pending:
        out[i] = Transit(np.stack([a[i], b[i]]), np.stack([da[i], db[i]]), False)
    return [t for t in out if t is not None]


# Route builders take the batch's ``(M, 3)`` arrays, the route's parameters and the move's index.


def _back_off_route(a: FloatArray, da: FloatArray, b: FloatArray, db: FloatArray, back_m: float, i: int) -> Route:
    """Back off along the handle by ``back_m``, cross, come in."""
    return np.stack([a[i], a[i] - da[i] * back_m, b[i] - db[i] * back_m, b[i]]), np.stack([da[i], da[i], db[i], db[i]])


def _lift_route(
    a_all: FloatArray, da_all: FloatArray, b_all: FloatArray, db_all: FloatArray, back_m: float, lift_m: FloatArray, i: int
) -> Route:
    """Back off, move by ``lift_m`` ``(3,)``, cross, move back, come in: legs parallel to the lift, not diagonal.

    A diagonal leg from beside a tube to above it cuts the tube's corner; vertical
    legs clear it by the lift.
    """
    a, da, b, db = a_all[i], da_all[i], b_all[i], db_all[i]
    au, bu = a - da * back_m, b - db * back_m
    return np.stack([a, au, au + lift_m, bu + lift_m, bu, b]), np.stack([da, da, da, db, db, db])


def _via_route(
    a_all: FloatArray,
    da_all: FloatArray,
    b_all: FloatArray,
    db_all: FloatArray,
    back_m: float,
    h_m: float,
    side_sign: float,
    i: int,
) -> Route:
    """Back off, go through a via ``h_m`` above (``side_sign`` 0) or beside (±1) the middle, come in."""
    a, da, b, db = a_all[i], da_all[i], b_all[i], db_all[i]
    au, bu = a - da * back_m, b - db * back_m
    side = np.cross(bu - au, UP_WORLD)
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([1.0, 0.0, 0.0])
    e = UP_WORLD if side_sign == 0.0 else side_sign * side
    via = 0.5 * (au + bu) + e * h_m
    dv = da if float(np.dot(da, db)) > 0 else db
    return np.stack([a, au, via, bu, b]), np.stack([da, da, dv, db, db])

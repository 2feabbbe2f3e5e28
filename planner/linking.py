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
    """Entry costs of a component's few segments, in plain floats (numpy per 3-vector is slower here).

    Points are numbered: 0 is the component's entry point, ``1 + 2i`` and ``2 + 2i``
    the first and last pose of open segment i, and a loop's poses get numbers as they
    are first left from; the memo of costs is keyed by (point, segment) numbers.
    """

    def __init__(self, start: tuple[float, ...], segments: list[PathSegment]) -> None:
        self.segments = segments
        self.points: list[tuple[float, ...]] = [start]
        for s in segments:
            self.points += [tuple(s.positions_m[0].tolist()), tuple(s.positions_m[-1].tolist())]
        self._loop_pose: dict[tuple[int, int], int] = {}
        # The swaps re-cost the same (point, segment) pairs many times; the points are
        # the entry point and segments' exits, so the memo stays small.
        self._memo: dict[int, tuple[float, int, int]] = {}

    def entry(self, here: int, i: int) -> tuple[float, int, int]:
        """Cost of entering segment ``i`` from point ``here``: (distance, entry pose index, exit point).

        A loop is entered at its nearest pose and left there after one round; an open
        segment at its nearer end and left at the other.
        """
        key = here * len(self.segments) + i
        known = self._memo.get(key)
        if known is not None:
            return known
        seg = self.segments[i]
        p = self.points[here]
        result: tuple[float, int, int]
        if seg.closed:
            d = seg.positions_m - np.asarray(p)
            d2 = np.einsum("ij,ij->i", d, d)
            k = int(np.argmin(d2))
            exit_id = self._loop_pose.get((i, k))
            if exit_id is None:
                exit_id = self._loop_pose[(i, k)] = len(self.points)
                self.points.append(tuple(seg.positions_m[k].tolist()))
            result = (math.sqrt(float(d2[k])), k, exit_id)
        else:
            d0, d1 = math.dist(p, self.points[1 + 2 * i]), math.dist(p, self.points[2 + 2 * i])
            result = (d0, 0, 2 + 2 * i) if d0 <= d1 else (d1, len(seg.positions_m) - 1, 1 + 2 * i)
        self._memo[key] = result
        return result

    def prefixes(self, here: int, seq: list[int]) -> tuple[list[float], list[int]]:
        """Cost of ``seq[:i]`` and the point it ends at, for i = 0..len(seq)."""
        totals, points, total = [0.0], [here], 0.0
        for i in seq:
            c, _, here = self.entry(here, i)
            total += c
            totals.append(total)
            points.append(here)
        return totals, points

    def cheaper(self, total: float, here: int, rest: list[int], bound: float) -> float | None:
        """``total`` plus the cost of ``rest`` from ``here`` if that is below ``bound``, else None (given up early)."""
        for i in rest:
            c, _, here = self.entry(here, i)
            total += c
            if total >= bound:
                return None
        return total

    def oriented(self, here: int, seq: list[int]) -> list[PathSegment]:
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
    costs = _Costs(tuple(np.asarray(entry_m, dtype=np.float64).tolist()), segments)
    start = 0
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
    # A swap at i keeps seq[:i], so a trial is costed from there, and given up once it
    # reaches the best cost (costs only add up): the same swaps, far fewer lookups.
    totals, points = costs.prefixes(start, seq)
    best_cost = totals[-1]
    improved = True
    while improved:
        improved = False
        for i in range(len(seq)):
            for j in range(i + 1, len(seq)):
                trial = seq[:]
                trial[i], trial[j] = trial[j], trial[i]
                cost = costs.cheaper(totals[i], points[i], trial[i:], best_cost - 1e-12)
                if cost is not None:
                    seq, best_cost = trial, cost
                    improved = True
                    totals, points = costs.prefixes(start, seq)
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


STRIDES = (16, 4, 1)
"""Moves are checked at every 16th sample first, then every 4th, then the rest: most detours
tried in turn are blocked and fail early, and only the moves still clear get the samples in
between. The same answer as checking every sample, for about half the work on a large plant."""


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
    group: np.ndarray | None = None,
) -> np.ndarray:
    """For M straight moves (all ``(M, 3)``): whether the rod stays clear along each, in one batched query.

    ``skip_start`` / ``skip_end`` (a bool or ``(M,)``) leave out a move's first / last
    pose, for callers that know it is clear (a checked pose, or the end of a checked leg).
    ``group`` ``(M,)`` (ints in ``0..M-1``) joins moves that stand or fall together (the
    legs of one route): once one of them is blocked the others are not checked further,
    and every move of the group is reported blocked.
    """
    m = len(a)
    if m == 0:
        return np.zeros(0, dtype=bool)
    groups = np.arange(m) if group is None else np.asarray(group, dtype=np.int64)
    n = np.maximum(2, np.ceil(np.linalg.norm(b - a, axis=1) / step_m).astype(np.int64) + 1)
    move = np.repeat(np.arange(m), n)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    keep = np.ones(len(k), dtype=bool)
    if skip_start:
        keep &= k > 0
    keep &= ~(np.broadcast_to(skip_end, (m,))[move] & (k == n[move] - 1))
    move, k = move[keep], k[keep]
    last = k == n[move] - 1
    blocked = np.zeros(m, dtype=bool)  # per group
    done = np.zeros(len(k), dtype=bool)
    for stride in STRIDES:
        phase = ((k % stride == 0) | last) & ~done
        done |= phase
        rows = np.flatnonzero(phase & ~blocked[groups[move]])
        if len(rows) == 0:
            continue
        mv = move[rows]
        s = (k[rows] / (n[mv] - 1))[:, None]
        p = a[mv] + s * (b[mv] - a[mv])
        d = (1 - s) * da[mv] + s * db[mv]
        norm = np.linalg.norm(d, axis=1, keepdims=True)
        d = np.where(norm > 1e-6, d / np.where(norm > 1e-6, norm, 1.0), da[mv])
        blocked[groups[mv[obstacles.rod_collides(p, -d, probe)]]] = True
    return ~blocked[groups]


def _routes_clear(
    routes: list[tuple[FloatArray, FloatArray]], obstacles: ObstacleIndex, probe: ProbeBody, step_m: float
) -> list[np.ndarray]:
    """For each route set (waypoints and pointing, both ``(P, K, 3)``, K may differ), whether each route is clear.

    All in one batched query. A route's first and last poses are known clear
    (planned poses), and each leg starts where the last one ended: so every leg
    leaves out its start, and the last leg its end too.
    """
    legs: list[tuple[FloatArray, ...]] = []
    last_legs, groups = [], []
    first_group = 0
    for pos, ptg in routes:
        p, k = pos.shape[:2]
        legs.append(
            (pos[:, :-1].reshape(-1, 3), ptg[:, :-1].reshape(-1, 3), pos[:, 1:].reshape(-1, 3), ptg[:, 1:].reshape(-1, 3))
        )
        last_legs.append(np.tile(np.arange(k - 1) == k - 2, p))
        groups.append(first_group + np.repeat(np.arange(p), k - 1))
        first_group += p
    a, da, b, db = (np.concatenate([leg[c] for leg in legs]) for c in range(4))
    ok = straight_moves_clear(
        a, da, b, db, obstacles, probe, step_m, skip_start=True, skip_end=np.concatenate(last_legs), group=np.concatenate(groups)
    )
    out, at = [], 0
    for pos, _ in routes:
        p, k = pos.shape[:2]
        out.append(np.asarray(ok[at : at + p * (k - 1)].reshape(p, k - 1).all(axis=1)))
        at += p * (k - 1)
    return out


Routes = tuple[FloatArray, FloatArray]
"""Waypoints ``(P, K, 3)`` of P moves and the probe's pointing ``(P, K, 3)`` at each."""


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

    Each move is straight if it can be. Else the shortest clear detour of these:
    back off along the handle by a clearance, cross there and come down; lift (or
    lower) the probe vertically, cross, and come back — the way round a tube that
    lies along the handle beside the pose, where the removed poses of a loop are;
    go through a via point above or to either side of the move's middle. A move with
    no clear way is kept straight and marked not clear.
    """
    a, da, b, db = (np.asarray(x, dtype=np.float64).reshape(-1, 3) for x in (a, da, b, db))
    out: list[Transit | None] = [None] * len(a)
    pending = np.arange(len(a))

    def attempt(builders: list[RouteBuilder]) -> None:
        """Try these routes, in order, on every pending move; each move takes the first that is clear."""
        nonlocal pending
        if len(pending) == 0 or not builders:
            return
        routes = [build(a[pending], da[pending], b[pending], db[pending]) for build in builders]
        taken = np.zeros(len(pending), dtype=bool)
        for (pos, ptg), ok in zip(routes, _routes_clear(routes, obstacles, probe, options.step_m), strict=True):
            for j in np.flatnonzero(ok & ~taken).tolist():
                out[int(pending[j])] = Transit(pos[j], ptg[j], True)
            taken |= ok
        pending = pending[~taken]

    attempt([lambda a, da, b, db: (np.stack([a, b], axis=1), np.stack([da, db], axis=1))])
    detours = [route for _, _, route in _detours_shortest_first(options)]
    # The first detours clear most blocked moves, one at a time; the few moves left after
    # them mostly fail every try, so the rest go in batches (one query instead of one each).
    for i in range(DETOURS_ONE_BY_ONE):
        attempt(detours[i : i + 1])
    for i in range(DETOURS_ONE_BY_ONE, len(detours), DETOUR_BATCH):
        attempt(detours[i : i + DETOUR_BATCH])
    for i in pending.tolist():
        out[i] = Transit(np.stack([a[i], b[i]]), np.stack([da[i], db[i]]), False)
    return [t for t in out if t is not None]


RouteBuilder = Callable[[FloatArray, FloatArray, FloatArray, FloatArray], Routes]

DETOURS_ONE_BY_ONE = 4
"""Detours tried on their own before the rest are tried in batches of DETOUR_BATCH (same routes chosen)."""
DETOUR_BATCH = 4


def _detours_shortest_first(options: TransitOptions) -> list[tuple[float, int, RouteBuilder]]:
    """Every detour the options allow, by the length it adds (out and back), the shortest first.

    So a move takes the shortest detour that is clear, and the few moves that need
    a via over the top do not first try every longer lift.
    """
    detours: list[tuple[float, int, RouteBuilder]] = []
    for h in options.clearances_m:
        detours.append((2 * h, len(detours), functools.partial(_back_off_routes, back_m=h)))
    for back in options.lift_backs_m:
        for h in options.lifts_m:
            for e in (UP_WORLD, -UP_WORLD):
                detours.append((2 * (back + h), len(detours), functools.partial(_lift_routes, back_m=back, lift_m=h * e)))
    back = options.clearances_m[0]
    for h in options.clearances_m[1:]:
        for side_sign in (0.0, 1.0, -1.0):
            route = functools.partial(_via_routes, back_m=back, h_m=h, side_sign=side_sign)
            detours.append((2 * (back + h), len(detours), route))
    return sorted(detours, key=lambda d: (d[0], d[1]))


# Route builders take P moves' ends (all ``(P, 3)``) and the route's parameters.


def _back_off_routes(a: FloatArray, da: FloatArray, b: FloatArray, db: FloatArray, back_m: float) -> Routes:
    """Back off along the handle by ``back_m``, cross, come in."""
    return np.stack([a, a - da * back_m, b - db * back_m, b], axis=1), np.stack([da, da, db, db], axis=1)


def _lift_routes(a: FloatArray, da: FloatArray, b: FloatArray, db: FloatArray, back_m: float, lift_m: FloatArray) -> Routes:
    """Back off, move by ``lift_m`` ``(3,)``, cross, move back, come in: legs parallel to the lift, not diagonal.

    A diagonal leg from beside a tube to above it cuts the tube's corner; vertical
    legs clear it by the lift.
    """
    au, bu = a - da * back_m, b - db * back_m
    return np.stack([a, au, au + lift_m, bu + lift_m, bu, b], axis=1), np.stack([da, da, da, db, db, db], axis=1)


def _via_routes(
    a: FloatArray, da: FloatArray, b: FloatArray, db: FloatArray, back_m: float, h_m: float, side_sign: float
) -> Routes:
    """Back off, go through a via ``h_m`` above (``side_sign`` 0) or beside (±1) the middle, come in."""
    au, bu = a - da * back_m, b - db * back_m
    side = np.cross(bu - au, UP_WORLD)
    norm = np.linalg.norm(side, axis=1, keepdims=True)
    side = np.where(norm > 1e-9, side / np.where(norm > 1e-9, norm, 1.0), np.array([1.0, 0.0, 0.0]))
    e = np.broadcast_to(UP_WORLD, side.shape) if side_sign == 0.0 else side_sign * side
    via = 0.5 * (au + bu) + e * h_m
    dv = np.where((np.einsum("ij,ij->i", da, db) > 0)[:, None], da, db)
    return np.stack([a, au, via, bu, b], axis=1), np.stack([da, da, dv, db, db], axis=1)

"""Fast batched verification: registered peaks of many leaks over one pose sequence, many repetitions.

The planner calls :func:`ensemble_peaks` for every sealing feature with the poses
near it and one leak per outflow direction. What makes it fast:

- plumes are built once per *local configuration* (geometry, rate, body and
  gravity in the leak's own frame, sensor, parameters) and cached, so the same
  fitting type at the same mounting reuses them; only a rigid transform is per leak;
- the field is evaluated only where the probe is at the sensor model's time steps
  (a step covers v * dt, 1.7-5 mm at 10-30 mm/s for the XXS-H2 cell; a dwell or the
  tail is one point), and only within :func:`reach_m` of the leak (the rest read 0);
  where the steps are denser than the path (slow passes), on the poses subdivided to
  at most 2 mm apart, interpolated in time;
- all repetitions of a leak share one field evaluation: the fluctuation is a
  multiplicative process on the tip concentration, and one ``lfilter`` call runs
  the sensor over every repetition at once;
- each leak object remembers its world-frame puffs and the tip concentration along
  the last few paths it was evaluated on (the planner's speed search runs the same
  poses at many speeds: only the timing changes, so the field is evaluated once);
- leaks that share their local cylinder (the 8 outflow directions of one sealing
  circle or pipe run) are evaluated together, in one array operation.

None of this approximates beyond the time step itself (the sensor model holds the
tip concentration over each step). ``lookup="grid"`` (opt-in) reads a cached local
grid instead (:class:`LocalGrid`, bounded memory): measured in
``bench/bench_simulator.py``, the direct sums are faster on every workload there,
so they are the default.
"""

from __future__ import annotations

import math
import weakref
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from rules.margin import sm_kons
from simulator.bodies import Cylinder, stack_cylinders
from simulator.calibration import CALIBRATION, FieldParams
from simulator.dynamics import register
from simulator.fields import (
    cap_and_intensity,
    evaluate_puffs,
    evaluate_puffs_many,
    puff_sums,
    sample_points,
    tilt_capture,
)
from simulator.fluctuation import fluctuate
from simulator.leaks import Leak
from simulator.passes import check_pose_sequence, default_tail_s
from simulator.plume import Puffs, build_puffs
from simulator.sensor import SensorProfile
from sniffpath.conventions import UP_WORLD, FloatArray, any_perpendicular

EVAL_SPACING_M = 0.002
"""The field is evaluated at most this far apart along the path (its finest feature is ~4 mm wide)."""
BODY_CROP_M = 0.2
"""Body cylinders are cropped to this distance of the leak (beyond the plume's reach) so caches hit."""
_CACHE_SIZE = 4096
_cache: OrderedDict[tuple[object, ...], Puffs] = OrderedDict()
_PATHS_PER_LEAK = 8


GRID_SPACING_M = 0.0005
"""Node spacing of the cached local grid (:class:`LocalGrid`); the thinnest feature (the wall layer seen by the
XXS-H2 cell) is about 1.5 mm across, so trilinear lookup stays within ~1 % of the direct evaluation."""
_BRICK = 8
_OFF = 1 << 20  # brick indices are packed into one int64, 21 bits each
GRID_MEMORY_BUDGET_BYTES = 64 * 2**20
"""All cached local grids together hold at most this much (least recently used bricks, then grids, go first)."""
_BRICK_BYTES = (_BRICK + 1) ** 3 * 2 * 8
_GRID_CACHE_SIZE = 64
_grids: OrderedDict[tuple[object, ...], LocalGrid] = OrderedDict()


class LocalGrid:
    """The field of one local leak configuration on a lazily filled regular grid, read by trilinear lookup.

    Nodes are ``GRID_SPACING_M`` apart in the leak's own frame, in bricks of
    8 x 8 x 8 cells that are evaluated exactly (:func:`simulator.fields.puff_sums`)
    the first time a sample point falls in them; the grid holds the uncapped sums,
    so the sample cap and the body test stay exact per point. At most
    ``max_bricks`` bricks are kept (least recently used dropped first; 11.7 kB
    each); all grids of the cache together stay within :data:`GRID_MEMORY_BUDGET_BYTES`.
    """

    def __init__(self, puffs: Puffs, spacing_m: float = GRID_SPACING_M, max_bricks: int | None = None) -> None:
        self.puffs = puffs
        self.h = float(spacing_m)
        self.max_bricks = max(1, GRID_MEMORY_BUDGET_BYTES // _BRICK_BYTES) if max_bricks is None else max_bricks
        self.bricks: OrderedDict[int, FloatArray] = OrderedDict()
        off = np.arange(_BRICK + 1)
        self._nodes = np.stack(np.meshgrid(off, off, off, indexing="ij"), axis=-1).reshape(-1, 3)

    @property
    def nbytes(self) -> int:
        """Memory held by the filled bricks."""
        return len(self.bricks) * _BRICK_BYTES

    def _fill(self, keys: list[int], bricks: np.ndarray) -> list[FloatArray]:
        k = bricks
        nodes = np.asarray(((k[:, None, :] * _BRICK + self._nodes[None]) * self.h).reshape(-1, 3), dtype=np.float64)
        c, ci = puff_sums(self.puffs, nodes, np.zeros(1, dtype=np.intp))
        n = _BRICK + 1
        vals = np.stack([c[0], ci[0]], axis=-1).reshape(len(keys), n, n, n, 2)
        return [vals[j] for j in range(len(keys))]

    def lookup(self, ps_local: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Uncapped concentration ``(N,)`` and intensity-weighted concentration ``(N,)`` at local sample points ``(N, 3)``."""
        f = ps_local / self.h
        cell = np.floor(f).astype(np.int64)
        t = f - cell
        brick = np.floor_divide(cell, _BRICK)
        loc = cell - brick * _BRICK
        code = ((brick[:, 0] + _OFF) << 42) | ((brick[:, 1] + _OFF) << 21) | (brick[:, 2] + _OFF)
        uniq, first, inv = np.unique(code, return_index=True, return_inverse=True)
        keys = uniq.tolist()
        found = [self.bricks.get(key) for key in keys]
        missing = [j for j, v in enumerate(found) if v is None]
        filled = iter(self._fill([keys[j] for j in missing], brick[first[missing]]) if missing else [])
        got = [v if v is not None else next(filled) for v in found]
        for key, v in zip(keys, got, strict=True):
            self.bricks[key] = v
            self.bricks.move_to_end(key)
        while len(self.bricks) > self.max_bricks:
            self.bricks.popitem(last=False)
        stack = np.stack(got)  # (K, 9, 9, 9, 2)
        inv = inv.ravel()
        out = np.zeros((len(ps_local), 2))
        for dx in (0, 1):
            wx = t[:, 0] if dx else 1.0 - t[:, 0]
            for dy in (0, 1):
                wy = t[:, 1] if dy else 1.0 - t[:, 1]
                for dz in (0, 1):
                    wz = t[:, 2] if dz else 1.0 - t[:, 2]
                    out += (wx * wy * wz)[:, None] * stack[inv, loc[:, 0] + dx, loc[:, 1] + dy, loc[:, 2] + dz]
        return out[:, 0], out[:, 1]


def grid_cache_nbytes() -> int:
    """Memory held by all cached local grids (bounded by :data:`GRID_MEMORY_BUDGET_BYTES`)."""
    return sum(g.nbytes for g in _grids.values())


def _grid_for(key: tuple[object, ...], local: Puffs) -> LocalGrid:
    g = _grids.get(key)
    if g is None:
        g = _grids[key] = LocalGrid(local)
        if len(_grids) > _GRID_CACHE_SIZE:
            _grids.popitem(last=False)
    else:
        _grids.move_to_end(key)
    return g


def _enforce_grid_budget() -> None:
    """Drop bricks of the least recently used grids (then the oldest bricks) until the cache fits its budget."""
    total = sum(len(g.bricks) for g in _grids.values())
    limit = GRID_MEMORY_BUDGET_BYTES // _BRICK_BYTES
    while total > limit and _grids:
        key, g = next(iter(_grids.items()))
        drop = min(total - limit, len(g.bricks))
        for _ in range(drop):
            g.bricks.popitem(last=False)
        total -= drop
        if not g.bricks and len(_grids) > 1:
            del _grids[key]


class _LeakMemo:
    """What one leak object remembers: its world-frame puffs, its local configuration and recent tip series (exact reuse)."""

    __slots__ = ("key", "local", "origin", "paths", "puffs", "reach", "rotation")

    def __init__(self, puffs: Puffs, key: tuple[object, ...], local: Puffs, rotation: FloatArray, origin: FloatArray) -> None:
        self.puffs = puffs
        self.key = key
        self.local = local
        self.rotation = rotation
        self.origin = origin
        self.reach = puffs.reach_m
        self.paths: OrderedDict[tuple[object, ...], tuple[FloatArray, FloatArray]] = OrderedDict()


_memo: weakref.WeakKeyDictionary[Leak, dict[tuple[object, ...], _LeakMemo]] = weakref.WeakKeyDictionary()


def _memo_for(leak: Leak, sensor: SensorProfile, params: FieldParams) -> _LeakMemo:
    per = _memo.setdefault(leak, {})
    key = (sensor.aspirated_flow_sccm, params)
    m = per.get(key)
    if m is None:
        m = per[key] = _LeakMemo(*_puffs_uncached(leak, sensor, params))
    return m


def _frame(leak: Leak) -> FloatArray:
    """Rotation ``R_world_leak`` (3, 3): columns axis, radial outflow, their cross product."""
    e1 = leak.axis_world
    o = leak.outflow_world
    n = o - float(o @ e1) * e1  # Leak.radial_outflow_world, without its norm call
    nn = math.sqrt(float(n @ n))
    e2 = n / nn if nn > 1e-6 else o
    if abs(float(e1 @ e2)) > 0.99:
        e2 = any_perpendicular(e1)
    e2 = e2 - float(e2 @ e1) * e1
    e2 = e2 / math.sqrt(float(e2 @ e2))
    e3 = np.array([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]])
    return np.column_stack([e1, e2, e3])


_bodies: OrderedDict[int, tuple[tuple[Cylinder, ...], FloatArray, FloatArray, FloatArray]] = OrderedDict()


def _stacked_body(body: tuple[Cylinder, ...]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`simulator.bodies.stack_cylinders` of a body, remembered for the leaks that share it (by identity)."""
    hit = _bodies.get(id(body))
    if hit is not None and hit[0] is body:
        return hit[1], hit[2], hit[3]
    arrays = stack_cylinders(body)
    _bodies[id(body)] = (body, *arrays)
    if len(_bodies) > 64:
        _bodies.popitem(last=False)
    return arrays


def _crop_local(starts: FloatArray, ends: FloatArray) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Body cylinders ``(C, 3)`` in the leak's frame (leak at the origin) cropped to ``BODY_CROP_M`` of it; kept ``(C,)``."""
    ax = ends - starts
    length = np.sqrt(np.einsum("cj,cj->c", ax, ax))
    u = ax / length[:, None]
    t0 = -np.einsum("cj,cj->c", starts, u)
    lo = np.maximum(0.0, t0 - BODY_CROP_M)
    hi = np.minimum(length, t0 + BODY_CROP_M)
    keep = hi > lo
    return starts + lo[:, None] * u, starts + hi[:, None] * u, keep


def puffs_for(leak: Leak, sensor: SensorProfile, params: FieldParams = CALIBRATION) -> Puffs:
    """The leak's puffs in the world frame, from the cache of local configurations."""
    return _memo_for(leak, sensor, params).puffs


def _puffs_uncached(
    leak: Leak, sensor: SensorProfile, params: FieldParams
) -> tuple[Puffs, tuple[object, ...], Puffs, FloatArray, FloatArray]:
    """World-frame puffs, the local configuration's key and puffs, the rotation ``R_world_leak`` and the origin."""
    R = _frame(leak)
    o = leak.position_world_m
    starts_w, ends_w, radii = _stacked_body(leak.body)
    s_loc, e_loc, keep = _crop_local((starts_w - o) @ R, (ends_w - o) @ R) if len(radii) else (starts_w, ends_w, radii > 0)
    s_loc, e_loc, r_loc = s_loc[keep], e_loc[keep], radii[keep]
    up_local = UP_WORLD @ R
    key: tuple[object, ...] = (
        leak.geometry,
        round(leak.rate_mln_min, 6),
        round(leak.radius_m or 0.0, 6),
        round(leak.slit_length_m, 6),
        np.round(leak.outflow_world @ R, 4).tobytes(),
        np.round(up_local, 4).tobytes(),
        np.round(np.concatenate([s_loc.ravel(), e_loc.ravel(), r_loc]), 5).tobytes(),
        sensor.aspirated_flow_sccm,
        params,
    )
    local = _cache.get(key)
    if local is None:
        body_local = tuple(Cylinder(s_loc[i], e_loc[i], float(r_loc[i])) for i in range(len(r_loc)))
        leak_local = Leak(
            np.zeros(3), leak.outflow_world @ R, leak.geometry, leak.rate_mln_min, body_local, np.array([1.0, 0, 0]),
            leak.radius_m, leak.slit_length_m,
        )  # fmt: skip
        local = build_puffs(leak_local, sensor, params, up_world=up_local)
        _cache[key] = local
        if len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    else:
        _cache.move_to_end(key)
    world = replace(
        local,
        centres_world_m=local.centres_world_m @ R.T + o,
        local_point_m=local.local_point_m @ R.T + o,
        local_axis=local.local_axis @ R.T,
        origin_world_m=o.copy(),
        body_starts_m=local.body_starts_m @ R.T + o,
        body_ends_m=local.body_ends_m @ R.T + o,
    )
    return world, key, local, R, o.copy()


def reach_m(leak: Leak, sensor: SensorProfile, params: FieldParams = CALIBRATION) -> float:
    """Distance from ``leak.position_world_m`` beyond which its field is negligible (< 1e-3 of any puff peak)."""
    return _memo_for(leak, sensor, params).reach


def _subdivide(
    pos: FloatArray, t: FloatArray, spacing_m: float, seg_from: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Rows ``pos`` ``(N, k)`` and times subdivided so that consecutive positions (``seg_from``, default ``pos``) are at most ``spacing_m`` apart."""
    seg = np.linalg.norm(np.diff(pos if seg_from is None else seg_from, axis=0), axis=1)
    k = np.maximum(np.ceil(seg / spacing_m).astype(int), 1)
    idx = np.repeat(np.arange(len(seg)), k)
    first = np.r_[0, np.cumsum(k)[:-1]]
    frac = (np.arange(int(k.sum())) - np.repeat(first, k)) / np.repeat(k, k)
    p = pos[idx] + frac[:, None] * (pos[idx + 1] - pos[idx])
    tt = t[idx] + frac * (t[idx + 1] - t[idx])
    return np.vstack([p, pos[-1:]]), np.r_[tt, t[-1]]


def _interp_rows(t_new: FloatArray, t_old: FloatArray, rows: FloatArray) -> FloatArray:
    """Rows ``(N, k)`` given at increasing times ``t_old`` ``(N,)``, linearly interpolated to ``t_new`` ``(T,)``: ``(T, k)``."""
    if len(t_old) == 1:
        return np.repeat(rows, len(t_new), axis=0)
    return np.stack([np.interp(t_new, t_old, rows[:, k]) for k in range(rows.shape[1])], axis=1)


def _tip_series(
    positions_world_m: ArrayLike,
    t_s: ArrayLike,
    leaks: Sequence[Leak],
    sensor: SensorProfile,
    dt_s: float | None,
    probe_axes_world: ArrayLike | None,
    params: FieldParams,
    tail_s: float | None,
    lookup: str = "direct",
) -> tuple[float, FloatArray, FloatArray]:
    """Time step, mean tip concentration ``(L, T)`` ppm and intensity ``(L, T)`` of each leak."""
    pos, t = check_pose_sequence(positions_world_m, t_s)
    dt = float(dt_s) if dt_s is not None else max(min(sensor.tau_s / 20.0, 0.1), 1e-3)
    tail = default_tail_s(sensor) if tail_s is None else float(tail_s)
    if lookup not in ("grid", "direct"):
        raise ValueError(f"lookup: must be 'grid' or 'direct', got {lookup!r}")
    axes = None
    if probe_axes_world is not None:
        axes = np.asarray(probe_axes_world, dtype=np.float64)
        if axes.shape != pos.shape:
            raise ValueError(f"Expected probe_axes_world with shape {pos.shape}, got {axes.shape}")
    n_t = math.floor((t[-1] - t[0] + tail) / dt) + 1
    t_grid = t[0] + np.arange(n_t) * dt
    c_all = np.zeros((len(leaks), n_t))
    i_all = np.zeros((len(leaks), n_t))
    # Where the probe is at each step of the sensor model (the tail holds at the last pose); a run of equal
    # positions (a dwell, the tail) is evaluated once.
    t_strict = t + np.arange(len(t)) * 1e-12
    p_steps = _interp_rows(t_grid, t_strict, pos)
    changed = np.r_[True, np.any(p_steps[1:] != p_steps[:-1], axis=1)]
    axes_steps = None
    if axes is not None:
        axes_steps = _interp_rows(t_grid, t_strict, axes)
        changed[1:] |= np.any(axes_steps[1:] != axes_steps[:-1], axis=1)
    n_distinct = int(changed.sum())
    if len(pos) > 1:
        p_eval, t_eval = _subdivide(pos, t, EVAL_SPACING_M)
    else:
        p_eval, t_eval = pos, t
    if n_distinct <= len(p_eval):
        # Fewer sensor steps than path points (the usual case: a step covers v * dt = 1.7-5 mm at 10-30 mm/s for
        # the XXS-H2 cell): evaluate exactly where the probe is at each step.
        rows = np.flatnonzero(changed)
        p_at = p_steps[rows]
        axes_at = None
        if axes_steps is not None:
            axes_at = axes_steps[rows]
            axes_at /= np.maximum(np.linalg.norm(axes_at, axis=1), 1e-12)[:, None]
        expand = np.cumsum(changed) - 1
        for j, (c, inten) in enumerate(_path_series(p_at, axes_at, leaks, sensor, params, lookup)):
            if c is not None and inten is not None:
                c_all[j], i_all[j] = c[expand], inten[expand]
        return dt, c_all, i_all
    # Dense sensor steps (slow passes): evaluate on the path at most EVAL_SPACING_M apart, interpolate in time.
    t_eval_strict = t_eval + np.arange(len(t_eval)) * 1e-12
    axes_eval = None
    if axes is not None:
        axes_eval = _subdivide(axes, t, EVAL_SPACING_M, seg_from=pos)[0] if len(pos) > 1 else axes
        axes_eval = axes_eval / np.maximum(np.linalg.norm(axes_eval, axis=1), 1e-12)[:, None]
    for j, (c, inten) in enumerate(_path_series(p_eval, axes_eval, leaks, sensor, params, lookup)):
        if c is None or inten is None:
            continue
        c_all[j] = np.interp(t_grid, t_eval_strict, c, right=c[-1])
        i_all[j] = np.interp(t_grid, t_eval_strict, inten, right=inten[-1])
    return dt, c_all, i_all


def _path_series(
    p_eval: FloatArray,
    axes_eval: FloatArray | None,
    leaks: Sequence[Leak],
    sensor: SensorProfile,
    params: FieldParams,
    lookup: str = "direct",
) -> list[tuple[FloatArray, FloatArray] | tuple[None, None]]:
    """Tip concentration and intensity ``(M,)`` of each leak along the evaluation points ``(M, 3)``.

    ``(None, None)`` for a leak whose field never reaches the path. Remembered per
    leak and path; leaks that share their local cylinder are evaluated in one call.
    """
    path_key: tuple[object, ...] = (
        lookup,
        p_eval.shape,
        hash(p_eval.tobytes()),
        None if axes_eval is None else hash(axes_eval.tobytes()),
    )
    out: list[tuple[FloatArray, FloatArray] | tuple[None, None]] = [(None, None)] * len(leaks)
    todo: dict[tuple[object, ...], list[tuple[int, _LeakMemo, np.ndarray]]] = {}
    for j, leak in enumerate(leaks):
        memo = _memo_for(leak, sensor, params)
        hit = memo.paths.get(path_key)
        if hit is not None:
            memo.paths.move_to_end(path_key)
            out[j] = hit
            continue
        puffs = memo.puffs
        d = p_eval - leak.position_world_m
        near = np.einsum("ij,ij->i", d, d) <= memo.reach**2
        if not near.any():
            continue
        group = (
            tuple(np.round(puffs.local_point_m, 9)), tuple(np.round(puffs.local_axis, 9)), puffs.local_radius_m,
            puffs.capture_radius_m, puffs.body_starts_m.tobytes(), puffs.body_ends_m.tobytes(), puffs.body_radii_m.tobytes(),
        )  # fmt: skip
        todo.setdefault(group, []).append((j, memo, near))
    for members in todo.values():
        near_any = np.logical_or.reduce([m[2] for m in members])
        pts = p_eval[near_any]
        sub_axes = None if axes_eval is None else axes_eval[near_any]
        if lookup == "grid":
            ps, sd = sample_points(members[0][1].puffs, pts, sub_axes)  # shared: same body, cylinder and sensor
            keep = tilt_capture(members[0][1].puffs, pts, sub_axes)
            results = [_grid_series(m[1], ps, sd, keep) for m in members]
        elif len(members) == 1:
            results = [evaluate_puffs(members[0][1].puffs, pts, sub_axes)]
        else:
            results = evaluate_puffs_many([m[1].puffs for m in members], pts, sub_axes)
        for (j, memo, near), (c_near, i_near) in zip(members, results, strict=True):
            c = np.zeros(len(p_eval))
            inten = np.zeros(len(p_eval))
            c[near_any], inten[near_any] = c_near, i_near
            c[~near], inten[~near] = 0.0, 0.0  # out of this leak's reach: 0, as evaluated alone
            out[j] = (c, inten)
            memo.paths[path_key] = (c, inten)
            if len(memo.paths) > _PATHS_PER_LEAK:
                memo.paths.popitem(last=False)
    return out


def _grid_series(
    memo: _LeakMemo, ps_world: FloatArray, sd: FloatArray, keep: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Tip concentration and intensity ``(M,)`` of one leak at world sample points ``(M, 3)`` by trilinear lookup.

    ``keep`` ``(M,)`` the share a tilted probe keeps (:func:`simulator.fields.tilt_capture`); None: all.
    """
    local = memo.local
    c_sum, ci_sum = _grid_for(memo.key, local).lookup((ps_world - memo.origin) @ memo.rotation)
    _enforce_grid_budget()
    c, inten = cap_and_intensity(c_sum[None], ci_sum[None], sd, np.array([[local.cap_ppm]]))
    return (c[0] if keep is None else c[0] * keep), inten[0]


def ensemble_peaks(
    positions_world_m: ArrayLike,
    t_s: ArrayLike,
    leaks: Sequence[Leak],
    sensor: SensorProfile,
    repetitions: int,
    seed: int,
    *,
    dt_s: float | None = None,
    probe_axes_world: ArrayLike | None = None,
    params: FieldParams = CALIBRATION,
    tail_s: float | None = None,
    lookup: str = "direct",
) -> FloatArray:
    """Registered peaks ``(L, repetitions)`` ppm of each leak (alone) over one pose sequence.

    ``positions_world_m`` (N, 3), ``t_s`` (N,) as in :func:`simulator.passes.simulate_pass`;
    ``dt_s`` defaults to min(tau/20, 0.1 s). Repetitions differ by the seeded plume
    fluctuation only (the mean plume is the same); ``seed`` fixes all of them.
    ``probe_axes_world`` (N, 3) optional; default surface-normal. ``lookup``
    "direct" (default) evaluates the puffs where the probe is; "grid" reads them from
    the cached local grid (:class:`LocalGrid`, within ~1 % of the direct evaluation,
    memory bounded), which pays only where one local configuration is passed along
    the same local path many times (bench/bench_simulator.py).
    """
    if repetitions < 1:
        raise ValueError(f"repetitions: must be >= 1, got {repetitions!r}")
    dt, c_all, i_all = _tip_series(positions_world_m, t_s, leaks, sensor, dt_s, probe_axes_world, params, tail_s, lookup)
    rng = np.random.default_rng(seed)
    out = np.zeros((len(leaks), repetitions))
    active = np.flatnonzero(c_all.max(axis=1) > 0) if len(leaks) else np.zeros(0, dtype=int)
    if len(active):
        c_rep = fluctuate(c_all[active], i_all[active], repetitions, rng, dt, params.correlation_time_s)
        out[active] = register(c_rep, dt, sensor).max(axis=-1)
    return out


def combined_peaks(
    positions_world_m: ArrayLike,
    t_s: ArrayLike,
    leaks: Sequence[Leak],
    sensor: SensorProfile,
    repetitions: int,
    seed: int,
    *,
    dt_s: float | None = None,
    probe_axes_world: ArrayLike | None = None,
    params: FieldParams = CALIBRATION,
    tail_s: float | None = None,
    lookup: str = "direct",
) -> FloatArray:
    """Registered peaks ``(repetitions,)`` ppm with all ``leaks`` leaking at once (their fields add).

    ``lookup`` as in :func:`ensemble_peaks`; the default here is "direct" (the paper cases and the calibration).
    """
    if repetitions < 1:
        raise ValueError(f"repetitions: must be >= 1, got {repetitions!r}")
    dt, c_all, i_all = _tip_series(positions_world_m, t_s, leaks, sensor, dt_s, probe_axes_world, params, tail_s, lookup)
    c = c_all.sum(axis=0)
    inten = np.where(c > 0, (c_all * i_all).sum(axis=0) / np.maximum(c, 1e-300), 0.0)
    rng = np.random.default_rng(seed)
    c_rep = fluctuate(c, inten, repetitions, rng, dt, params.correlation_time_s)
    return np.asarray(register(c_rep, dt, sensor).max(axis=-1), dtype=np.float64)


def detection_rate(peaks_ppm: ArrayLike, threshold_ppm: float) -> FloatArray:
    """Fraction of repetitions whose registered peak exceeds the threshold, per leak: ``(L, R)`` -> ``(L,)``."""
    p = np.atleast_2d(np.asarray(peaks_ppm, dtype=np.float64))
    return np.asarray((p > threshold_ppm).mean(axis=-1), dtype=np.float64)


def sm_kons_rows(peaks_ppm: ArrayLike, lod_ppm: float, k: float = 1.0) -> FloatArray:
    """SM_kons ``(L,)`` of each row of peaks ``(L, R)``."""
    p = np.atleast_2d(np.asarray(peaks_ppm, dtype=np.float64))
    return np.array([sm_kons(row, lod_ppm, k) for row in p])

"""Fast batched verification: registered peaks of many leaks over one pose sequence, many repetitions.

The planner calls :func:`ensemble_peaks` for every sealing feature with the poses
near it and one leak per outflow direction. What makes it fast:

- plumes are built once per *local configuration* (geometry, rate, body and
  gravity in the leak's own frame, sensor, parameters) and cached, so the same
  fitting type at the same mounting reuses them; only a rigid transform is per leak;
- the field is evaluated only at poses within :func:`reach_m` of the leak (the rest
  read 0), on the poses subdivided to at most 2 mm apart, and interpolated in time;
- all repetitions of a leak share one field evaluation: the fluctuation is a
  multiplicative process on the tip concentration, and one ``lfilter`` call runs
  the sensor over every repetition at once;
- each leak object remembers its world-frame puffs and the tip concentration along
  the last few paths it was evaluated on (the planner's speed search runs the same
  poses at many speeds: only the timing changes, so the field is evaluated once);
- leaks that share their local cylinder (the 8 outflow directions of one sealing
  circle or pipe run) are evaluated together, in one array operation.

None of this approximates: the numbers are those of the plain evaluation.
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
from simulator.bodies import Cylinder
from simulator.calibration import CALIBRATION, FieldParams
from simulator.dynamics import register
from simulator.fields import evaluate_puffs, evaluate_puffs_many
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


class _LeakMemo:
    """What one leak object remembers: its world-frame puffs and recent tip series (exact reuse)."""

    __slots__ = ("paths", "puffs")

    def __init__(self, puffs: Puffs) -> None:
        self.puffs = puffs
        self.paths: OrderedDict[tuple[object, ...], tuple[FloatArray, FloatArray]] = OrderedDict()


_memo: weakref.WeakKeyDictionary[Leak, dict[tuple[object, ...], _LeakMemo]] = weakref.WeakKeyDictionary()


def _memo_for(leak: Leak, sensor: SensorProfile, params: FieldParams) -> _LeakMemo:
    per = _memo.setdefault(leak, {})
    key = (sensor.aspirated_flow_sccm, params)
    m = per.get(key)
    if m is None:
        m = per[key] = _LeakMemo(_puffs_uncached(leak, sensor, params))
    return m


def _frame(leak: Leak) -> FloatArray:
    """Rotation ``R_world_leak`` (3, 3): columns axis, radial outflow, their cross product."""
    e1 = leak.axis_world
    e2 = leak.radial_outflow_world
    if abs(float(np.dot(e1, e2))) > 0.99:
        e2 = any_perpendicular(e1)
    e2 = e2 - float(np.dot(e2, e1)) * e1
    e2 /= np.linalg.norm(e2)
    return np.stack([e1, e2, np.cross(e1, e2)], axis=1)


def _crop(cyl: Cylinder, centre: FloatArray) -> Cylinder | None:
    s = np.asarray(cyl.start_m, dtype=np.float64)
    e = np.asarray(cyl.end_m, dtype=np.float64)
    u = cyl.axis
    t0 = float(np.dot(centre - s, u))
    lo, hi = max(0.0, t0 - BODY_CROP_M), min(cyl.length_m, t0 + BODY_CROP_M)
    if hi <= lo:
        return None
    return Cylinder(s + lo * u, s + hi * u, cyl.radius_m) if (lo > 0 or hi < cyl.length_m) else Cylinder(s, e, cyl.radius_m)


def puffs_for(leak: Leak, sensor: SensorProfile, params: FieldParams = CALIBRATION) -> Puffs:
    """The leak's puffs in the world frame, from the cache of local configurations."""
    return _memo_for(leak, sensor, params).puffs


def _puffs_uncached(leak: Leak, sensor: SensorProfile, params: FieldParams) -> Puffs:
    R = _frame(leak)
    o = leak.position_world_m

    def loc(p: ArrayLike) -> FloatArray:
        return np.asarray((np.asarray(p, dtype=np.float64) - o) @ R, dtype=np.float64)

    body_local = []
    for c in leak.body:
        cc = _crop(c, o)
        if cc is not None:
            body_local.append(Cylinder(loc(cc.start_m), loc(cc.end_m), cc.radius_m))
    up_local = UP_WORLD @ R
    key: tuple[object, ...] = (
        leak.geometry,
        round(leak.rate_mln_min, 6),
        round(leak.radius_m or 0.0, 6),
        round(leak.slit_length_m, 6),
        tuple(np.round(leak.outflow_world @ R, 4).tolist()),
        tuple(np.round(up_local, 4).tolist()),
        tuple(str(np.round(np.r_[c.start_m, c.end_m, c.radius_m], 5).tolist()) for c in body_local),
        sensor.aspirated_flow_sccm,
        params,
    )
    local = _cache.get(key)
    if local is None:
        leak_local = Leak(
            np.zeros(3), leak.outflow_world @ R, leak.geometry, leak.rate_mln_min, tuple(body_local), np.array([1.0, 0, 0]),
            leak.radius_m, leak.slit_length_m,
        )  # fmt: skip
        local = build_puffs(leak_local, sensor, params, up_world=up_local)
        _cache[key] = local
        if len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    else:
        _cache.move_to_end(key)
    return replace(
        local,
        centres_world_m=local.centres_world_m @ R.T + o,
        local_point_m=local.local_point_m @ R.T + o,
        local_axis=local.local_axis @ R.T,
        origin_world_m=o.copy(),
        body_starts_m=local.body_starts_m @ R.T + o,
        body_ends_m=local.body_ends_m @ R.T + o,
    )


def reach_m(leak: Leak, sensor: SensorProfile, params: FieldParams = CALIBRATION) -> float:
    """Distance from ``leak.position_world_m`` beyond which its field is negligible (< 1e-3 of any puff peak)."""
    return puffs_for(leak, sensor, params).reach_m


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


def _tip_series(
    positions_world_m: ArrayLike,
    t_s: ArrayLike,
    leaks: Sequence[Leak],
    sensor: SensorProfile,
    dt_s: float | None,
    probe_axes_world: ArrayLike | None,
    params: FieldParams,
    tail_s: float | None,
) -> tuple[float, FloatArray, FloatArray]:
    """Time step, mean tip concentration ``(L, T)`` ppm and intensity ``(L, T)`` of each leak."""
    pos, t = check_pose_sequence(positions_world_m, t_s)
    dt = float(dt_s) if dt_s is not None else max(min(sensor.tau_s / 20.0, 0.1), 1e-3)
    tail = default_tail_s(sensor) if tail_s is None else float(tail_s)
    if len(pos) > 1:
        p_eval, t_eval = _subdivide(pos, t, EVAL_SPACING_M)
    else:
        p_eval, t_eval = pos, t
    t_strict = t_eval + np.arange(len(t_eval)) * 1e-12
    axes_eval = None
    if probe_axes_world is not None:
        ax = np.asarray(probe_axes_world, dtype=np.float64)
        if ax.shape != pos.shape:
            raise ValueError(f"Expected probe_axes_world with shape {pos.shape}, got {ax.shape}")
        if len(pos) > 1:
            axes_eval, _ = _subdivide(ax, t, EVAL_SPACING_M, seg_from=pos)
        else:
            axes_eval = ax
        axes_eval = axes_eval / np.maximum(np.linalg.norm(axes_eval, axis=1), 1e-12)[:, None]
    n_t = math.floor((t[-1] - t[0] + tail) / dt) + 1
    t_grid = t[0] + np.arange(n_t) * dt
    c_all = np.zeros((len(leaks), n_t))
    i_all = np.zeros((len(leaks), n_t))
    series = _path_series(p_eval, axes_eval, leaks, sensor, params)
    for j, (c, inten) in enumerate(series):
        if c is None or inten is None:
            continue
        c_all[j] = np.interp(t_grid, t_strict, c, right=c[-1])
        i_all[j] = np.interp(t_grid, t_strict, inten, right=inten[-1])
    return dt, c_all, i_all


def _path_series(
    p_eval: FloatArray, axes_eval: FloatArray | None, leaks: Sequence[Leak], sensor: SensorProfile, params: FieldParams
) -> list[tuple[FloatArray, FloatArray] | tuple[None, None]]:
    """Tip concentration and intensity ``(M,)`` of each leak along the evaluation points ``(M, 3)``.

    ``(None, None)`` for a leak whose field never reaches the path. Remembered per
    leak and path; leaks that share their local cylinder are evaluated in one call.
    """
    path_key: tuple[object, ...] = (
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
        near = np.linalg.norm(p_eval - leak.position_world_m, axis=1) <= puffs.reach_m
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
        if len(members) == 1:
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
) -> FloatArray:
    """Registered peaks ``(L, repetitions)`` ppm of each leak (alone) over one pose sequence.

    ``positions_world_m`` (N, 3), ``t_s`` (N,) as in :func:`simulator.passes.simulate_pass`;
    ``dt_s`` defaults to min(tau/20, 0.1 s). Repetitions differ by the seeded plume
    fluctuation only (the mean plume is the same); ``seed`` fixes all of them.
    ``probe_axes_world`` (N, 3) optional; default surface-normal.
    """
    if repetitions < 1:
        raise ValueError(f"repetitions: must be >= 1, got {repetitions!r}")
    dt, c_all, i_all = _tip_series(positions_world_m, t_s, leaks, sensor, dt_s, probe_axes_world, params, tail_s)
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
) -> FloatArray:
    """Registered peaks ``(repetitions,)`` ppm with all ``leaks`` leaking at once (their fields add)."""
    if repetitions < 1:
        raise ValueError(f"repetitions: must be >= 1, got {repetitions!r}")
    dt, c_all, i_all = _tip_series(positions_world_m, t_s, leaks, sensor, dt_s, probe_axes_world, params, tail_s)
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

"""A probe moving along a pose sequence: tip concentration, registered reading, its peak and where.

Poses are resampled in time by linear interpolation (a dwell is a repeated
position at a later time). After the last pose the probe holds there for
``tail_s`` (default: the delay plus five time constants) so that the lagging
reading can finish rising — the paths of the study end in a clean segment, so
this adds no gas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from simulator.calibration import CALIBRATION, FieldParams
from simulator.dynamics import register
from simulator.fields import ConcentrationField
from simulator.fluctuation import fluctuate
from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray


@dataclass(frozen=True)
class PassResult:
    """One pass. ``t_s`` (T,), ``positions_world_m`` (T, 3), ``c_tip_ppm`` (T,), ``reading_ppm`` (T,).

    ``peak_ppm`` the registered peak; ``peak_t_s`` when it was registered;
    ``peak_position_world_m`` (3,) where the probe was at that moment (the delay
    and lag put it behind the leak: ≈ 200 mm for the XXS-H2 cell at 20 mm/s);
    ``source_position_world_m`` (3,) where the probe was when the gas behind the
    peak entered the tip (peak time minus the delay).
    """

    t_s: FloatArray
    positions_world_m: FloatArray
    c_tip_ppm: FloatArray
    reading_ppm: FloatArray
    peak_ppm: float
    peak_t_s: float
    peak_position_world_m: FloatArray
    source_position_world_m: FloatArray


def check_pose_sequence(positions_world_m: ArrayLike, t_s: ArrayLike) -> tuple[FloatArray, FloatArray]:
    pos = np.asarray(positions_world_m, dtype=np.float64)
    t = np.asarray(t_s, dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) < 1:
        raise ValueError(f"Expected positions with shape (N, 3), N >= 1, got array of shape {pos.shape}")
    if t.shape != (len(pos),):
        raise ValueError(f"Expected t_s with shape ({len(pos)},), got array of shape {t.shape}")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(t))):
        raise ValueError("positions and times must be finite")
    if np.any(np.diff(t) < 0):
        raise ValueError("t_s: must not decrease (a dwell repeats a position at a later time)")
    return pos, t


def resample(positions_world_m: FloatArray, t_s: FloatArray, dt_s: float, tail_s: float) -> tuple[FloatArray, FloatArray]:
    """Times ``(T,)`` every ``dt_s`` from the first pose to the last plus ``tail_s``; positions ``(T, 3)``."""
    t_grid = t_s[0] + np.arange(int(np.floor((t_s[-1] - t_s[0] + tail_s) / dt_s)) + 1) * dt_s
    if len(t_s) == 1:
        return t_grid, np.repeat(positions_world_m, len(t_grid), axis=0)
    # Equal times (an instantaneous jump) would divide by zero in interp; nudge them.
    t_strict = t_s + np.arange(len(t_s)) * 1e-12
    pos = np.stack([np.interp(t_grid, t_strict, positions_world_m[:, k]) for k in range(3)], axis=1)
    return t_grid, pos


def default_tail_s(sensor: SensorProfile) -> float:
    return sensor.delay_s + 5.0 * sensor.tau_s


def tip_concentration(
    field: ConcentrationField, positions_world_m: FloatArray, probe_axes_world: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Mean concentration ``(T,)`` and fluctuation intensity ``(T,)`` along positions ``(T, 3)``."""
    f = getattr(field, "concentration_and_intensity", None)
    if f is not None:
        c, i = f(positions_world_m, probe_axes_world)
        return np.asarray(c, dtype=np.float64), np.asarray(i, dtype=np.float64)
    c = np.asarray(field.concentration(positions_world_m), dtype=np.float64)
    return c, np.zeros(len(c))


def simulate_pass(
    positions_world_m: ArrayLike,
    t_s: ArrayLike,
    field: ConcentrationField,
    sensor: SensorProfile,
    dt_s: float = 0.01,
    *,
    probe_axes_world: ArrayLike | None = None,
    tail_s: float | None = None,
    seed: int | None = None,
    params: FieldParams = CALIBRATION,
) -> PassResult:
    """Run one pass. ``positions_world_m`` (N, 3), ``t_s`` (N,) the time each pose is reached.

    ``probe_axes_world`` (N, 3) optional probe directions, interpolated like the
    positions (default: surface-normal). ``seed`` None gives the mean plume; an int
    one seeded fluctuating realisation (see :mod:`simulator.fluctuation`).
    """
    pos, t = check_pose_sequence(positions_world_m, t_s)
    if not dt_s > 0:
        raise ValueError(f"dt_s: must be > 0, got {dt_s!r}")
    tail = default_tail_s(sensor) if tail_s is None else float(tail_s)
    t_grid, p_grid = resample(pos, t, dt_s, tail)
    axes = None
    if probe_axes_world is not None:
        ax = np.asarray(probe_axes_world, dtype=np.float64)
        if ax.shape != pos.shape:
            raise ValueError(f"Expected probe_axes_world with shape {pos.shape}, got {ax.shape}")
        _, axes = resample(ax, t, dt_s, tail)
        axes /= np.maximum(np.linalg.norm(axes, axis=1), 1e-12)[:, None]
    c, inten = tip_concentration(field, p_grid, axes)
    if seed is not None:
        rng = np.random.default_rng(seed)
        c = fluctuate(c, inten, 1, rng, dt_s, params.correlation_time_s)[0]
    y = register(c, dt_s, sensor)
    k = int(np.argmax(y))
    k_src = max(k - round(sensor.delay_s / dt_s), 0)
    return PassResult(t_grid, p_grid, c, y, float(y[k]), float(t_grid[k]), p_grid[k].copy(), p_grid[k_src].copy())

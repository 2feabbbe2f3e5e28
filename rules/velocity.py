"""Velocity-reduction model F_v (paper Eq. rules:ode, rules:Fv) and backward design.

The sensor is a pure transport delay ``D`` followed by a first-order lag with
``tau = T90 / ln 10``. The delay shifts the registered peak in time (and so in
space) but never lowers it, so F_v depends on the lag alone.

F_v = C0 / C_max >= 1, where C0 is the static (stabilised) peak along the path
and C_max the peak the lag registers when the path is traversed at speed v.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from sniffpath.conventions import FloatArray

LN10 = math.log(10.0)

REPRESENTATIVE_BASE_M = 0.0366
"""Base of the triangular plume that reproduces the paper's 5 cm anchor (DESIGN §4)."""
REPRESENTATIVE_PATH_M = 0.050
"""The paper's representative 5 cm path; the triangle is centred on it."""


class SensorLike(Protocol):
    """What the velocity rules need of an instrument (``simulator.sensor.SensorProfile`` fits)."""

    @property
    def t90_s(self) -> float: ...

    @property
    def delay_s(self) -> float: ...


def tau_s_from_t90_s(t90_s: float) -> float:
    """First-order time constant from the 90 % response time: T90 = tau * ln 10."""
    return float(t90_s) / LN10


def _check_positive(name: str, value: float, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name}: must be a finite number {bound}, got {value!r}")
    return v


def retained_fraction_triangle(t90_s: float, v_m_s: float, base_m: float = REPRESENTATIVE_BASE_M) -> float:
    """Fraction C_max / C0 of a triangular concentration bump of base ``base_m`` the lag registers at ``v_m_s``.

    Closed form of the first-order response to a symmetric triangle: with
    ``r = 2 tau v / w`` the registered peak is ``1 - r ln(2 - exp(-1/r))`` of the
    static peak (DESIGN §4). ``v = 0`` or ``T90 = 0`` retain everything.
    """
    t90 = _check_positive("t90_s", t90_s, allow_zero=True)
    v = _check_positive("v_m_s", v_m_s, allow_zero=True)
    w = _check_positive("base_m", base_m)
    r = 2.0 * tau_s_from_t90_s(t90) * v / w
    if r <= 1e-12:
        return 1.0
    # log1p keeps precision for large r, where 2 - exp(-1/r) -> 1.
    return float(1.0 - r * math.log1p(-math.expm1(-1.0 / r)))


def f_v_triangle(t90_s: float, v_m_s: float, base_m: float = REPRESENTATIVE_BASE_M) -> float:
    """F_v = C0 / C_max (>= 1) for the triangular profile; see :func:`retained_fraction_triangle`."""
    return 1.0 / retained_fraction_triangle(t90_s, v_m_s, base_m)


def lag_response(c_ppm: ArrayLike, dt_s: float, t90_s: float, y0_ppm: float = 0.0) -> FloatArray:
    """Exact zero-order-hold discretisation of the first-order lag, ``(N,)`` ppm in and out.

    ``a = exp(-dt/tau)``, ``y[k] = a y[k-1] + (1 - a) u[k]``; forward or backward
    Euler would be wrong at coarse steps (DESIGN §4). Works along the last axis.
    """
    u = np.asarray(c_ppm, dtype=np.float64)
    tau = tau_s_from_t90_s(t90_s)
    if tau <= 0:
        return u.copy()
    a = math.exp(-float(dt_s) / tau)
    from scipy.signal import lfilter  # on first use: scipy.signal costs ~0.35 s at start-up, and planning never filters

    if y0_ppm == 0.0:
        return np.asarray(lfilter([1.0 - a], [1.0, -a], u, axis=-1), dtype=np.float64)
    zi = np.full((*u.shape[:-1], 1), a * y0_ppm)
    y, _ = lfilter([1.0 - a], [1.0, -a], u, axis=-1, zi=zi)
    return np.asarray(y, dtype=np.float64)


def retained_fraction_profile(
    c_along_path_ppm: ArrayLike, s_m: ArrayLike, v_m_s: float, t90_s: float, ds_max_m: float = 2.5e-4
) -> float:
    """C_max / C0 for any concentration profile met along a path, traversed at constant speed.

    ``c_along_path_ppm`` ``(N,)`` is the static concentration at arc lengths ``s_m``
    ``(N,)`` (increasing). The profile is resampled (linear) at most ``ds_max_m``
    apart and fed through the lag at ``dt = ds / v``; the run continues past the end
    of the path (the reading keeps rising while the probe leaves) with zero input,
    which is what a path extended by a clean end segment gives.
    """
    c = np.asarray(c_along_path_ppm, dtype=np.float64)
    s = np.asarray(s_m, dtype=np.float64)
    if c.shape != s.shape or c.ndim != 1 or len(c) < 2:
        raise ValueError(f"Expected c and s with equal shape (N,), N >= 2; got {c.shape} and {s.shape}")
    if np.any(np.diff(s) <= 0):
        raise ValueError("s_m: must be strictly increasing")
    c0 = float(np.max(c))
    if c0 <= 0:
        return 1.0
    v = _check_positive("v_m_s", v_m_s, allow_zero=True)
    if v == 0 or t90_s == 0:
        return 1.0
    n = max(math.ceil((s[-1] - s[0]) / ds_max_m) + 1, 2)
    s_fine = np.linspace(s[0], s[-1], n)
    u = np.interp(s_fine, s, c)
    dt = (s_fine[1] - s_fine[0]) / v
    y = lag_response(u, dt, t90_s)
    return float(max(np.max(y), y[-1]) / c0)


def f_v(
    t90_s: float,
    v_m_s: float,
    base_m: float = REPRESENTATIVE_BASE_M,
    c_along_path_ppm: ArrayLike | None = None,
    s_m: ArrayLike | None = None,
) -> float:
    """F_v = C0 / C_max >= 1 (paper Eq. rules:Fv).

    With ``c_along_path_ppm`` and ``s_m`` given, F_v of that profile (the paper's
    point: F_v is field-specific); otherwise of the representative triangle.
    """
    if c_along_path_ppm is not None:
        if s_m is None:
            raise ValueError("f_v: s_m is required with c_along_path_ppm")
        return 1.0 / retained_fraction_profile(c_along_path_ppm, s_m, v_m_s, t90_s)
    return f_v_triangle(t90_s, v_m_s, base_m)


def max_speed_for_margin(
    peak_at_speed: Callable[[float], float],
    threshold_ppm: float,
    required_margin: float,
    v_min_m_s: float,
    v_max_m_s: float,
    tol_m_s: float = 1e-4,
) -> tuple[float, float]:
    """Largest speed in ``[v_min, v_max]`` whose registered peak clears ``required_margin * threshold``.

    ``peak_at_speed(v_m_s) -> ppm`` must not increase with speed (true for any
    fixed field and path under the lag model); bisection to ``tol_m_s``. Returns
    ``(v_m_s, margin)`` with ``margin = peak / threshold`` at that speed. When even
    ``v_min`` misses the requirement it returns ``(v_min, margin_at_v_min)`` with
    margin < required: the caller must then slow down further or add a dwell.
    """
    thr = _check_positive("threshold_ppm", threshold_ppm)
    req = _check_positive("required_margin", required_margin, allow_zero=True)
    lo = _check_positive("v_min_m_s", v_min_m_s)
    hi = _check_positive("v_max_m_s", v_max_m_s)
    if hi < lo:
        raise ValueError(f"v_max_m_s ({hi}) must be >= v_min_m_s ({lo})")
    m_lo = float(peak_at_speed(lo)) / thr
    if m_lo < req:
        return lo, m_lo
    m_hi = float(peak_at_speed(hi)) / thr
    if m_hi >= req:
        return hi, m_hi
    while hi - lo > tol_m_s:
        mid = 0.5 * (lo + hi)
        m_mid = float(peak_at_speed(mid)) / thr
        if m_mid >= req:
            lo, m_lo = mid, m_mid
        else:
            hi = mid
    return lo, m_lo


def dwell_time_for_margin(
    c_static_ppm: float, sensor: SensorLike, threshold_ppm: float, required_margin: float, reading_at_start_ppm: float = 0.0
) -> float | None:
    """How long (s) the probe must hold still at a node for the reading to reach ``required_margin * threshold``.

    The reading starts at ``reading_at_start_ppm`` and follows the lag toward the
    static value after the transport delay, so the hold is ``D + tau ln((c - y0)/(c - target))``.
    Returns ``0.0`` if already reached and ``None`` if the static value itself does not reach it.
    """
    c = _check_positive("c_static_ppm", c_static_ppm, allow_zero=True)
    target = _check_positive("threshold_ppm", threshold_ppm) * _check_positive(
        "required_margin", required_margin, allow_zero=True
    )
    y0 = float(reading_at_start_ppm)
    if y0 >= target:
        return 0.0
    if c <= target:
        return None
    tau = tau_s_from_t90_s(sensor.t90_s)
    return float(sensor.delay_s) + tau * math.log((c - y0) / (c - target))

"""The path geometries the rules prescribe, as pure functions of a few numbers.

- straight: a line at a stand-off, the probe along the surface normal;
- plunging: along a pipe, the tip runs at the straight scan's stand-off and
  repeatedly dips into the near-surface zone and back out. This is the paper's
  "laterally plunging path" on a vertical pipe: the probe, held laterally
  (horizontal, at the axis), "repeatedly enters the high-concentration region near
  the surface" (Sec. res:dynamic:vertical) — a radial in-and-out motion, not a
  swing round the pipe at constant radius (which would stay in the near zone all
  along and so would not "repeatedly enter" it). The dip runs from the straight
  scan's line (5 mm) into the near zone (2 mm) — :data:`PLUNGING_DEPTH_M` — so the
  path is the straight scan *plus* the near zone, never farther out than the
  straight line; the study's plunging path is about 13 % longer than the straight
  line (paper Sec. res:eval), which then fixes the wavelength (≈ 12.5 mm). (Until
  this round the wavelength was set, 40 mm, and the 13 % fixed a 10 mm depth: the
  tip swung out to 12 mm, beyond the straight scan, for most of the path.)
  ``simulator.paper_cases`` builds the paper's rows with these same functions;
- plunging loop: round a sealing circle in its plane, the tip dipping toward the
  joint on several lobes — about 90 mm per sealing point on the study's fitting.

Each builder returns tip positions ``(N, 3)`` (metres, world frame) and the unit
directions ``(N, 3)`` the probe points along (probe +z, toward the surface).
"""

from __future__ import annotations

import functools
from typing import Final

import numpy as np
from scipy.optimize import brentq

from sniffpath.conventions import FloatArray, any_perpendicular

PLUNGING_LENGTH_FACTOR: Final = 1.13
"""Plunging path length over the straight line (paper Sec. res:eval: 'about 13 percent longer')."""
PLUNGING_DEPTH_M: Final = 0.003
"""Radial depth of a dip: from the straight scan's stand-off (5 mm) into the near-surface zone (2 mm), the planner's
``straight_standoff_m - standoff_m`` (planner.generation.GenerationOptions; a test checks it)."""
PLUNGING_POSES_PER_PERIOD: Final = 8
"""A plunging path has at least this many poses per dip period, whatever the spacing asked for (every dip is a pose)."""
LOOP_LENGTH_PER_POINT_M: Final = 0.09
"""Plunging loop length per sealing point (paper Sec. res:eval: '90 mm per sealing point')."""
LOOP_LOBES: Final = 4
STRAIGHT_LENGTH_PER_POINT_M: Final = 0.02
"""Straight pass length per sealing point (paper Sec. res:eval: '20 mm for a straight pass')."""


def straight_line(
    start_m: FloatArray, end_m: FloatArray, pointing: FloatArray, spacing_m: float
) -> tuple[FloatArray, FloatArray]:
    """Tip positions from ``start_m`` to ``end_m`` (both ``(3,)``) every ``spacing_m`` or closer, all pointing along ``pointing``."""
    length = float(np.linalg.norm(end_m - start_m))
    n = max(2, int(np.ceil(length / spacing_m)) + 1)
    s = np.linspace(0.0, 1.0, n)
    pos = start_m + s[:, None] * (end_m - start_m)
    return pos, np.broadcast_to(pointing / np.linalg.norm(pointing), pos.shape).copy()


def _wave_length_factor(depth_m: float, wavelength_m: float) -> float:
    """Length of one period of d(s) = depth/2 (1 - cos 2πs/λ) over λ (numerical)."""
    s = np.linspace(0.0, wavelength_m, 801)
    d = 0.5 * depth_m * (1.0 - np.cos(2 * np.pi * s / wavelength_m))
    return float(np.hypot(np.diff(s), np.diff(d)).sum() / wavelength_m)


@functools.lru_cache(maxsize=64)
def plunge_wavelength_m(depth_m: float = PLUNGING_DEPTH_M, length_factor: float = PLUNGING_LENGTH_FACTOR) -> float:
    """Wavelength at which dips of ``depth_m`` make the plunging path ``length_factor`` times the straight line."""
    return float(brentq(lambda lam: _wave_length_factor(depth_m, lam) - length_factor, depth_m, 1000 * depth_m))


PLUNGING_WAVELENGTH_M: Final = plunge_wavelength_m()
"""Axial distance between two dips of the plunging path (≈ 12.5 mm): the 13 % extra length at :data:`PLUNGING_DEPTH_M`."""


@functools.lru_cache(maxsize=64)
def plunge_depth_m(wavelength_m: float = PLUNGING_WAVELENGTH_M, length_factor: float = PLUNGING_LENGTH_FACTOR) -> float:
    """Dip depth that makes the plunging path ``length_factor`` times the straight line.

    Cached: a plant's thousands of vertical runs share the same two parameters, and
    the root search costs about a millisecond.
    """
    return float(brentq(lambda dep: _wave_length_factor(dep, wavelength_m) - length_factor, 1e-6, wavelength_m))


def plunging_line(
    axis_start_m: FloatArray,
    axis_end_m: FloatArray,
    outward: FloatArray,
    near_m: float,
    spacing_m: float,
    wavelength_m: float = PLUNGING_WAVELENGTH_M,
    length_factor: float = PLUNGING_LENGTH_FACTOR,
) -> tuple[FloatArray, FloatArray]:
    """A plunging path beside a straight axis from ``axis_start_m`` to ``axis_end_m``.

    ``outward`` (3,) is the unit side the probe works from (perpendicular to the
    axis); ``near_m`` the distance of the near-surface zone from the axis (pipe
    radius + stand-off). The tip dips to ``near_m`` at the start and every
    wavelength, and backs off by the depth between. The probe points at the axis.
    The straight case of :func:`plunging_polyline`.
    """
    return plunging_polyline(np.stack([axis_start_m, axis_end_m]), outward, near_m, spacing_m, wavelength_m, length_factor)


def plunging_polyline(
    points_m: FloatArray,
    side_hint: FloatArray,
    near_m: float,
    spacing_m: float,
    wavelength_m: float = PLUNGING_WAVELENGTH_M,
    length_factor: float = PLUNGING_LENGTH_FACTOR,
) -> tuple[FloatArray, FloatArray]:
    """The plunging path beside a centre line that may bend (``points_m`` ``(K, 3)``, K >= 2).

    The working side is ``side_hint`` projected normal to the local tangent, so it
    is carried round bends. Whole periods (at least one) keep the path ending in
    the near zone; the depth is scaled with the period so the slope, and thus the
    length factor, stay the same.
    """
    seg = np.diff(points_m, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    cum = np.r_[0.0, np.cumsum(seg_len)]
    length = float(cum[-1])
    periods = max(1, round(length / wavelength_m))
    lam = length / periods
    depth = plunge_depth_m(wavelength_m, length_factor) * lam / wavelength_m
    per_period = max(PLUNGING_POSES_PER_PERIOD, int(np.ceil(lam * length_factor / spacing_m)))
    s = np.linspace(0.0, length, periods * per_period + 1)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    tangent = seg[k] / seg_len[k][:, None]
    axis_pts = points_m[k] + tangent * (s - cum[k])[:, None]
    side = side_hint[None, :] - (tangent @ side_hint)[:, None] * tangent
    weak = np.linalg.norm(side, axis=1) < 1e-6
    if weak.any():  # the hint runs along the tangent there: any perpendicular will do
        side[weak] = np.array([any_perpendicular(t) for t in tangent[weak]])
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    d = near_m + 0.5 * depth * (1.0 - np.cos(2 * np.pi * s / lam))
    return axis_pts + d[:, None] * side, -side


def _loop_points(near_m: float, depth_m: float, lobes: int, n: int) -> tuple[FloatArray, FloatArray]:
    theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = near_m + 0.5 * depth_m * (1.0 - np.cos(lobes * theta))
    return theta, r


def _loop_length(near_m: float, depth_m: float, lobes: int) -> float:
    theta, r = _loop_points(near_m, depth_m, lobes, 2000)
    x, y = r * np.cos(theta), r * np.sin(theta)
    return float(np.hypot(np.diff(np.append(x, x[0])), np.diff(np.append(y, y[0]))).sum())


def loop_depth_m(near_m: float, target_length_m: float = LOOP_LENGTH_PER_POINT_M, lobes: int = LOOP_LOBES) -> float:
    """Dip depth that makes a loop at ``near_m`` about ``target_length_m`` long (0 if the circle alone is longer)."""
    if _loop_length(near_m, 0.0, lobes) >= target_length_m:
        return 0.0
    return float(brentq(lambda dep: _loop_length(near_m, dep, lobes) - target_length_m, 0.0, target_length_m))


def plunging_loop(
    centre_m: FloatArray,
    axis: FloatArray,
    near_m: float,
    spacing_m: float,
    start_direction: FloatArray | None = None,
    target_length_m: float = LOOP_LENGTH_PER_POINT_M,
    lobes: int = LOOP_LOBES,
) -> tuple[FloatArray, FloatArray]:
    """A plunging loop round a circle (centre ``(3,)``, unit ``axis`` ``(3,)``) in its plane.

    The tip runs once round at ``near_m`` from the centre, dipping in and out on
    ``lobes`` lobes; the probe points at the centre (radially inward, the surface
    normal of the joint). It starts on ``start_direction`` (projected into the plane;
    default: a fixed perpendicular). The closing pose is not repeated.
    """
    a = axis / np.linalg.norm(axis)
    u = any_perpendicular(a) if start_direction is None else start_direction - np.dot(start_direction, a) * a
    if np.linalg.norm(u) < 1e-9:
        u = any_perpendicular(a)
    u = u / np.linalg.norm(u)
    w = np.cross(a, u)
    depth = loop_depth_m(near_m, target_length_m, lobes)
    length = _loop_length(near_m, depth, lobes)
    n = max(8, int(np.ceil(length / spacing_m)))
    theta, r = _loop_points(near_m, depth, lobes, n)
    radial = np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * w
    pos = centre_m + r[:, None] * radial
    return pos, -radial


def polyline_length_m(points_m: FloatArray) -> float:
    """Length of a polyline ``(N, 3)``."""
    return float(np.linalg.norm(np.diff(points_m, axis=0), axis=1).sum()) if len(points_m) > 1 else 0.0

"""The static-map statements of paper Sec. res:static, as numbers the model can be checked (and fitted) against.

Every function builds the leak of the statement (20 mln/min forming gas unless
stated, the paper's 1/4 in tube, the XXS-H2 cell's aspiration unless stated) and
reads the model's static (detectable) field on the region the statement is about.
:data:`STATEMENTS` lists each with its target; :func:`check_statements` evaluates
them all. ``simulator.calibrate`` fits to them; ``tests/test_simulator_statics.py``
asserts them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

import numpy as np

from simulator.calibration import CALIBRATION, FieldParams
from simulator.fields import AnalyticLeakField
from simulator.leaks import Geometry, Leak
from simulator.paper_cases import NUT_FACE_M, TRANSITION_RADIUS_M, TUBE_RADIUS_M, X, Y, Z, pipe_body, union_body
from simulator.sensor import ASM_310, XXS_H2, SensorProfile
from sniffpath.conventions import FloatArray

R: Final = TUBE_RADIUS_M
THRESHOLD_PPM: Final = XXS_H2.threshold_ppm


def horizontal_pipe_leak(geometry: Geometry, angle_deg: float, rate_mln_min: float = 20.0) -> Leak:
    """A hole or slit on the horizontal pipe (axis x), outflow ``angle_deg`` from the upward vertical toward +y."""
    th = math.radians(angle_deg)
    n = np.array([0.0, math.sin(th), math.cos(th)])
    return Leak(R * n, n, geometry, rate_mln_min, pipe_body(X), X)


def vertical_pipe_leak(geometry: Geometry, rate_mln_min: float = 20.0) -> Leak:
    """A hole or slit on the vertical pipe (axis z) at z = 0, blowing +y."""
    return Leak(R * Y, Y, geometry, rate_mln_min, pipe_body(Z), Z)


def _field(leak: Leak, sensor: SensorProfile, params: FieldParams) -> AnalyticLeakField:
    return AnalyticLeakField(leak, sensor, params)


def zenith_max_ppm(geometry: Geometry, angle_deg: float, params: FieldParams = CALIBRATION) -> float:
    """Highest XXS-H2 reading on the zenith plane of a horizontal pipe (y = 0, 1-30 mm above it, ±60 mm along it)."""
    f = _field(horizontal_pipe_leak(geometry, angle_deg), XXS_H2, params)
    xs = np.linspace(-0.06, 0.06, 61)
    hs = np.linspace(0.001, 0.03, 30)
    pts = np.array([[x, 0.0, R + h] for x in xs for h in hs])
    return float(f.concentration(pts).max())


def sideways_field_offset_m(params: FieldParams = CALIBRATION) -> float:
    """Where (y, m) the detectable field of the sideways (90°) hole is centred above the pipe.

    The centroid of the above-threshold readings in the cross-section through the
    hole (x = 0), 0-40 mm above the pipe's top, weighted by the reading; > 0 is toward the outflow side.
    """
    f = _field(horizontal_pipe_leak("hole", 90.0), XXS_H2, params)
    ys = np.linspace(-0.04, 0.04, 81)
    hs = np.linspace(0.0005, 0.04, 40)
    pts = np.array([[0.0, y, R + h] for h in hs for y in ys])
    c = f.concentration(pts)
    w = np.where(c >= THRESHOLD_PPM, c, 0.0)
    return float((w * pts[:, 1]).sum() / w.sum()) if w.sum() > 0 else 0.0


def _side_line(f: AnalyticLeakField, standoff_m: float, side: float, z: FloatArray) -> FloatArray:
    return f.concentration(np.c_[np.zeros_like(z), np.full_like(z, side * (R + standoff_m)), z])


def vertical_far_side_max_ppm(rate_mln_min: float, standoff_m: float, params: FieldParams = CALIBRATION) -> float:
    """Highest reading on the far side (-y) of the vertical pipe's hole, at ``standoff_m``, from 2 cm below to 10 cm above."""
    f = _field(vertical_pipe_leak("hole", rate_mln_min), XXS_H2, params)
    return float(_side_line(f, standoff_m, -1.0, np.linspace(-0.02, 0.10, 121)).max())


def vertical_jet_region_height_m(rate_mln_min: float = 100.0, params: FieldParams = CALIBRATION) -> float:
    """Height (m) of the above-threshold region on the hole's side of the vertical pipe, 2 mm off the surface.

    Paper: at 100 mln/min "the significant region shrinking to a height of partly below 2 cm".
    """
    f = _field(vertical_pipe_leak("hole", rate_mln_min), XXS_H2, params)
    z = np.linspace(-0.03, 0.12, 301)
    hit = _side_line(f, 0.002, 1.0, z) >= THRESHOLD_PPM
    return float(hit.sum() * (z[1] - z[0]))


def slit_radial_spread_m(rate_mln_min: float, params: FieldParams = CALIBRATION) -> float:
    """Radial spread (m) of the vertical pipe's slit: the largest stand-off, at any height and round the pipe, reading >= 100 ppm."""
    f = _field(vertical_pipe_leak("slit", rate_mln_min), XXS_H2, params)
    d = np.linspace(0.0005, 0.05, 100)
    z = np.linspace(-0.02, 0.10, 41)
    phis = np.radians(np.arange(0.0, 181.0, 45.0))  # symmetric about the outflow
    best = 0.0
    for phi in phis:
        u = np.array([math.sin(phi), math.cos(phi), 0.0])
        pts = np.array([(R + dd) * u + zz * Z for dd in d for zz in z])
        hit = f.concentration(pts).reshape(len(d), len(z)).max(axis=1) >= THRESHOLD_PPM
        if hit.any():
            best = max(best, float(d[np.flatnonzero(hit)[-1]]))
    return best


def fitting_min_high_ppm(params: FieldParams = CALIBRATION) -> float:
    """Lowest, over outflow directions, of the highest reading within 0.8-2 cm of the nut's tube transition (XXS-H2)."""
    body = union_body(X)
    worst = math.inf
    for ang in (0.0, 90.0, 180.0):
        th = math.radians(ang)
        n = np.array([0.0, math.sin(th), math.cos(th)])
        leak = Leak(-NUT_FACE_M * X, n, "gap", 14.0, body, X, radius_m=TRANSITION_RADIUS_M)
        f = _field(leak, XXS_H2, params)
        r = np.linspace(0.008, 0.02, 7)
        ph = np.linspace(0, 2 * np.pi, 12, endpoint=False)
        pts = np.array([[-NUT_FACE_M - 0.002, rr * math.sin(p), rr * math.cos(p)] for rr in r for p in ph])
        worst = min(worst, float(f.concentration(pts).max()))
    return worst


def ms_slit_standoff_m(params: FieldParams = CALIBRATION) -> float:
    """Highest stand-off over the zenith (±15 mm along the pipe) where the mass spectrometer reads 50 ppm (sideways slit, 20 mln/min)."""
    f = _field(horizontal_pipe_leak("slit", 90.0), ASM_310, params)
    hs = np.linspace(0.0002, 0.03, 150)
    xs = np.linspace(-0.015, 0.015, 31)
    pts = np.array([[x, 0.0, R + h] for h in hs for x in xs])
    hit = f.concentration(pts).reshape(len(hs), len(xs)).max(axis=1) >= ASM_310.threshold_ppm
    return float(hs[np.flatnonzero(hit)[-1]]) if hit.any() else 0.0


def tilt_ratio(angle_deg: float, params: FieldParams = CALIBRATION) -> float:
    """XXS-H2 reading with the probe tilted ``angle_deg`` about its tip, over the surface-normal reading.

    Paper Sec. res:static:angle: the probe centred above the leak (here 5 mm above the upward 20 mln/min hole on
    the horizontal pipe) and rotated about its tip, across the pipe.
    """
    f = _field(horizontal_pipe_leak("hole", 0.0), XXS_H2, params)
    tip = np.array([[0.0, 0.0, R + 0.005]])
    th = math.radians(angle_deg)
    tilted = np.array([[0.0, math.sin(th), -math.cos(th)]])
    ref = float(f.concentration_with_axes(tip, np.array([[0.0, 0.0, -1.0]]))[0])
    return float(f.concentration_with_axes(tip, tilted)[0]) / ref if ref > 0 else 0.0


@dataclass(frozen=True)
class Statement:
    """One static statement: its key, the paper's words, the model's value and whether it holds."""

    key: str
    paper: str
    target: str
    evaluate: Callable[[FieldParams], float]
    holds: Callable[[float], bool]


STATEMENTS: Final[tuple[Statement, ...]] = (
    *(
        Statement(
            f"zenith_{g}_{a:g}deg_ppm",
            "the upward zenith is the only position intersecting a detectable concentration for all tested outflow directions",
            ">= 100 ppm",
            (lambda p, g=g, a=a: zenith_max_ppm(g, a, p)),  # type: ignore[misc]
            lambda v: v >= THRESHOLD_PPM,
        )
        for g in ("hole", "slit")
        for a in (0.0, 90.0, 180.0)
    ),
    Statement(
        "sideways_hole_field_offset_m",
        "hole pointing sideways: a lateral jet that rises only several centimetres downstream, shifting the detectable field off the top",
        "> 3 mm toward the outflow side (the zenith still detects it: zenith_hole_90deg_ppm)",
        sideways_field_offset_m,
        lambda v: v > 0.003,
    ),
    Statement(
        "vertical_hole_20_far_side_2mm_ppm",
        "vertical pipe, hole at 20 mln/min: a uniform, cloud-like spread with large measurable areas even on the far side",
        ">= 100 ppm on the far side 2 mm off the surface",
        lambda p: vertical_far_side_max_ppm(20.0, 0.002, p),
        lambda v: v >= THRESHOLD_PPM,
    ),
    Statement(
        "vertical_hole_100_far_side_2mm_ppm",
        "at 100 mln/min ... only low readings immediately at the pipe on the far side",
        "< 100 ppm on the far side 2 mm off the surface",
        lambda p: vertical_far_side_max_ppm(100.0, 0.002, p),
        lambda v: v < THRESHOLD_PPM,
    ),
    Statement(
        "vertical_hole_100_region_height_m",
        "the hole combined with a high leak rate ... the significant region shrinking to a height of partly below 2 cm",
        "< 2 cm (above-threshold height on the hole's side, 2 mm off the surface)",
        lambda p: vertical_jet_region_height_m(100.0, p),
        lambda v: v < 0.02,
    ),
    Statement(
        "slit_20_radial_spread_m",
        "the slit ... its radial spread growing from about 1 cm at 20 mln/min",
        "0.6-1.5 cm",
        lambda p: slit_radial_spread_m(20.0, p),
        lambda v: 0.006 <= v <= 0.015,
    ),
    Statement(
        "slit_100_radial_spread_m",
        "... to 2.5 to 3 cm at 100 mln/min",
        "2.0-3.5 cm",
        lambda p: slit_radial_spread_m(100.0, p),
        lambda v: 0.02 <= v <= 0.035,
    ),
    Statement(
        "fitting_min_high_ppm",
        "very high readings occur radially within 1.5 to 2 cm of the sealing points",
        ">= 100 ppm within 2 cm for every outflow direction",
        fitting_min_high_ppm,
        lambda v: v >= THRESHOLD_PPM,
    ),
    Statement(
        "tilt_60deg_ratio",
        "probe centred above the leak and rotated about its tip: essentially constant up to 50 to 60 degrees",
        ">= 0.95 of the surface-normal reading",
        lambda p: tilt_ratio(60.0, p),
        lambda v: v >= 0.95,
    ),
    Statement(
        "tilt_75deg_ratio",
        "... a reduction appeared only beyond about 75 degrees (roughly 10 percent at 75 degrees",
        "0.85-0.95 of the surface-normal reading",
        lambda p: tilt_ratio(75.0, p),
        lambda v: 0.85 <= v <= 0.95,
    ),
    Statement(
        "tilt_90deg_ratio",
        "... up to 25 percent at 90 degrees)",
        "0.70-0.80 of the surface-normal reading",
        lambda p: tilt_ratio(90.0, p),
        lambda v: 0.70 <= v <= 0.80,
    ),
    Statement(
        "ms_slit_standoff_m",
        "mass spectrometer: at 20 mln/min the maximum stand-off at the slit, limited by its sideways outflow, was only about 0.25 cm",
        "0.1-0.5 cm",
        ms_slit_standoff_m,
        lambda v: 0.001 <= v <= 0.005,
    ),
)
"""The statements of Sec. res:static the model is checked against (and fitted to)."""


def check_statements(params: FieldParams = CALIBRATION) -> dict[str, tuple[float, bool]]:
    """``{key: (model value, holds)}`` for every statement."""
    out = {}
    for st in STATEMENTS:
        v = st.evaluate(params)
        out[st.key] = (v, bool(st.holds(v)))
    return out

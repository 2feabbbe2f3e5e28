"""The configurations of the paper's Table res:eval, set up as the paper describes them.

All at 20 mln/min forming gas with the XXS-H2 cell; 1/4 in tube (OD 6.35 mm);
the HyLok CUA-4-STEL union of the seed catalogue (nut hex circumradius 7.14 mm).

Setups (the paper gives the topology, path and probe; what it leaves open is
fixed here and documented in docs/physics.md):

- **vertical pipe** — 1 mm hole blowing horizontally (+y); the scan line is on the
  *far* side (-y), facing away from the leak (paper Sec. res:dynamic:vertical).
  Straight: 5 mm stand-off, from 100 mm below to 150 mm above the leak, upward.
  Plunging ("laterally plunging"): in the near-surface zone (1.5 mm stand-off),
  swinging round the pipe sideways on a 40 mm wavelength with the amplitude that
  makes it 13 % longer than the straight line (paper Sec. res:eval).
- **horizontal pipe** — 1 mm hole blowing sideways (90°, the worst direction);
  straight scan along the top zenith at 5 mm stand-off, ±100 mm. Vertical probe
  points down; horizontal probe points across the pipe, away from the leak side.
- **fittings** — a gap leak at one nut (no ferrules), split 0.7 / 0.3 between the
  nut-to-tube transition (dominant, paper Sec. res:static) and the nut-to-body
  joint; dominant outflow downward on the horizontal fitting and on the far side
  of the scan line on the vertical one (the worst cases). Straight: 5 mm above
  (or beside) the nut, from 100 mm before to 80 mm after the leaking nut. Plunging
  loop: about 90 mm per sealing point (paper Sec. res:eval) — once round the
  tube 2 mm outside the nut face at 2 mm stand-off, dipping in on 4 lobes,
  entered from and left toward 60 mm away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np
from scipy.optimize import brentq

from rules.margin import sm_kons
from simulator.bodies import Cylinder
from simulator.calibration import FieldParams
from simulator.leaks import Leak
from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray

TUBE_RADIUS_M: Final = 0.00635 / 2
NUT_RADIUS_M: Final = 0.00714
BODY_HEX_RADIUS_M: Final = 0.00635
STRAIGHT_STANDOFF_M: Final = 0.005
PLUNGE_NEAR_STANDOFF_M: Final = 0.0015
PLUNGE_WAVELENGTH_M: Final = 0.040
PLUNGE_LENGTH_FACTOR: Final = 1.13
LOOP_LENGTH_M: Final = 0.090
LOOP_LOBES: Final = 4
RATE_MLN_MIN: Final = 20.0
GAP_SHARES: Final = (0.7, 0.3)

X: Final = np.array([1.0, 0.0, 0.0])
Y: Final = np.array([0.0, 1.0, 0.0])
Z: Final = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class PaperCase:
    """One row of Table res:eval: the configuration, with its path built for a given speed.

    ``positions_world_m`` (N, 3) and ``probe_axes_world`` (N, 3) along the path;
    ``leaks`` the leak(s) (a fitting: both sealing points of the nut).
    """

    topology: str
    path: str
    probe: str
    leaks: tuple[Leak, ...]
    positions_world_m: FloatArray
    probe_axes_world: FloatArray
    setup: str

    def times_s(self, v_m_s: float) -> FloatArray:
        """Time at each pose for constant speed ``v_m_s`` along the path."""
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(self.positions_world_m, axis=0), axis=1))]
        return np.asarray(s / v_m_s, dtype=np.float64)


PAPER_ROWS: Final[tuple[tuple[str, str, str, tuple[float, ...]], ...]] = (
    ("vertical_pipe", "straight", "axial", (10.0, 30.0)),
    ("vertical_pipe", "plunging", "axial", (10.0, 30.0)),
    ("horizontal_pipe", "straight", "horizontal", (10.0,)),
    ("horizontal_pipe", "straight", "vertical", (10.0, 30.0)),
    ("horizontal_fitting", "straight", "horizontal", (30.0,)),
    ("horizontal_fitting", "straight", "vertical", (30.0,)),
    ("horizontal_fitting", "plunging", "vertical", (10.0, 30.0)),
    ("vertical_fitting", "straight", "axial", (10.0, 30.0)),
    ("vertical_fitting", "plunging", "lateral", (30.0,)),
)
"""Rows of Table res:eval and the speeds the table lists for each (mm/s)."""

PAPER_10_MM_S: Final[dict[tuple[str, str, str], tuple[float, float]]] = {
    ("vertical_pipe", "straight", "axial"): (226.0, 21.0),
    ("vertical_pipe", "plunging", "axial"): (616.0, 24.0),
    ("horizontal_pipe", "straight", "horizontal"): (198.0, 62.0),
    ("horizontal_pipe", "straight", "vertical"): (260.0, 53.0),
    ("horizontal_fitting", "plunging", "vertical"): (498.0, 72.0),
    ("vertical_fitting", "straight", "axial"): (257.0, 57.0),
}
"""The published 10 mm/s rows (mean ± sigma, ppm) — the only dynamic data the calibration uses."""


def pipe_body(axis: FloatArray, half_length_m: float = 0.25) -> tuple[Cylinder, ...]:
    return (Cylinder(-half_length_m * axis, half_length_m * axis, TUBE_RADIUS_M),)


def union_body(axis: FloatArray, tube_m: float = 0.2) -> tuple[Cylinder, ...]:
    """The HyLok union along ``axis`` centred at the origin, with its tubes (seed catalogue dimensions)."""

    def c(a: float, b: float, r: float) -> Cylinder:
        return Cylinder(a * axis, b * axis, r)

    return (
        c(-6.0e-3, 6.0e-3, BODY_HEX_RADIUS_M),
        c(-22.6e-3, -6.5e-3, NUT_RADIUS_M),
        c(6.5e-3, 22.6e-3, NUT_RADIUS_M),
        c(-6.5e-3, -6.0e-3, 5.6e-3),
        c(6.0e-3, 6.5e-3, 5.6e-3),
        c(-22.6e-3 - tube_m, -22.6e-3, TUBE_RADIUS_M),
        c(22.6e-3, 22.6e-3 + tube_m, TUBE_RADIUS_M),
    )


def line(a: FloatArray, b: FloatArray, spacing_m: float = 0.001) -> FloatArray:
    n = max(2, math.ceil(float(np.linalg.norm(b - a)) / spacing_m) + 1)
    s = np.linspace(0.0, 1.0, n)
    return np.asarray(a + s[:, None] * (b - a), dtype=np.float64)


def _wave_factor(depth: float, lam: float) -> float:
    s = np.linspace(0.0, lam, 801)
    d = 0.5 * depth * (1 - np.cos(2 * np.pi * s / lam))
    return float(np.hypot(np.diff(s), np.diff(d)).sum() / lam)


def plunge_depth_m(lam: float = PLUNGE_WAVELENGTH_M, factor: float = PLUNGE_LENGTH_FACTOR) -> float:
    """Dip depth that makes the plunging path ``factor`` times the straight line."""
    return float(brentq(lambda d: _wave_factor(d, lam) - factor, 1e-6, lam))


def plunging_line(start: FloatArray, end: FloatArray, outward: FloatArray, near_m: float, spacing_m: float = 0.001) -> FloatArray:
    """Tip positions ``(N, 3)`` beside an axis line ``start -> end``: at ``near_m`` every wavelength, backed off between."""
    length = float(np.linalg.norm(end - start))
    u = (end - start) / length
    depth = plunge_depth_m()
    n = max(2, math.ceil(length * PLUNGE_LENGTH_FACTOR / spacing_m) + 1)
    s = np.linspace(0.0, length, n)
    d = near_m + 0.5 * depth * (1 - np.cos(2 * np.pi * s / PLUNGE_WAVELENGTH_M))
    return np.asarray(start + s[:, None] * u + d[:, None] * outward, dtype=np.float64)


def lateral_plunging_line(
    start: FloatArray, end: FloatArray, side: FloatArray, axis: FloatArray, near_m: float, spacing_m: float = 0.001
) -> FloatArray:
    """Along a vertical pipe in the near-surface zone (``near_m`` from the axis), swinging round it laterally.

    The azimuth from ``side`` follows ``phi_a sin(2 pi s / lambda)`` with the amplitude
    that makes the path :data:`PLUNGE_LENGTH_FACTOR` times the straight line.
    """
    length = float(np.linalg.norm(end - start))
    u = (end - start) / length
    w = np.cross(axis, side)
    amp_arc = float(brentq(lambda a: _sine_factor(a) - PLUNGE_LENGTH_FACTOR, 1e-6, PLUNGE_WAVELENGTH_M))
    n = max(2, math.ceil(length * PLUNGE_LENGTH_FACTOR / spacing_m) + 1)
    s = np.linspace(0.0, length, n)
    phi = (amp_arc / near_m) * np.sin(2 * np.pi * s / PLUNGE_WAVELENGTH_M)
    radial = np.cos(phi)[:, None] * side + np.sin(phi)[:, None] * w
    return np.asarray(start + s[:, None] * u + near_m * radial, dtype=np.float64)


def _sine_factor(amp: float, lam: float = PLUNGE_WAVELENGTH_M) -> float:
    s = np.linspace(0.0, lam, 801)
    y = amp * np.sin(2 * np.pi * s / lam)
    return float(np.hypot(np.diff(s), np.diff(y)).sum() / lam)


def _loop(near_m: float, depth: float, n: int) -> tuple[FloatArray, FloatArray]:
    th = np.linspace(0.0, 2 * np.pi, n)
    return th, near_m + 0.5 * depth * (1 - np.cos(LOOP_LOBES * th))


def _loop_len(near_m: float, depth: float) -> float:
    th, r = _loop(near_m, depth, 2001)
    return float(np.hypot(np.diff(r * np.cos(th)), np.diff(r * np.sin(th))).sum())


def plunging_loop(
    centre: FloatArray, axis: FloatArray, start_dir: FloatArray, near_m: float, spacing_m: float = 0.001
) -> tuple[FloatArray, FloatArray]:
    """A loop round ``axis`` at ``centre`` about :data:`LOOP_LENGTH_M` long; positions and inward probe axes ``(N, 3)``."""
    depth = (
        0.0
        if _loop_len(near_m, 0.0) >= LOOP_LENGTH_M
        else float(brentq(lambda d: _loop_len(near_m, d) - LOOP_LENGTH_M, 0.0, 0.1))
    )
    n = max(16, math.ceil(LOOP_LENGTH_M / spacing_m))
    th, r = _loop(near_m, depth, n)
    w = np.cross(axis, start_dir)
    radial = np.cos(th)[:, None] * start_dir + np.sin(th)[:, None] * w
    return np.asarray(centre + r[:, None] * radial, dtype=np.float64), np.asarray(-radial, dtype=np.float64)


def _gap_leaks(axis: FloatArray, outflow: FloatArray, body: tuple[Cylinder, ...]) -> tuple[Leak, ...]:
    """Nut a (at -axis): 0.7 at the nut-to-tube transition (r 3.4 mm), 0.3 at the nut-to-body joint (r 5.6 mm)."""
    return (
        Leak(-22.6e-3 * axis, outflow, "gap", RATE_MLN_MIN * GAP_SHARES[0], body, axis, radius_m=3.4e-3),
        Leak(-6.5e-3 * axis, outflow, "gap", RATE_MLN_MIN * GAP_SHARES[1], body, axis, radius_m=5.6e-3),
    )


def build_case(topology: str, path: str, probe: str, rate_mln_min: float = RATE_MLN_MIN) -> PaperCase:
    """The configuration of one row (see the module docstring for what each is)."""
    scale = rate_mln_min / RATE_MLN_MIN
    if topology == "vertical_pipe":
        body = pipe_body(Z)
        leak = Leak(TUBE_RADIUS_M * Y, Y, "hole", rate_mln_min, body, Z)
        a, b = np.array([0, 0, -0.10]), np.array([0, 0, 0.15])
        if path == "straight":
            pos = line(a, b) - (TUBE_RADIUS_M + STRAIGHT_STANDOFF_M) * Y
            axes = np.tile(Y, (len(pos), 1))
        else:
            pos = lateral_plunging_line(a, b, -Y, Z, TUBE_RADIUS_M + PLUNGE_NEAR_STANDOFF_M)
            radial = pos - (pos @ Z)[:, None] * Z
            axes = -radial / np.linalg.norm(radial, axis=1)[:, None]
        setup = "1 mm hole blowing +y; scan on the far side (-y), upward; probe pointing at the axis"
        return PaperCase(topology, path, probe, (leak,), pos, axes, setup)
    if topology == "horizontal_pipe":
        body = pipe_body(X)
        leak = Leak(TUBE_RADIUS_M * Y, Y, "hole", rate_mln_min, body, X)
        h = TUBE_RADIUS_M + STRAIGHT_STANDOFF_M
        pos = line(np.array([-0.1, 0, h]), np.array([0.1, 0, h]))
        axes = np.tile(-Z if probe == "vertical" else -Y, (len(pos), 1))
        setup = "1 mm hole blowing sideways (90°, +y); straight along the zenith; " + (
            "probe pointing down" if probe == "vertical" else "probe horizontal across the pipe (-y)"
        )
        return PaperCase(topology, path, probe, (leak,), pos, axes, setup)
    if topology in ("horizontal_fitting", "vertical_fitting"):
        axis = X if topology == "horizontal_fitting" else Z
        outflow = -Z if topology == "horizontal_fitting" else Y
        side = Z if topology == "horizontal_fitting" else -Y  # where the straight pass runs
        body = union_body(axis)
        leaks = tuple(
            Leak(lk.position_world_m, lk.outflow_world, lk.geometry, lk.rate_mln_min * scale, body, axis, lk.radius_m)
            for lk in _gap_leaks(axis, outflow, body)
        )
        if path == "straight":
            h = NUT_RADIUS_M + STRAIGHT_STANDOFF_M
            pos = line(-0.12 * axis + h * side, 0.06 * axis + h * side)
            probe_dir = -side if probe in ("vertical", "axial") else -Y
            axes = np.tile(probe_dir, (len(pos), 1))
            setup = "gap at nut a (0.7 tube transition / 0.3 body joint), dominant outflow " + (
                "down; straight pass above the nut" if topology == "horizontal_fitting" else "+y; straight line on the -y side"
            )
        else:
            centre = -(22.6e-3 + 2e-3) * axis
            loop, loop_axes = plunging_loop(centre, axis, side, TUBE_RADIUS_M + 2e-3)
            far = loop[0] + 0.06 * side
            approach = line(far, loop[0])[:-1]
            leave = line(loop[-1], loop[-1] + 0.06 * side)[1:]
            pos = np.vstack([approach, loop, leave])
            axes = np.vstack([np.tile(-side, (len(approach), 1)), loop_axes, np.tile(-side, (len(leave), 1))])
            setup = (
                "gap at nut a, dominant outflow "
                + ("down" if topology == "horizontal_fitting" else "+y")
                + "; plunging loop round the tube transition"
            )
        return PaperCase(topology, path, probe, leaks, pos, axes, setup)
    raise ValueError(f"unknown topology {topology!r}")


@dataclass(frozen=True)
class CaseResult:
    """One row as the simulator predicts it; :meth:`as_dict` has the CLI's keys."""

    topology: str
    path: str
    probe: str
    v_mm_s: float
    rate_mln_min: float
    mean_peak_ppm: float
    sigma_ppm: float
    sm_kons: float
    detection_rate: float
    setup: str

    def as_dict(self) -> dict[str, object]:
        return {
            "topology": self.topology,
            "path": self.path,
            "probe": self.probe,
            "v_mm_s": self.v_mm_s,
            "rate_mln_min": self.rate_mln_min,
            "mean_peak_ppm": round(self.mean_peak_ppm, 1),
            "sigma_ppm": round(self.sigma_ppm, 1),
            "sm_kons": round(self.sm_kons, 2),
            "detection_rate": round(self.detection_rate, 3),
        }


PAPER_REPETITIONS: Final = 20
PAPER_SEED: Final = 20240601


def run_case(
    topology: str,
    path: str,
    probe: str,
    v_mm_s: float,
    rate_mln_min: float = RATE_MLN_MIN,
    repetitions: int = PAPER_REPETITIONS,
    seed: int = PAPER_SEED,
    sensor: SensorProfile | None = None,
    params: FieldParams | None = None,
) -> CaseResult:
    """Simulate one row: ``repetitions`` seeded passes at ``v_mm_s``; sigma is the sample std."""
    from simulator.calibration import CALIBRATION
    from simulator.ensemble import combined_peaks
    from simulator.sensor import XXS_H2

    sens = XXS_H2 if sensor is None else sensor
    prm = CALIBRATION if params is None else params
    case = build_case(topology, path, probe, rate_mln_min)
    t = case.times_s(v_mm_s * 1e-3)
    pk = combined_peaks(
        case.positions_world_m, t, case.leaks, sens, repetitions, seed, probe_axes_world=case.probe_axes_world, params=prm
    )
    sigma = float(np.std(pk, ddof=1)) if len(pk) > 1 else 0.0
    return CaseResult(
        topology, path, probe, float(v_mm_s), float(rate_mln_min), float(pk.mean()), sigma,
        sm_kons(pk, sens.threshold_ppm), float(np.mean(pk > sens.threshold_ppm)), case.setup,
    )  # fmt: skip


def run_paper_cases(repetitions: int = PAPER_REPETITIONS, seed: int = PAPER_SEED) -> list[CaseResult]:
    """Every row of Table res:eval at both 10 and 30 mm/s (XXS-H2, 20 mln/min)."""
    out = []
    for topology, path, probe, _ in PAPER_ROWS:
        for v in (10.0, 30.0):
            out.append(run_case(topology, path, probe, v, repetitions=repetitions, seed=seed))
    return out

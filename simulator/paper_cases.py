"""The configurations of the paper's Table res:eval, set up as the paper describes them.

All at 20 mln/min forming gas with the XXS-H2 cell; 1/4 in tube (OD 6.35 mm);
the HyLok CUA-4-STEL union of the seed catalogue (nut hex circumradius 7.14 mm).

Setups (the paper gives the topology, path and probe; what it leaves open is
fixed here and documented in docs/physics.md):

- **vertical pipe** — 1 mm hole blowing horizontally (+y); the scan line is on the
  *far* side (-y), facing away from the leak (paper Sec. res:dynamic:vertical),
  from 100 mm below to 150 mm above the leak, upward, probe at the axis.
  Straight: 5 mm stand-off. Plunging ("laterally plunging"):
  :func:`rules.path_shapes.plunging_line` on the same side — the tip runs at the
  straight scan's 5 mm and dips radially into the near-surface zone (2 mm) and out
  again on a ~12.5 mm wavelength, 13 % longer than the straight line (paper Sec.
  res:eval).
- **horizontal pipe** — 1 mm hole at 0, 90 and 180° from the upward vertical
  (paper Sec. res:dynamic:orientation: the outflow direction is a further variable
  of these passes), pooled in one row; straight scan along the top zenith at 5 mm
  stand-off, ±100 mm. Vertical probe points down; horizontal probe points across
  the pipe, away from the 90° hole.
- **fittings** — a gap leak at one nut (no ferrules), split 0.7 / 0.3 between the
  nut-to-tube transition (dominant, paper Sec. res:static) and the nut-to-body
  joint; dominant outflow downward on the horizontal fitting and on the far side
  of the scan line on the vertical one (the worst cases). Straight: 5 mm above
  (or beside) the nut, from 100 mm before to 80 mm after the leaking nut
  (start and end segments outside the leak's influence, paper Sec. methods:protocols).
  Plunging loop: :func:`rules.path_shapes.plunging_loop`, about 90 mm per sealing
  point (paper Sec. res:eval), once round the tube transition at 2 mm stand-off,
  3.5 mm outside the nut face (where the planner puts it so the probe rod clears
  the nut), entered from and left toward 60 mm away on a horizontal line from the
  -y side (not from above, through the plume rising off the nut).

The measurement protocol (paper Sec. methods:protocols: "each path was extended by
start and end segments outside the leak influence"): every path starts where the
leak's field is nil, and ends with the probe backing off :data:`END_BACKOFF_M`
(30 mm) along its axis, at the pass speed, so the sensor's tail (delay + 5 tau,
during which :mod:`simulator.passes` holds the probe at the last pose) settles on
clean air. ``planner.verify`` does the same by taking the probe out of the field
after a component's last pose, and :func:`rules.velocity.retained_fraction_profile`
by feeding zero input after the profile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from rules.margin import sm_kons
from rules.path_shapes import plunging_line, plunging_loop, straight_line
from simulator.bodies import Cylinder
from simulator.calibration import FieldParams
from simulator.leaks import Leak
from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray

TUBE_RADIUS_M: Final = 0.00635 / 2
NUT_RADIUS_M: Final = 0.00714
BODY_HEX_RADIUS_M: Final = 0.00635
STRAIGHT_STANDOFF_M: Final = 0.005
"""Straight scans keep clear of the surface (the 6 mm probe, positioning tolerance); only plunging enters the near zone."""
PLUNGE_NEAR_STANDOFF_M: Final = 0.002
"""The near-surface zone a plunging path dips into: the planner's default stand-off (planner.generation)."""
NUT_FACE_M: Final = 22.6e-3
"""Axial distance of the outer nut face (nut-to-tube transition) from the union's centre."""
TRANSITION_RADIUS_M: Final = 3.4e-3
LOOP_AXIAL_SHIFT_M: Final = 0.0035
"""The loop's plane off the nut face: probe radius 3 mm + 0.5 mm, the planner's first collision-free shift."""
PATH_SPACING_M: Final = 0.001
END_BACKOFF_M: Final = 0.03
"""The end segment (paper Sec. methods:protocols: 'each path was extended by start and end segments outside the leak
influence'): after the last pose the probe backs off this far along its axis, away from the surface, at the pass
speed, so the sensor's tail (delay + 5 tau) settles on clean air instead of holding the probe at the last pose."""
APPROACH_M: Final = 0.06
"""A loop is entered from and left toward this far out, on a horizontal line (out of the rising plume)."""
HORIZONTAL_PIPE_OUTFLOWS_DEG: Final = (0.0, 90.0, 180.0)
"""Outflow angles from the upward vertical of the horizontal-pipe hole (paper Sec. res:dynamic:orientation)."""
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
    pooled_leaks: tuple[tuple[Leak, ...], ...] = ()
    """Alternative leak configurations pooled in one row (repetitions split evenly); empty: ``leaks`` only."""

    @property
    def leak_sets(self) -> tuple[tuple[Leak, ...], ...]:
        return self.pooled_leaks or (self.leaks,)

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


def line(a: FloatArray, b: FloatArray, spacing_m: float = PATH_SPACING_M) -> FloatArray:
    """Tip positions ``(N, 3)`` from ``a`` to ``b`` at most ``spacing_m`` apart (the shape of :func:`rules.path_shapes.straight_line`)."""
    return straight_line(a, b, b - a, spacing_m)[0]


def _gap_leaks(axis: FloatArray, outflow: FloatArray, body: tuple[Cylinder, ...], rate_mln_min: float) -> tuple[Leak, ...]:
    """Nut a (at -axis): 0.7 at the nut-to-tube transition (r 3.4 mm), 0.3 at the nut-to-body joint (r 5.6 mm)."""
    return (
        Leak(-NUT_FACE_M * axis, outflow, "gap", rate_mln_min * GAP_SHARES[0], body, axis, radius_m=TRANSITION_RADIUS_M),
        Leak(-6.5e-3 * axis, outflow, "gap", rate_mln_min * GAP_SHARES[1], body, axis, radius_m=5.6e-3),
    )


def _outflow(theta_deg: float, up: FloatArray, side: FloatArray) -> FloatArray:
    th = math.radians(theta_deg)
    return np.asarray(math.cos(th) * up + math.sin(th) * side, dtype=np.float64)


def _with_end_segment(pos: FloatArray, axes: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The path ``(N, 3)`` with its probe axes ``(N, 3)``, extended by the end segment: :data:`END_BACKOFF_M` back along the last axis."""
    back, _ = straight_line(pos[-1], pos[-1] - END_BACKOFF_M * axes[-1], axes[-1], PATH_SPACING_M)
    return np.vstack([pos, back[1:]]), np.vstack([axes, np.tile(axes[-1], (len(back) - 1, 1))])


def build_case(topology: str, path: str, probe: str, rate_mln_min: float = RATE_MLN_MIN) -> PaperCase:
    """The configuration of one row (see the module docstring for what each is).

    Paths come from :mod:`rules.path_shapes`, the builders the planner uses, so the
    simulator validates exactly the shapes the planner generates.
    """
    if topology == "vertical_pipe":
        body = pipe_body(Z)
        leak = Leak(TUBE_RADIUS_M * Y, Y, "hole", rate_mln_min, body, Z)
        a, b = np.array([0.0, 0.0, -0.10]), np.array([0.0, 0.0, 0.15])
        if path == "straight":
            off = -(TUBE_RADIUS_M + STRAIGHT_STANDOFF_M) * Y
            pos, axes = straight_line(a + off, b + off, Y, PATH_SPACING_M)
        else:
            pos, axes = plunging_line(a, b, -Y, TUBE_RADIUS_M + PLUNGE_NEAR_STANDOFF_M, PATH_SPACING_M)
        setup = (
            "1 mm hole blowing +y at z = 0; scan on the far side (-y) from z = -100 to +150 mm, upward, probe at the axis; "
            + (
                f"straight at {STRAIGHT_STANDOFF_M * 1e3:g} mm stand-off"
                if path == "straight"
                else f"plunging (rules.path_shapes.plunging_line): radial dips to {PLUNGE_NEAR_STANDOFF_M * 1e3:g} mm"
            )
        )
        return PaperCase(topology, path, probe, (leak,), *_with_end_segment(pos, axes), setup)
    if topology == "horizontal_pipe":
        body = pipe_body(X)
        sets = tuple(
            (Leak(TUBE_RADIUS_M * n, n, "hole", rate_mln_min, body, X),)
            for n in (_outflow(d, Z, Y) for d in HORIZONTAL_PIPE_OUTFLOWS_DEG)
        )
        h = TUBE_RADIUS_M + STRAIGHT_STANDOFF_M
        pointing = -Z if probe == "vertical" else -Y
        pos, axes = straight_line(np.array([-0.1, 0, h]), np.array([0.1, 0, h]), pointing, PATH_SPACING_M)
        setup = (
            "1 mm hole at 0/90/180° (pooled: repetitions split evenly, sigma over all passes); straight along the zenith "
            f"at {STRAIGHT_STANDOFF_M * 1e3:g} mm, ±100 mm; "
            + ("probe pointing down" if probe == "vertical" else "probe horizontal across the pipe (-y, away from the 90° hole)")
        )
        return PaperCase(topology, path, probe, sets[1], *_with_end_segment(pos, axes), setup, sets)
    if topology in ("horizontal_fitting", "vertical_fitting"):
        axis = X if topology == "horizontal_fitting" else Z
        outflow = -Z if topology == "horizontal_fitting" else Y
        side = Z if topology == "horizontal_fitting" else -Y  # where the straight pass runs
        body = union_body(axis)
        leaks = _gap_leaks(axis, outflow, body, rate_mln_min)
        if path == "straight":
            h = NUT_RADIUS_M + STRAIGHT_STANDOFF_M
            probe_dir = -side if probe in ("vertical", "axial") else -Y
            pos, axes = straight_line(-0.12 * axis + h * side, 0.06 * axis + h * side, probe_dir, PATH_SPACING_M)
            setup = "gap at nut a (0.7 tube transition / 0.3 body joint), dominant outflow " + (
                "down; straight pass above the nut" if topology == "horizontal_fitting" else "+y; straight line on the -y side"
            )
            pos, axes = _with_end_segment(pos, axes)
        else:
            centre = -(NUT_FACE_M + LOOP_AXIAL_SHIFT_M) * axis
            # Entered and left radially on a horizontal line from the -y side (the scan side of the vertical
            # fitting): from above, the approach and the leave would run through the plume rising off the nut.
            entry = -Y
            loop, loop_axes = plunging_loop(centre, axis, TRANSITION_RADIUS_M + PLUNGE_NEAR_STANDOFF_M, PATH_SPACING_M, entry)
            loop, loop_axes = np.vstack([loop, loop[:1]]), np.vstack([loop_axes, loop_axes[:1]])  # close the loop
            approach, _ = straight_line(loop[0] + APPROACH_M * entry, loop[0], -entry, PATH_SPACING_M)
            leave, _ = straight_line(loop[-1], loop[-1] + APPROACH_M * entry, -entry, PATH_SPACING_M)
            pos = np.vstack([approach[:-1], loop, leave[1:]])
            axes = np.vstack([np.tile(-entry, (len(approach) - 1, 1)), loop_axes, np.tile(-entry, (len(leave) - 1, 1))])
            setup = (
                "gap at nut a, dominant outflow "
                + ("down" if topology == "horizontal_fitting" else "+y")
                + "; plunging loop (rules.path_shapes.plunging_loop) round the tube transition, "
                f"{LOOP_AXIAL_SHIFT_M * 1e3:g} mm off the nut face, dipping to {PLUNGE_NEAR_STANDOFF_M * 1e3:g} mm"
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
    sets = case.leak_sets
    counts = [repetitions // len(sets) + (1 if k < repetitions % len(sets) else 0) for k in range(len(sets))]
    pk = np.concatenate([
        combined_peaks(case.positions_world_m, t, leaks, sens, n, seed + k, probe_axes_world=case.probe_axes_world, params=prm)
        for k, (leaks, n) in enumerate(zip(sets, counts, strict=True)) if n > 0
    ])  # fmt: skip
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

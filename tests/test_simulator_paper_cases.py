"""The paper's dynamic findings, reproduced by the calibrated simulator.

Only the 10 mm/s rows were used for calibration; the 30 mm/s checks here are
the paper's *qualitative* statements (its 30 mm/s values are withheld).
"""

from __future__ import annotations

import numpy as np
import pytest

from simulator.ensemble import combined_peaks
from simulator.leaks import Leak
from simulator.paper_cases import PAPER_10_MM_S, TUBE_RADIUS_M, X, Z, pipe_body, run_case
from simulator.sensor import ASM_310


@pytest.mark.parametrize(
    "key",
    sorted(PAPER_10_MM_S),
)
def test_10_mm_s_rows_within_the_reported_scatter(key: tuple[str, str, str]) -> None:
    mean_p, sigma_p = PAPER_10_MM_S[key]
    r = run_case(*key, 10.0)
    assert abs(r.mean_peak_ppm - mean_p) <= sigma_p, (key, r.mean_peak_ppm, mean_p, sigma_p)


def test_vertical_pipe_straight_fails_at_30() -> None:
    """Paper Sec. res:dynamic:vertical: at 30 mm/s and 20 mln/min the straight scan fails.

    Met marginally (SM_kons ~0.90; on an earlier calibration 0.91-1.00 over other seeds): see docs/physics.md
    'Known gaps' (a).
    """
    fast = run_case("vertical_pipe", "straight", "axial", 30.0)
    assert fast.sm_kons < 1.0


def test_vertical_pipe_straight_loses_margin_markedly_at_30() -> None:
    """The far-side reading at 5 mm is the wrap near the leak height (short along the pipe): the margin halves."""
    slow = run_case("vertical_pipe", "straight", "axial", 10.0)
    fast = run_case("vertical_pipe", "straight", "axial", 30.0)
    assert slow.sm_kons > 1.0
    assert fast.sm_kons < 0.6 * slow.sm_kons


def test_vertical_pipe_straight_loses_margin_with_speed() -> None:
    """The part of the finding the model meets: the margin falls markedly from 10 to 30 mm/s."""
    slow = run_case("vertical_pipe", "straight", "axial", 10.0)
    fast = run_case("vertical_pipe", "straight", "axial", 30.0)
    assert slow.detection_rate == 1.0  # paper: at 10 mm/s every repetition exceeded 100 ppm
    assert fast.sm_kons < slow.sm_kons


@pytest.mark.xfail(
    strict=True,
    reason="model gap: at 30 mm/s the zenith pass reads 94-124 ppm per direction (sideways and downward holes below "
    "100), so some passes fall below 100 (they all detect at 10 mm/s); see docs/physics.md 'Known gaps'",
)
def test_horizontal_pipe_vertical_probe_detects_every_direction_at_30() -> None:
    """Paper Sec. res:dynamic:orientation: the vertical probe detected every combination above 100 ppm."""
    r = run_case("horizontal_pipe", "straight", "vertical", 30.0, repetitions=30)
    assert r.detection_rate == 1.0


def test_horizontal_probe_reads_less_than_the_vertical_probe_on_the_zenith() -> None:
    """Tilt capture (Sec. res:static:angle): a probe parallel to the pipe's surface draws partly from the gas-poor
    half-space, so the horizontal probe's 10 mm/s row reads ~25 % less than the vertical probe's (paper: 198 vs 260)."""
    horizontal = run_case("horizontal_pipe", "straight", "horizontal", 10.0)
    vertical = run_case("horizontal_pipe", "straight", "vertical", 10.0)
    assert 0.65 < horizontal.mean_peak_ppm / vertical.mean_peak_ppm < 0.85


def test_horizontal_probe_is_less_reliable_than_the_vertical_probe_at_30() -> None:
    """Paper Sec. res:dynamic:orientation: the horizontal probe was reliable only at 10 mm/s, the vertical one detected
    every combination; a qualitative statement (no 30 mm/s value is used), checked after the fit."""
    horizontal = run_case("horizontal_pipe", "straight", "horizontal", 30.0)
    vertical = run_case("horizontal_pipe", "straight", "vertical", 30.0)
    assert horizontal.sm_kons < vertical.sm_kons
    assert horizontal.detection_rate < vertical.detection_rate


def test_every_pass_starts_and_ends_outside_the_leak_influence() -> None:
    """Paper Sec. methods:protocols: 'each path was extended by start and end segments outside the leak influence'.

    The sensor's tail (delay + 5 tau) holds the probe at the last pose, so a path that ended in the plume would
    register that dwell (the vertical plunging line used to end 2 mm off the wall, in the wall layer, at ~625 ppm).
    """
    from simulator.fields import AnalyticLeakField, SuperposedField
    from simulator.paper_cases import PAPER_ROWS, build_case
    from simulator.sensor import XXS_H2

    for topology, path, probe, _ in PAPER_ROWS:
        case = build_case(topology, path, probe)
        for leaks in case.leak_sets:
            field = SuperposedField([AnalyticLeakField(lk, XXS_H2) for lk in leaks])
            ends = [0, len(case.positions_world_m) - 1]
            c, _ = field.concentration_and_intensity(case.positions_world_m[ends], case.probe_axes_world[ends])
            assert c.max() < 1.0, (topology, path, probe, c)


def test_vertical_plunging_row_is_the_pass_not_an_end_dwell() -> None:
    """A further 30 mm back-off after the end segment leaves the mean plume's registered peak where it is."""
    from rules.path_shapes import straight_line
    from simulator.calibration import CALIBRATION
    from simulator.paper_cases import Y, build_case
    from simulator.sensor import XXS_H2

    mean_plume = CALIBRATION.with_values(intensity_attached=0.0, intensity_free=0.0)
    case = build_case("vertical_pipe", "plunging", "axial")
    pos, axes = case.positions_world_m, case.probe_axes_world
    off, _ = straight_line(pos[-1], pos[-1] - 0.03 * Y, axes[-1], 0.001)
    longer, longer_axes = np.vstack([pos, off[1:]]), np.vstack([axes, np.tile(axes[-1], (len(off) - 1, 1))])
    peaks = []
    for p, a in ((pos, axes), (longer, longer_axes)):
        t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))] / 0.01
        peaks.append(combined_peaks(p, t, case.leaks, XXS_H2, 1, 0, probe_axes_world=a, params=mean_plume)[0])
    assert peaks[1] == pytest.approx(peaks[0], rel=1e-3)


@pytest.mark.parametrize("outflow", [0, 1, 2])
def test_horizontal_pipe_vertical_probe_detects_every_direction_at_10(outflow: int) -> None:
    """Sec. res:static / res:dynamic:orientation: the zenith pass detects every outflow direction (10 mm/s)."""
    from rules.margin import sm_kons
    from simulator.paper_cases import build_case
    from simulator.sensor import XXS_H2

    case = build_case("horizontal_pipe", "straight", "vertical")
    pk = combined_peaks(
        case.positions_world_m, case.times_s(0.01), case.leak_sets[outflow], XXS_H2, 20, 7,
        probe_axes_world=case.probe_axes_world,
    )  # fmt: skip
    assert pk.min() > XXS_H2.threshold_ppm
    assert sm_kons(pk, XXS_H2.threshold_ppm) > 1.3


def test_plunging_path_stays_far_above_threshold_with_weak_speed_dependence() -> None:
    slow = run_case("vertical_pipe", "plunging", "axial", 10.0)
    fast = run_case("vertical_pipe", "plunging", "axial", 30.0)
    assert fast.sm_kons > 2.0
    assert fast.detection_rate == 1.0
    straight_slow = run_case("vertical_pipe", "straight", "axial", 10.0)
    straight_fast = run_case("vertical_pipe", "straight", "axial", 30.0)
    assert fast.mean_peak_ppm / slow.mean_peak_ppm > straight_fast.mean_peak_ppm / straight_slow.mean_peak_ppm


def test_mass_spectrometer_shows_no_systematic_decline_10_to_200_mm_s() -> None:
    leak = Leak(TUBE_RADIUS_M * Z, Z, "hole", 20.0, pipe_body(X, 0.6), X)
    x = np.linspace(-0.3, 0.3, 301)
    pos = np.c_[x, np.zeros_like(x), np.full_like(x, TUBE_RADIUS_M + 0.003)]
    means = []
    for v in (0.01, 0.05, 0.1, 0.2):
        pk = combined_peaks(pos, (x - x[0]) / v, [leak], ASM_310, 10, seed=5, dt_s=0.005)
        means.append(pk.mean())
        assert pk.min() > 5 * ASM_310.threshold_ppm  # far above the 50 ppm threshold
    assert min(means) > 0.75 * max(means)


def test_straight_scans_lose_margin_with_speed_everywhere() -> None:
    """The pattern of Table res:eval: straight paths lose margin from 10 to 30 mm/s."""
    for key in (
        ("vertical_pipe", "straight", "axial"),
        ("horizontal_pipe", "straight", "vertical"),
        ("vertical_fitting", "straight", "axial"),
    ):
        assert run_case(*key, 30.0).sm_kons < run_case(*key, 10.0).sm_kons


def test_paper_cases_are_reproducible_with_a_fixed_seed() -> None:
    a = run_case("horizontal_pipe", "straight", "vertical", 10.0, repetitions=5, seed=9)
    b = run_case("horizontal_pipe", "straight", "vertical", 10.0, repetitions=5, seed=9)
    assert a == b


def test_paper_case_standoffs_are_the_planners_defaults() -> None:
    """The simulator checks the planner's paths at the planner's stand-offs (planner.generation.GenerationOptions)."""
    from planner.generation import GenerationOptions
    from simulator.paper_cases import PLUNGE_NEAR_STANDOFF_M, STRAIGHT_STANDOFF_M

    opts = GenerationOptions()
    assert STRAIGHT_STANDOFF_M == opts.straight_standoff_m == 0.005
    assert PLUNGE_NEAR_STANDOFF_M == opts.standoff_m == 0.002


def test_plunging_dips_run_from_the_straight_scan_into_the_near_zone() -> None:
    """rules.path_shapes: the plunging path's dip depth is the straight scan's stand-off less the near zone's."""
    from planner.generation import GenerationOptions
    from rules.path_shapes import PLUNGING_DEPTH_M

    opts = GenerationOptions()
    assert pytest.approx(opts.straight_standoff_m - opts.standoff_m) == PLUNGING_DEPTH_M

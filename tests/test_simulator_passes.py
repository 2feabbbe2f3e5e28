"""Passes, the streaming sensor, batched ensembles and detection."""

from __future__ import annotations

import numpy as np
import pytest

from simulator.ensemble import combined_peaks, detection_rate, ensemble_peaks, reach_m
from simulator.fields import AnalyticLeakField, MeasuredGridField
from simulator.leaks import Leak
from simulator.paper_cases import TUBE_RADIUS_M, X, Z, pipe_body
from simulator.passes import simulate_pass
from simulator.sensor import ASM_310, XXS_H2

R = TUBE_RADIUS_M


def up_hole(rate: float = 20.0) -> Leak:
    return Leak(R * Z, Z, "hole", rate, pipe_body(X), X)


def zenith_line(v_m_s: float, half_m: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    x = np.linspace(-half_m, half_m, 201)
    pos = np.c_[x, np.zeros_like(x), np.full_like(x, R + 0.005)]
    return pos, (x - x[0]) / v_m_s


def test_peak_registered_behind_the_leak_by_the_delay() -> None:
    field = AnalyticLeakField(up_hole(), XXS_H2)
    pos, t = zenith_line(0.02, 0.3)
    r = simulate_pass(pos, t, field, XXS_H2)
    behind_m = r.peak_position_world_m[0] - 0.0
    assert 0.17 < behind_m < 0.3  # ≈ 200 mm at 20 mm/s (DESIGN §4)
    assert abs(r.source_position_world_m[0]) < 0.1
    assert r.peak_ppm == pytest.approx(r.reading_ppm.max())
    assert r.c_tip_ppm.max() > r.peak_ppm


def test_dwell_raises_the_reading_toward_static() -> None:
    field = AnalyticLeakField(up_hole(), XXS_H2)
    p = np.array([0.0, 0.0, R + 0.005])
    c_static = field.concentration(p[None])[0]
    step = np.array([0.05, 0.0, 0.0])
    pos = np.array([p - step, p, p, p + step])
    t = np.array([0.0, 5.0, 5.0 + 60.0, 70.0])
    r = simulate_pass(pos, t, field, XXS_H2)
    assert r.peak_ppm == pytest.approx(c_static, rel=0.02)
    moving = simulate_pass(pos[[0, 1, 3]], t[[0, 1, 3]] * np.array([1, 1, 10 / 70]), field, XXS_H2)
    assert moving.peak_ppm < 0.9 * r.peak_ppm


def test_pass_input_errors() -> None:
    field = AnalyticLeakField(up_hole(), XXS_H2)
    with pytest.raises(ValueError, match="must not decrease"):
        simulate_pass(np.zeros((3, 3)), np.array([0.0, 2.0, 1.0]), field, XXS_H2)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        simulate_pass(np.zeros((3, 2)), np.zeros(3), field, XXS_H2)


def test_ensemble_shapes_seeds_and_reach() -> None:
    pos, t = zenith_line(0.01)
    leaks = [up_hole(), Leak(np.array([0.5, 0, R]), Z, "hole", 20.0, pipe_body(X), X)]
    a = ensemble_peaks(pos, t, leaks, XXS_H2, 8, seed=3)
    b = ensemble_peaks(pos, t, leaks, XXS_H2, 8, seed=3)
    assert a.shape == (2, 8)
    assert np.array_equal(a, b)
    assert np.all(a[1] == 0.0)  # out of reach: never evaluated
    assert a[0].std() > 0
    assert 0.01 < reach_m(up_hole(), XXS_H2) < 0.5
    assert detection_rate(a, 100.0).shape == (2,)
    assert combined_peaks(pos, t, leaks, XXS_H2, 8, seed=3) == pytest.approx(a[0], rel=1e-9)


@pytest.mark.parametrize(
    "key",
    [
        ("vertical_pipe", "straight", "axial"),
        ("vertical_pipe", "plunging", "axial"),
        ("horizontal_pipe", "straight", "vertical"),
        ("horizontal_pipe", "straight", "horizontal"),
        ("horizontal_fitting", "plunging", "vertical"),
        ("vertical_fitting", "straight", "axial"),
    ],
)
def test_local_grid_lookup_is_within_2_percent_of_the_direct_evaluation(key: tuple[str, str, str]) -> None:
    """The cached local grid (trilinear, 0.5 mm) against the direct puff sum: registered peaks of the paper cases."""
    from simulator.paper_cases import build_case

    case = build_case(*key)
    for leaks in case.leak_sets:
        for v in (0.01, 0.03):
            t = case.times_s(v)
            kw = {"probe_axes_world": case.probe_axes_world}
            grid = ensemble_peaks(case.positions_world_m, t, leaks, XXS_H2, 4, 1, lookup="grid", **kw)
            direct = ensemble_peaks(case.positions_world_m, t, leaks, XXS_H2, 4, 1, lookup="direct", **kw)
            assert grid == pytest.approx(direct, rel=0.02, abs=1.0), (key, v)


def test_ensemble_agrees_with_simulate_pass_on_the_mean_plume() -> None:
    pos, t = zenith_line(0.01)
    field = AnalyticLeakField(up_hole(), XXS_H2)
    exact = simulate_pass(pos, t, field, XXS_H2, dt_s=0.05).peak_ppm
    params = field.params.with_values(intensity_attached=0.0, intensity_free=0.0)
    fast = ensemble_peaks(pos, t, [up_hole()], XXS_H2, 1, seed=0, params=params)[0, 0]
    assert fast == pytest.approx(exact, rel=0.03)


def test_measured_grid_in_a_pass() -> None:
    x = np.linspace(-0.05, 0.05, 11)
    X_, Y_, Z_ = np.meshgrid(x, x, x, indexing="ij")
    g = MeasuredGridField(x, x, x, 500.0 * np.exp(-(X_**2 + Y_**2 + Z_**2) / 2e-4))
    pos = np.c_[np.linspace(-0.05, 0.05, 51), np.zeros(51), np.zeros(51)]
    r = simulate_pass(pos, (pos[:, 0] + 0.05) / 0.001, g, ASM_310)
    assert r.peak_ppm == pytest.approx(500.0, rel=0.05)


def test_local_grid_memory_is_bounded(monkeypatch: pytest.MonkeyPatch) -> None:
    """The lazily filled grids drop their least recently used bricks to stay within the budget."""
    import simulator.ensemble as ens

    monkeypatch.setattr(ens, "GRID_MEMORY_BUDGET_BYTES", 40 * ens._BRICK_BYTES)
    ens._grids.clear()
    pos, t = zenith_line(0.02)
    for dz in (0.0, 0.002, 0.004):
        ensemble_peaks(pos + np.array([0.0, 0.0, dz]), t, [up_hole()], XXS_H2, 2, seed=1, lookup="grid")
        assert ens.grid_cache_nbytes() <= 40 * ens._BRICK_BYTES
    grid = ensemble_peaks(pos, t, [up_hole()], XXS_H2, 2, seed=1, lookup="grid")
    direct = ensemble_peaks(pos, t, [up_hole()], XXS_H2, 2, seed=1, lookup="direct")
    assert grid == pytest.approx(direct, rel=0.02)
    ens._grids.clear()

"""The path geometries of rules.path_shapes: the plunging line and the plunging loop."""

from __future__ import annotations

import numpy as np
import pytest

from rules.path_shapes import (
    LOOP_LENGTH_PER_POINT_M,
    PLUNGING_DEPTH_M,
    PLUNGING_LENGTH_FACTOR,
    PLUNGING_POSES_PER_PERIOD,
    PLUNGING_WAVELENGTH_M,
    plunging_line,
    plunging_loop,
    polyline_length_m,
)

NEAR = 0.00635 / 2 + 0.002


@pytest.mark.parametrize("spacing", [0.001, 0.005])
def test_plunging_line_dips_from_the_straight_scan_into_the_near_zone(spacing: float) -> None:
    a, b = np.zeros(3), np.array([0.0, 0.0, 0.25])
    pos, axes = plunging_line(a, b, np.array([0.0, -1.0, 0.0]), NEAR, spacing)
    d = -pos[:, 1]
    assert d.min() == pytest.approx(NEAR)
    assert d.max() == pytest.approx(NEAR + PLUNGING_DEPTH_M, rel=0.02)  # never farther out than the straight scan
    periods = round(0.25 / PLUNGING_WAVELENGTH_M)
    assert np.sum(np.isclose(d, NEAR)) == periods + 1  # every dip is a pose, the path starts and ends in one
    assert len(pos) >= periods * PLUNGING_POSES_PER_PERIOD + 1
    assert np.allclose(axes, [0.0, 1.0, 0.0])  # pointing at the axis
    # About 13 % longer than the line (paper Sec. res:eval), within the sampling's chord loss.
    assert polyline_length_m(pos) == pytest.approx(PLUNGING_LENGTH_FACTOR * 0.25, rel=0.02)


def test_plunging_wavelength_follows_from_the_depth_and_the_13_percent() -> None:
    assert pytest.approx(0.003) == PLUNGING_DEPTH_M
    assert 0.011 < PLUNGING_WAVELENGTH_M < 0.014


def test_plunging_loop_is_about_90_mm() -> None:
    pos, _ = plunging_loop(np.zeros(3), np.array([1.0, 0.0, 0.0]), 0.0054, 0.001)
    assert polyline_length_m(np.vstack([pos, pos[:1]])) == pytest.approx(LOOP_LENGTH_PER_POINT_M, rel=0.03)

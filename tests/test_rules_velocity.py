"""F_v model, backward and dwell design (paper Sec. rules:model)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rules.velocity import (
    REPRESENTATIVE_BASE_M,
    dwell_time_for_margin,
    f_v,
    lag_response,
    max_speed_for_margin,
    retained_fraction_profile,
    retained_fraction_triangle,
)
from simulator.sensor import XXS_H2


def test_paper_anchor_70_and_21_percent_at_20_mm_s() -> None:
    assert retained_fraction_triangle(1.0, 0.020) == pytest.approx(0.70, abs=0.01)
    assert retained_fraction_triangle(8.0, 0.020) == pytest.approx(0.21, abs=0.01)


def test_closed_form_matches_numeric_lag_over_the_triangle() -> None:
    s = np.linspace(0.0, 0.05, 2001)
    c = np.clip(1.0 - np.abs(s - 0.025) / (REPRESENTATIVE_BASE_M / 2), 0.0, None)
    for t90 in (1.0, 2.0, 4.0, 8.0):
        for v in (0.005, 0.02, 0.1):
            assert retained_fraction_profile(c, s, v, t90) == pytest.approx(retained_fraction_triangle(t90, v), rel=2e-3)


def test_f_v_of_a_profile_equals_one_over_retained() -> None:
    s = np.linspace(0.0, 0.05, 201)
    c = np.clip(1.0 - np.abs(s - 0.025) / 0.0183, 0.0, None)
    assert f_v(8.0, 0.02, c_along_path_ppm=c, s_m=s) == pytest.approx(1 / 0.209, rel=0.01)
    with pytest.raises(ValueError, match="s_m is required"):
        f_v(8.0, 0.02, c_along_path_ppm=c)


def test_longer_plume_permits_higher_speed() -> None:
    """The paper's caveat: F_v is field-specific; a longer high stretch loses less."""
    assert retained_fraction_triangle(8.0, 0.02, 0.2) > retained_fraction_triangle(8.0, 0.02, 0.0366)


@settings(max_examples=60, deadline=None)
@given(
    t90=st.floats(0.05, 20.0),
    v=st.floats(1e-4, 0.5),
    dv=st.floats(1e-4, 0.5),
    dt90=st.floats(0.01, 10.0),
)
def test_f_v_at_least_one_and_monotone(t90: float, v: float, dv: float, dt90: float) -> None:
    fv = f_v(t90, v)
    assert fv >= 1.0
    assert f_v(t90, v + dv) >= fv - 1e-12
    assert f_v(t90 + dt90, v) >= fv - 1e-12


def test_lag_response_is_exact_at_coarse_steps() -> None:
    y = lag_response(np.ones(5), dt_s=2.0, t90_s=7.9)
    tau = 7.9 / math.log(10)
    assert y[-1] == pytest.approx(1 - math.exp(-10.0 / tau), rel=1e-12)


def test_max_speed_for_margin_bisects_the_triangle() -> None:
    c0 = 1000.0

    def peak(v: float) -> float:
        return c0 * retained_fraction_triangle(8.0, v)

    v, margin = max_speed_for_margin(peak, 100.0, 3.0, 0.001, 0.1)
    assert margin >= 3.0
    assert peak(v + 2e-4) / 100.0 < 3.0
    # unreachable: returns v_min and the (too small) margin there
    v2, m2 = max_speed_for_margin(peak, 100.0, 50.0, 0.001, 0.1)
    assert v2 == 0.001 and m2 < 50.0
    # everything passes: v_max
    v3, _ = max_speed_for_margin(peak, 100.0, 0.1, 0.001, 0.1)
    assert v3 == 0.1
    with pytest.raises(ValueError, match="v_max_m_s"):
        max_speed_for_margin(peak, 100.0, 1.0, 0.1, 0.01)


def test_dwell_time_for_margin() -> None:
    t = dwell_time_for_margin(400.0, XXS_H2, 100.0, 2.0)
    assert t is not None
    tau = XXS_H2.t90_s / math.log(10)
    assert t == pytest.approx(XXS_H2.delay_s + tau * math.log(2.0))
    assert dwell_time_for_margin(150.0, XXS_H2, 100.0, 2.0) is None
    assert dwell_time_for_margin(400.0, XXS_H2, 100.0, 2.0, reading_at_start_ppm=250.0) == 0.0


def test_bad_inputs_say_what_came() -> None:
    with pytest.raises(ValueError, match="v_m_s"):
        retained_fraction_triangle(1.0, -1.0)
    with pytest.raises(ValueError, match="base_m"):
        retained_fraction_triangle(1.0, 0.01, 0.0)

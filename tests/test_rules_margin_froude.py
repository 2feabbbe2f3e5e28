"""SM_kons (paper Eq. res:sm) and the densimetric Froude number (Table methods:froude)."""

from __future__ import annotations

import numpy as np
import pytest

from rules.froude import (
    HOLE_AREA_M2,
    PAPER_IMPLIED_DENSITY_RATIO,
    RHO_AIR_20C_KG_M3,
    RHO_FORMING_GAS_20C_KG_M3,
    SLIT_AREA_M2,
    density_ratio,
    exit_velocity_m_s,
    froude_number,
    froude_number_from_velocity,
    froude_number_paper_inputs,
)
from rules.margin import sm_kons, sm_kons_from_stats


def test_sm_kons_of_the_table() -> None:
    assert sm_kons_from_stats(226, 21, 100) == pytest.approx(2.05)
    assert sm_kons_from_stats(616, 24, 100) == pytest.approx(5.92)
    peaks = np.array([200.0, 210.0, 220.0, 230.0, 240.0])
    assert sm_kons(peaks, 100.0) == pytest.approx((220.0 - np.std(peaks, ddof=1)) / 100.0)
    assert sm_kons(peaks, 100.0, k=2.0) < sm_kons(peaks, 100.0, k=1.0)
    assert sm_kons([150.0], 100.0) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="lod_ppm"):
        sm_kons(peaks, 0.0)


def test_exit_velocities_of_the_table() -> None:
    assert exit_velocity_m_s(20, HOLE_AREA_M2) == pytest.approx(0.42, abs=0.005)
    assert exit_velocity_m_s(100, SLIT_AREA_M2) == pytest.approx(0.0833, abs=0.0005)


@pytest.mark.parametrize(
    ("u_m_s", "fr"),
    [(0.42, 26.6), (1.06, 67.1), (2.12, 134.2), (0.0167, 1.06), (0.0417, 2.64), (0.0833, 5.28)],
)
def test_paper_table_from_its_own_velocities_and_implied_inputs(u_m_s: float, fr: float) -> None:
    got = froude_number_from_velocity(u_m_s, 0.001, 1.0 + PAPER_IMPLIED_DENSITY_RATIO, 1.0)
    assert got == pytest.approx(fr, rel=0.006)


@pytest.mark.parametrize(("rate", "hole", "slit"), [(20, 26.6, 1.06), (50, 67.1, 2.64), (100, 134.2, 5.28)])
def test_paper_table_from_rates(rate: float, hole: float, slit: float) -> None:
    assert froude_number_paper_inputs(rate, HOLE_AREA_M2) == pytest.approx(hole, rel=0.015)
    assert froude_number_paper_inputs(rate, SLIT_AREA_M2) == pytest.approx(slit, rel=0.01)


@pytest.mark.parametrize(("rate", "fr"), [(20, 14.8), (50, 36.9), (100, 73.8)])
def test_real_gas_values_for_the_hole(rate: float, fr: float) -> None:
    assert density_ratio(RHO_AIR_20C_KG_M3, RHO_FORMING_GAS_20C_KG_M3) == pytest.approx(0.0843, abs=1e-4)
    assert froude_number(rate, HOLE_AREA_M2, 0.001) == pytest.approx(fr, rel=0.005)


def test_froude_refuses_non_buoyant_or_bad_length() -> None:
    with pytest.raises(ValueError, match="rho_ambient > rho_exit"):
        froude_number(20, HOLE_AREA_M2, 0.001, 1.0, 1.2)
    with pytest.raises(ValueError, match="length_m"):
        froude_number(20, HOLE_AREA_M2, 0.0)

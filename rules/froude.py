"""Densimetric Froude number of a leak (paper Eq. methods:froude, Table methods:froude).

``Fr = U_exit / sqrt(g d (rho_inf - rho_exit) / rho_exit)``.

The paper's table cannot be reproduced with real densities (DESIGN §4): its
numbers follow from d = 1 mm for both hole and slit and a density ratio
``(rho_inf - rho_exit)/rho_exit ≈ 0.0254``, whereas forming gas (5 % H2 in N2)
in air at 20 °C gives 0.0843. **The product uses real densities**
(:data:`RHO_AIR_20C_KG_M3`, :data:`RHO_FORMING_GAS_20C_KG_M3`) and the smallest
orifice dimension as the length (1 mm for the hole's diameter and the slit's
width), which is the length the paper's own numbers use for the slit.
"""

from __future__ import annotations

import math
from typing import Final

from sniffpath.conventions import GRAVITY_M_S2, m3_s_from_mln_min

RHO_AIR_20C_KG_M3: Final = 1.2041
RHO_FORMING_GAS_20C_KG_M3: Final = 1.1105
"""5 vol% H2 in N2 at 20 °C, 1 atm."""
PAPER_IMPLIED_DENSITY_RATIO: Final = 0.0254
"""(rho_inf - rho_exit)/rho_exit that reproduces the paper's Table methods:froude."""

HOLE_AREA_M2: Final = math.pi * 0.0005**2
SLIT_AREA_M2: Final = 0.001 * 0.020
PAPER_LENGTH_M: Final = 0.001


def exit_velocity_m_s(rate_mln_min: float, area_m2: float) -> float:
    """Mean exit velocity of a volume flow (mln/min, standard) through an orifice of ``area_m2``."""
    if area_m2 <= 0:
        raise ValueError(f"area_m2: must be > 0, got {area_m2!r}")
    return float(m3_s_from_mln_min(rate_mln_min)) / area_m2


def density_ratio(rho_ambient_kg_m3: float, rho_exit_kg_m3: float) -> float:
    """``(rho_inf - rho_exit) / rho_exit``; must be > 0 (a buoyant leak)."""
    if rho_exit_kg_m3 <= 0 or rho_ambient_kg_m3 <= rho_exit_kg_m3:
        raise ValueError(f"need rho_ambient > rho_exit > 0, got {rho_ambient_kg_m3!r} and {rho_exit_kg_m3!r}")
    return (rho_ambient_kg_m3 - rho_exit_kg_m3) / rho_exit_kg_m3


def froude_number_from_velocity(
    u_exit_m_s: float,
    length_m: float,
    rho_ambient_kg_m3: float = RHO_AIR_20C_KG_M3,
    rho_exit_kg_m3: float = RHO_FORMING_GAS_20C_KG_M3,
) -> float:
    """Densimetric Froude number from an exit velocity (m/s), length (m) and densities (kg/m^3)."""
    if length_m <= 0:
        raise ValueError(f"length_m: must be > 0, got {length_m!r}")
    g_reduced = GRAVITY_M_S2 * density_ratio(rho_ambient_kg_m3, rho_exit_kg_m3)
    return float(u_exit_m_s) / math.sqrt(g_reduced * length_m)


def froude_number(
    rate_mln_min: float,
    area_m2: float,
    length_m: float,
    rho_ambient_kg_m3: float = RHO_AIR_20C_KG_M3,
    rho_exit_kg_m3: float = RHO_FORMING_GAS_20C_KG_M3,
) -> float:
    """Densimetric Froude number with explicit densities (kg/m^3) and characteristic length (m)."""
    return froude_number_from_velocity(exit_velocity_m_s(rate_mln_min, area_m2), length_m, rho_ambient_kg_m3, rho_exit_kg_m3)


def froude_number_paper_inputs(rate_mln_min: float, area_m2: float) -> float:
    """Fr with the inputs the paper's table implies (d = 1 mm, density ratio 0.0254); for comparison only."""
    rho_exit = 1.0
    return froude_number(rate_mln_min, area_m2, PAPER_LENGTH_M, rho_exit * (1 + PAPER_IMPLIED_DENSITY_RATIO), rho_exit)

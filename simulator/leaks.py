"""A leak: where it is, which way it blows, what it is and what surrounds it.

Geometries of the study (paper Sec. methods:geometries): a 1 mm round ``hole``, a
1 x 20 mm ``slit`` along the component axis, and the circumferential ``gap`` of a
compression fitting assembled without ferrules (0.1 mm wide). A gap is a whole
sealing circle of ``radius_m`` round ``position_world_m`` (its centre); gas leaves
round it unevenly, most along ``outflow_world`` (the dominant radial direction).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, Literal

import numpy as np

from simulator.bodies import Cylinder
from sniffpath.conventions import FloatArray, check_unit_vector, check_vector3

Geometry = Literal["hole", "slit", "gap"]
GEOMETRIES: Final[tuple[str, ...]] = ("hole", "slit", "gap")

HOLE_DIAMETER_M: Final = 0.001
SLIT_WIDTH_M: Final = 0.001
SLIT_LENGTH_M: Final = 0.020
GAP_WIDTH_M: Final = 0.0001


@dataclass(frozen=True, eq=False)
class Leak:
    """One leak in the world frame (metres).

    ``position_world_m`` (3,): the orifice on the surface (hole, slit centre) or the
    centre of the sealing circle (gap). ``outflow_world`` (3,) unit: the outflow
    direction (gap: the dominant radial direction). ``axis_world`` (3,) unit: the
    local component axis at the leak (the slit lies along it; the gap circle is
    normal to it). ``rate_mln_min``: forming gas (5 % H2). ``body``: the solid
    component round the leak, an obstacle for the gas.
    """

    position_world_m: FloatArray
    outflow_world: FloatArray
    geometry: Geometry
    rate_mln_min: float
    body: tuple[Cylinder, ...]
    axis_world: FloatArray
    radius_m: float | None = None
    slit_length_m: float = SLIT_LENGTH_M

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_world_m", check_vector3(self.position_world_m, "position_world_m"))
        object.__setattr__(self, "outflow_world", check_unit_vector(self.outflow_world, "outflow_world"))
        object.__setattr__(self, "axis_world", check_unit_vector(self.axis_world, "axis_world"))
        if self.geometry not in GEOMETRIES:
            raise ValueError(f"geometry: must be one of {', '.join(GEOMETRIES)}, got {self.geometry!r}")
        if not math.isfinite(self.rate_mln_min) or self.rate_mln_min < 0:
            raise ValueError(f"rate_mln_min: must be a finite number >= 0, got {self.rate_mln_min!r}")
        if self.geometry == "gap" and (self.radius_m is None or not self.radius_m > 0):
            raise ValueError(f"radius_m: a gap needs the sealing-circle radius > 0, got {self.radius_m!r}")
        if not isinstance(self.body, tuple):
            object.__setattr__(self, "body", tuple(self.body))

    @property
    def radial_outflow_world(self) -> FloatArray:
        """The outflow direction with its axial part removed (unit); the outflow itself if it is axial."""
        n = self.outflow_world - float(np.dot(self.outflow_world, self.axis_world)) * self.axis_world
        norm = float(np.linalg.norm(n))
        return n / norm if norm > 1e-6 else self.outflow_world.copy()


def orifice_area_m2(leak: Leak) -> float:
    """Exit area (m^2) of the leak's orifice; a gap's is its circumference times 0.1 mm."""
    if leak.geometry == "hole":
        return math.pi * (HOLE_DIAMETER_M / 2) ** 2
    if leak.geometry == "slit":
        return SLIT_WIDTH_M * leak.slit_length_m
    assert leak.radius_m is not None
    return 2 * math.pi * leak.radius_m * GAP_WIDTH_M


def orifice_length_m(leak: Leak) -> float:
    """Characteristic length for the Froude number: the smallest orifice dimension."""
    return {"hole": HOLE_DIAMETER_M, "slit": SLIT_WIDTH_M, "gap": GAP_WIDTH_M}[leak.geometry]

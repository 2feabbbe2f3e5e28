"""Position-coupled orientation rule as a check (paper Sec. rules:kinematic, res:static:angle).

A pose passes when (1) the probe axis points at the component surface — within
``tol_deg`` of the direction from the tip to the nearest point of the component
axis, i.e. the surface normal of a cylinder — and (2) the tip is not carried past
the component axis (measured in the plane the probe approaches from).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sniffpath.conventions import TOL, check_unit_vector, check_vector3

DEFAULT_TOL_DEG = 15.0
"""Default angular tolerance of "pointing at the surface"; the study shows a centred probe
tolerates up to ~75° of tilt, so 15° is a conservative guidance band, not a physical limit."""


@dataclass(frozen=True)
class OrientationCheck:
    """Result of :func:`check_orientation`.

    ``angle_deg``: angle between the probe axis and the surface normal at the tip
    (0 = pointing straight at the axis). ``past_axis_m``: how far the tip has gone
    beyond the component axis along the approach direction (> 0 fails; <= 0 is the
    distance still short of the axis).
    """

    ok: bool
    reason: str
    angle_deg: float
    past_axis_m: float


def check_orientation(
    tip_world_m: ArrayLike,
    probe_axis_world: ArrayLike,
    axis_point_world_m: ArrayLike,
    axis_dir_world: ArrayLike,
    radius_m: float,
    tol_deg: float = DEFAULT_TOL_DEG,
) -> OrientationCheck:
    """Check one pose against the position-coupled orientation rule.

    ``tip_world_m`` (3,) m; ``probe_axis_world`` (3,) unit, handle to tip;
    ``axis_point_world_m`` (3,) a point on the component axis; ``axis_dir_world`` (3,) unit;
    ``radius_m`` the component's outer radius. The approach direction is the probe
    axis projected onto the plane normal to the component axis; "past the axis"
    is the tip's signed offset beyond the axis along it.
    """
    tip = check_vector3(tip_world_m, "tip_world_m")
    z = check_unit_vector(probe_axis_world, "probe_axis_world", tol=1e-6)
    p0 = check_vector3(axis_point_world_m, "axis_point_world_m")
    a = check_unit_vector(axis_dir_world, "axis_dir_world", tol=1e-6)
    if not math.isfinite(radius_m) or radius_m < 0:
        raise ValueError(f"radius_m: must be >= 0, got {radius_m!r}")
    if not math.isfinite(tol_deg) or not 0 <= tol_deg <= 180:
        raise ValueError(f"tol_deg: must be in [0, 180], got {tol_deg!r}")

    rel = tip - p0
    radial = rel - float(np.dot(rel, a)) * a  # from the axis to the tip, normal to the axis
    dist = float(np.linalg.norm(radial))
    z_perp = z - float(np.dot(z, a)) * a
    z_perp_norm = float(np.linalg.norm(z_perp))

    # Past-axis: the tip's position along the approach direction, measured from the axis.
    # A probe parallel to the axis approaches along it and never crosses it: -dist.
    past_axis_m = float(np.dot(radial, z_perp / z_perp_norm)) if z_perp_norm > TOL.unit_norm_internal else -dist
    if dist < TOL.length_m:
        angle_deg = 0.0 if z_perp_norm > 1 - 1e-9 else float(np.degrees(math.acos(min(1.0, z_perp_norm))))
    else:
        normal_in = -radial / dist
        angle_deg = float(np.degrees(math.acos(float(np.clip(np.dot(z, normal_in), -1.0, 1.0)))))

    problems = []
    if past_axis_m > TOL.length_m:
        problems.append(f"tip carried {past_axis_m * 1e3:.1f} mm past the component axis")
    if dist < radius_m - TOL.length_m:
        problems.append(f"tip {(radius_m - dist) * 1e3:.1f} mm inside the component surface")
    if angle_deg > tol_deg:
        problems.append(f"probe axis {angle_deg:.1f}° off the surface normal (tolerance {tol_deg:g}°)")
    if problems:
        return OrientationCheck(False, "; ".join(problems), angle_deg, past_axis_m)
    return OrientationCheck(True, "points at the surface, tip short of the axis", angle_deg, past_axis_m)

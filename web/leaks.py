"""Virtual leaks for the guidance viewer and the simulator service: at a sealing circle or on a pipe.

Angles go round the component axis as in :mod:`planner.leak_ensemble` (0° is the
direction nearest world up; for a vertical axis world +x). Everything in metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.errors import InputError, Problem
from planner.geometry import WorldLayout
from planner.leak_ensemble import reference_frame
from planner.model import FittingSpec, PipeSpec
from simulator.leaks import GEOMETRIES, Leak
from sniffpath.conventions import FloatArray


@dataclass(frozen=True)
class LeakPlace:
    """Where a virtual leak sits: a component, and a sealing feature id or a fraction along a pipe."""

    component_id: str
    feature_id: str | None = None
    along: float = 0.5
    """Pipes: 0 at the first axis point, 1 at the last (by centre-line length)."""


def outflow_direction(axis: FloatArray, direction_deg: float) -> FloatArray:
    """The unit outflow ``(3,)`` at ``direction_deg`` round ``axis``."""
    u, w = reference_frame(np.asarray(axis, dtype=np.float64))
    a = np.radians(direction_deg)
    d = np.cos(a) * u + np.sin(a) * w
    return np.asarray(d / np.linalg.norm(d), dtype=np.float64)


def point_on_polyline(points: FloatArray, along: float) -> tuple[FloatArray, FloatArray]:
    """The point ``(3,)`` at fraction ``along`` of the polyline's length and the unit tangent ``(3,)`` there."""
    seg = np.diff(points, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    cum = np.r_[0.0, np.cumsum(lengths)]
    s = float(np.clip(along, 0.0, 1.0)) * cum[-1]
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1))
    tangent = seg[k] / lengths[k]
    return points[k] + tangent * (s - cum[k]), tangent


def virtual_leak(
    world: WorldLayout,
    place: LeakPlace,
    rate_mln_min: float,
    direction_deg: float = 0.0,
    geometry: str | None = None,
) -> Leak:
    """A leak at a sealing circle (default geometry ``gap``) or on a pipe's surface (default ``hole``).

    InputError names the field (``component_id``, ``feature_id``, ``geometry``, ``rate_mln_min``).
    """
    problems = []
    if not np.isfinite(rate_mln_min) or rate_mln_min <= 0:
        problems.append(Problem("rate_mln_min", f"must be > 0, got {rate_mln_min!r}"))
    if geometry is not None and geometry not in GEOMETRIES:
        problems.append(Problem("geometry", f"must be one of {', '.join(GEOMETRIES)}, got {geometry!r}"))
    try:
        component = world.layout.component(place.component_id)
    except KeyError:
        component = None
    if component is None:
        known = ", ".join(c.id for c in world.layout.components[:10])
        problems.append(Problem("component_id", f"no component {place.component_id!r} in the layout; e.g. {known}"))
    if problems:
        raise InputError(problems)
    body = world.bodies[place.component_id]
    if isinstance(component, FittingSpec):
        features = world.features[place.component_id]
        feature = next((f for f in features if f.feature_id == place.feature_id), None)
        if feature is None:
            if place.feature_id is not None or not features:
                known = ", ".join(f.feature_id for f in features) or "(none)"
                raise InputError(
                    [Problem("feature_id", f"no sealing feature {place.feature_id!r} on {component.id}; known: {known}")]
                )
            feature = features[0]
        geometry = geometry or "gap"
        d = outflow_direction(feature.axis_world, direction_deg)
        if geometry == "gap":
            return Leak(feature.centre_world_m, d, "gap", rate_mln_min, body, feature.axis_world, radius_m=feature.radius_m)
        position = feature.centre_world_m + d * feature.radius_m
        return Leak(position, d, geometry, rate_mln_min, body, feature.axis_world)  # type: ignore[arg-type]
    assert isinstance(component, PipeSpec)
    geometry = geometry or "hole"
    if geometry == "gap":
        raise InputError([Problem("geometry", "a gap is a sealing circle of a fitting; on a pipe use hole or slit")])
    centre, axis = point_on_polyline(component.axis_world_m, place.along)
    d = outflow_direction(axis, direction_deg)
    return Leak(centre + d * component.radius_m, d, geometry, rate_mln_min, body, axis)  # type: ignore[arg-type]

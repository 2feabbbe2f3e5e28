"""A layout in SI units and the world frame: what the planning stages work on.

:func:`resolve_layout` converts a validated :class:`planner.layout.LayoutFile` once:
lengths to metres, fitting poses to ``T_world_component`` (4, 4).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

from planner.catalog import FeatureCatalog, FittingType
from planner.errors import InputError, Problem
from planner.layout import Attributes, Fitting, LayoutFile, Pipe
from rules.path_shapes import polyline_length_m
from sniffpath.conventions import (
    FloatArray,
    R_world_component_from_axis_roll,
    T_from_R_t,
    m_from_length,
    matrix_from_quat_wxyz,
    rad_from_deg,
)

Strategy = Literal["nearest", "bottom_up", "manual"]


@dataclass(frozen=True)
class PipeSpec:
    """A pipe in SI: ``axis_world_m`` is ``(N, 3)``, N >= 2."""

    id: str
    index: int
    outer_diameter_m: float
    axis_world_m: FloatArray
    bend_radius_m: float | None
    attributes: Attributes

    @property
    def radius_m(self) -> float:
        return 0.5 * self.outer_diameter_m


@dataclass(frozen=True)
class FittingSpec:
    """A fitting instance in SI: ``T_world_component`` is ``(4, 4)``."""

    id: str
    index: int
    fitting_type: str
    T_world_component: FloatArray
    attributes: Attributes

    @property
    def position_world_m(self) -> FloatArray:
        return self.T_world_component[:3, 3]

    @property
    def axis_world(self) -> FloatArray:
        """The fitting's main axis (local +x) in the world frame, ``(3,)``."""
        return self.T_world_component[:3, 0]


ComponentSpec = PipeSpec | FittingSpec


@dataclass(frozen=True)
class MountingPlane:
    """A plane the probe cannot pass; the free side is where ``normal`` points."""

    id: str
    point_world_m: FloatArray
    normal_world: FloatArray

    def signed_distance_m(self, points_world_m: FloatArray) -> FloatArray:
        """Signed distance ``(N,)`` of points ``(N, 3)``: positive on the free side."""
        return np.asarray(points_world_m) @ self.normal_world - float(self.point_world_m @ self.normal_world)


@dataclass(frozen=True)
class Layout:
    name: str
    strategy: Strategy
    start_world_m: FloatArray | None
    components: tuple[ComponentSpec, ...]
    mounting_planes: tuple[MountingPlane, ...]

    @property
    def pipes(self) -> list[PipeSpec]:
        return [c for c in self.components if isinstance(c, PipeSpec)]

    @property
    def fittings(self) -> list[FittingSpec]:
        return [c for c in self.components if isinstance(c, FittingSpec)]

    def component(self, component_id: str) -> ComponentSpec:
        for c in self.components:
            if c.id == component_id:
                return c
        raise KeyError(component_id)


def T_world_component_from_pose(fitting: Fitting, units: str) -> FloatArray:
    pose = fitting.pose
    t = m_from_length(pose.position, units)
    if pose.quaternion_wxyz is not None:
        R = matrix_from_quat_wxyz(pose.quaternion_wxyz)
    else:
        assert pose.axis is not None
        R = _rotation_from_axis_roll(tuple(float(x) for x in pose.axis), float(pose.roll_deg or 0.0))
    return T_from_R_t(R, t)


@lru_cache(maxsize=4096)
def _rotation_from_axis_roll(axis: tuple[float, ...], roll_deg: float) -> FloatArray:
    """:func:`R_world_component_from_axis_roll`, once per distinct pose (a plant repeats a few orientations)."""
    R = R_world_component_from_axis_roll(axis, float(rad_from_deg(roll_deg)))
    R.setflags(write=False)
    return R


def resolve_layout(layout: LayoutFile) -> Layout:
    """Convert a validated layout file to SI units and world-frame poses."""
    u = layout.units
    comps: list[ComponentSpec] = []
    for i, c in enumerate(layout.components):
        if isinstance(c, Pipe):
            comps.append(
                PipeSpec(
                    id=c.id,
                    index=i,
                    outer_diameter_m=float(m_from_length(c.outer_diameter, u)),
                    axis_world_m=m_from_length(c.axis, u),
                    bend_radius_m=None if c.bend_radius is None else float(m_from_length(c.bend_radius, u)),
                    attributes=c.attributes,
                )
            )
        else:
            comps.append(
                FittingSpec(
                    id=c.id,
                    index=i,
                    fitting_type=c.fitting_type,
                    T_world_component=T_world_component_from_pose(c, u),
                    attributes=c.attributes,
                )
            )
    planes = tuple(
        MountingPlane(
            id=s.id or f"mounting_surfaces[{k}]",
            point_world_m=m_from_length(s.point, u),
            normal_world=np.asarray(s.normal, dtype=np.float64),
        )
        for k, s in enumerate(layout.mounting_surfaces)
    )
    return Layout(
        name=layout.name,
        strategy=layout.strategy,
        start_world_m=None if layout.start is None else m_from_length(layout.start, u),
        components=tuple(comps),
        mounting_planes=planes,
    )


def check_fitting_types(layout: Layout, catalog: FeatureCatalog) -> dict[str, FittingType]:
    """The layout's fitting types by name, each looked up once; refuses fittings whose type the catalog does not
    know, listing the known ones (a database catalog reads per call: a plant has thousands of fittings, a few types)."""
    types = {name: catalog.fitting_type(name) for name in dict.fromkeys(f.fitting_type for f in layout.fittings)}
    missing = [f for f in layout.fittings if types[f.fitting_type] is None]
    if missing:
        known = catalog.fitting_type_names()
        raise InputError(
            [
                Problem(
                    f"components[{f.index}].fitting_type",
                    f"unknown fitting type {f.fitting_type!r}; known: {', '.join(known) if known else '(the catalog is empty)'}",
                )
                for f in missing
            ]
        )
    return {name: ft for name, ft in types.items() if ft is not None}


def layout_bounds_m(layout: Layout) -> FloatArray:
    """Axis-aligned bounds ``(2, 3)`` (min, max) of the pipe axes and fitting origins."""
    pts = [p.axis_world_m for p in layout.pipes] + [f.position_world_m[None, :] for f in layout.fittings]
    allpts = np.concatenate(pts, axis=0)
    return np.stack([allpts.min(axis=0), allpts.max(axis=0)])


def fitting_type_counts(layout: Layout) -> dict[str, int]:
    counts: dict[str, int] = {}
    for f in layout.fittings:
        counts[f.fitting_type] = counts.get(f.fitting_type, 0) + 1
    return dict(sorted(counts.items()))


def summary(layout: Layout) -> dict[str, object]:
    """Counts and extents of a resolved layout, for ``sniffpath validate``."""
    pipe_len = sum(polyline_length_m(p.axis_world_m) for p in layout.pipes)
    bounds = layout_bounds_m(layout)
    return {
        "name": layout.name,
        "components": len(layout.components),
        "pipes": len(layout.pipes),
        "fittings": len(layout.fittings),
        "fitting_types": fitting_type_counts(layout),
        "pipe_length_m": round(pipe_len, 6),
        "bounds_m": np.round(bounds, 6).tolist(),
        "strategy": layout.strategy,
        "mounting_surfaces": len(layout.mounting_planes),
    }

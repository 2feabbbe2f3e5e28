"""Stage 1 of the pipeline: every component and sealing feature in the world frame, classified.

Pipes are split into runs: straight parts of the polyline and, where a bend radius
is given, the circular bends between them. Each run is ``horizontal`` (within
``TOL.horizontal_deg`` of the horizontal plane), ``vertical`` (within
``TOL.vertical_deg`` of world up) or ``transition`` (bends and inclined runs).
Fittings are classified by their main axis the same way. Sealing features come from
the catalog in the component frame and are mapped with ``T_world_component``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from planner.catalog import BodySection, CirclePrimitive, FeatureCatalog, FittingType, ParametricBody
from planner.model import FittingSpec, Layout, PipeSpec
from rules.path_shapes import polyline_length_m
from simulator.bodies import Cylinder
from sniffpath.conventions import TOL, UP_WORLD, FloatArray, rotate_vectors, transform_points

Orientation = Literal["horizontal", "vertical", "transition"]
_UP: tuple[float, ...] = tuple(UP_WORLD.tolist())


def classify_direction(direction_world: FloatArray) -> Orientation:
    """``horizontal``, ``vertical`` or ``transition`` for a unit direction ``(3,)``."""
    x, y, z = direction_world.tolist()
    # Plain floats: thousands of components are classified one 3-vector at a time.
    elevation_deg = math.degrees(math.asin(min(1.0, abs(x * _UP[0] + y * _UP[1] + z * _UP[2]))))
    if elevation_deg <= TOL.horizontal_deg:
        return "horizontal"
    if elevation_deg >= 90.0 - TOL.vertical_deg:
        return "vertical"
    return "transition"


@dataclass(frozen=True)
class PipeRun:
    """A piece of a pipe: a straight run or a bend, sampled along its centre line.

    ``points_world_m`` ``(K, 3)``, K >= 2, follow the centre line; a straight run has
    K = 2. ``orientation`` is the classification; bends are always ``transition``.
    """

    pipe_id: str
    index: int
    kind: Literal["straight", "bend"]
    orientation: Orientation
    points_world_m: FloatArray
    radius_m: float

    @property
    def length_m(self) -> float:
        return polyline_length_m(self.points_world_m)


def pipe_runs(pipe: PipeSpec, bend_step_deg: float = 5.0) -> list[PipeRun]:
    """Split a pipe's polyline into straight runs and bends (where ``bend_radius_m`` is set)."""
    pts = pipe.axis_world_m
    seg = np.diff(pts, axis=0)
    seg_len = np.linalg.norm(seg, axis=1)
    dirs = seg / seg_len[:, None]
    n_corners = len(pts) - 2
    # Tangent lengths cut from the straight runs at each corner.
    cut = np.zeros(n_corners)
    turn = np.zeros(n_corners)
    if pipe.bend_radius_m is not None:
        for j in range(n_corners):
            turn[j] = float(np.arccos(np.clip(np.dot(dirs[j], dirs[j + 1]), -1.0, 1.0)))
            cut[j] = pipe.bend_radius_m * np.tan(turn[j] / 2)
    runs: list[PipeRun] = []
    for i in range(len(seg)):
        start = pts[i] + dirs[i] * (cut[i - 1] if i > 0 else 0.0)
        end = pts[i + 1] - dirs[i] * (cut[i] if i < n_corners else 0.0)
        if np.linalg.norm(end - start) > TOL.length_m:
            runs.append(
                PipeRun(pipe.id, len(runs), "straight", classify_direction(dirs[i]), np.stack([start, end]), pipe.radius_m)
            )
        if i < n_corners and cut[i] > TOL.length_m:
            runs.append(
                PipeRun(
                    pipe.id,
                    len(runs),
                    "bend",
                    "transition",
                    _bend_points(pts[i + 1], dirs[i], dirs[i + 1], cut[i], turn[i], bend_step_deg),
                    pipe.radius_m,
                )
            )
    return runs


def _bend_points(
    corner: FloatArray, d_in: FloatArray, d_out: FloatArray, cut_m: float, turn_rad: float, step_deg: float
) -> FloatArray:
    """Points ``(K, 3)`` on the circular arc tangent to both runs at the corner."""
    a = corner - d_in * cut_m
    b = corner + d_out * cut_m
    bisector = d_out - d_in
    bisector /= np.linalg.norm(bisector)
    radius = cut_m / np.tan(turn_rad / 2)
    centre = corner + bisector * (radius / np.cos(turn_rad / 2))
    u, v = a - centre, b - centre
    k = max(2, int(np.ceil(np.degrees(turn_rad) / step_deg)) + 1)
    s = np.linspace(0.0, 1.0, k)
    # Slerp between the two radius vectors keeps the points on the arc.
    omega = np.arccos(np.clip(np.dot(u, v) / (radius * radius), -1.0, 1.0))
    w_a = np.sin((1 - s) * omega) / np.sin(omega)
    w_b = np.sin(s * omega) / np.sin(omega)
    return centre + w_a[:, None] * u + w_b[:, None] * v


@dataclass(frozen=True)
class WorldFeature:
    """A sealing circle in the world frame."""

    component_id: str
    feature_id: str
    centre_world_m: FloatArray
    radius_m: float
    axis_world: FloatArray
    leak_share: float
    label: str


def fitting_orientation(fitting: FittingSpec) -> Orientation:
    return classify_direction(fitting.axis_world)


def world_features(fitting: FittingSpec, fitting_type: FittingType) -> list[WorldFeature]:
    """The fitting type's sealing features mapped to the world frame by the instance pose."""
    T = fitting.T_world_component
    out = []
    for f in fitting_type.sealing_features:
        prim = f.primitive
        if not isinstance(prim, CirclePrimitive):
            continue  # only circles exist so far; a new primitive brings its own placement
        out.append(
            WorldFeature(
                component_id=fitting.id,
                feature_id=f.id,
                centre_world_m=transform_points(T, np.asarray(prim.centre_m)),
                radius_m=prim.radius_m,
                axis_world=rotate_vectors(T[:3, :3], np.asarray(prim.axis)),
                leak_share=f.leak_share,
                label=f.label,
            )
        )
    return out


HEX_CIRCUMRADIUS_FACTOR = 2.0 / np.sqrt(3.0)


def section_cylinder(section: BodySection, T_world_component: FloatArray) -> Cylinder:
    """A body section as a world-frame cylinder; a hex becomes the cylinder round its corners (conservative)."""
    r = section.radius_m * (HEX_CIRCUMRADIUS_FACTOR if section.shape == "hex" else 1.0)
    return Cylinder(
        start_m=transform_points(T_world_component, np.asarray(section.start_m)),
        end_m=transform_points(T_world_component, np.asarray(section.end_m)),
        radius_m=float(r),
    )


def fitting_body(fitting: FittingSpec, fitting_type: FittingType) -> tuple[Cylinder, ...]:
    """World-frame cylinders of a fitting's body; a mesh body is replaced by its bounding cylinder along x."""
    T = fitting.T_world_component
    if isinstance(fitting_type.body, ParametricBody):
        return tuple(section_cylinder(s, T) for s in fitting_type.body.sections)
    # A mesh (or no body): a cylinder along the main axis spanning the ports, sized
    # from the sealing features, so collision and the field see a solid part.
    reach = max([float(np.linalg.norm(p.position_m)) for p in fitting_type.ports] + [0.01])
    radius = max([f.primitive.radius_m for f in fitting_type.sealing_features] + [fitting_type.tube_od_m / 2]) + 0.002
    return (
        Cylinder(
            start_m=transform_points(T, np.array([-reach, 0, 0])),
            end_m=transform_points(T, np.array([reach, 0, 0])),
            radius_m=radius,
        ),
    )


def pipe_body(pipe: PipeSpec, runs: list[PipeRun] | None = None) -> tuple[Cylinder, ...]:
    """World-frame cylinders along the pipe's centre line, bends as chords of their arcs."""
    runs = pipe_runs(pipe) if runs is None else runs
    cyls = []
    for run in runs:
        pts = run.points_world_m
        cyls += [Cylinder(start_m=pts[i], end_m=pts[i + 1], radius_m=pipe.radius_m) for i in range(len(pts) - 1)]
    return tuple(cyls)


@dataclass(frozen=True)
class WorldLayout:
    """Stage 1's result: the layout with its runs, features and bodies in the world frame."""

    layout: Layout
    runs: dict[str, list[PipeRun]]
    features: dict[str, list[WorldFeature]]
    orientations: dict[str, Orientation]
    """Each fitting by its main axis; generation classifies each line of sealing circles on its own."""
    bodies: dict[str, tuple[Cylinder, ...]]
    fitting_types: dict[str, FittingType]


def build_world(layout: Layout, catalog: FeatureCatalog, known_types: Mapping[str, FittingType] | None = None) -> WorldLayout:
    """Stage 1 for a whole layout. Assumes :func:`planner.model.check_fitting_types` passed.

    ``known_types``: what it returned, so the catalog is not asked again.
    """
    runs: dict[str, list[PipeRun]] = {}
    features: dict[str, list[WorldFeature]] = {}
    orientations: dict[str, Orientation] = {}
    bodies: dict[str, tuple[Cylinder, ...]] = {}
    types: dict[str, FittingType] = dict(known_types or {})
    # Fittings of one type at one orientation differ only by where they are: their
    # features and bodies are placed once (at the origin) and moved to each.
    placed: dict[tuple[str, bytes], tuple[list[WorldFeature], tuple[Cylinder, ...], Orientation]] = {}
    for c in layout.components:
        if isinstance(c, PipeSpec):
            runs[c.id] = pipe_runs(c)
            bodies[c.id] = pipe_body(c, runs[c.id])
        else:
            ft = types.get(c.fitting_type) or catalog.fitting_type(c.fitting_type)
            assert ft is not None, f"unknown fitting type {c.fitting_type!r}; call check_fitting_types first"
            types[c.fitting_type] = ft
            key = (c.fitting_type, c.T_world_component[:3, :3].tobytes())
            if key not in placed:
                at_origin = replace(c, T_world_component=_rotation_only(c.T_world_component))
                placed[key] = (world_features(at_origin, ft), fitting_body(at_origin, ft), fitting_orientation(at_origin))
            feats, body, orientations[c.id] = placed[key]
            t = c.T_world_component[:3, 3]
            features[c.id] = [
                WorldFeature(c.id, f.feature_id, f.centre_world_m + t, f.radius_m, f.axis_world, f.leak_share, f.label)
                for f in feats
            ]
            bodies[c.id] = tuple(Cylinder(b.start_m + t, b.end_m + t, b.radius_m) for b in body)
    return WorldLayout(layout, runs, features, orientations, bodies, types)


def _rotation_only(T: FloatArray) -> FloatArray:
    """``T`` ``(4, 4)`` without its translation."""
    R = np.array(T, dtype=np.float64)
    R[:3, 3] = 0.0
    return R

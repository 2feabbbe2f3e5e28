"""What the guidance viewer draws, prepared once per plan and shared by every browser showing it.

A handful of scene nodes whatever the plant's size (DESIGN.md §7): all pipes in
one mesh, each fitting type as one batched (instanced) mesh, all sealing circles
in one line-segments node, the trajectory in one line-segments node coloured by
segment kind or by speed, and every pose in one batched-axes node. Metres,
world frame, quaternions wxyz.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from db import documents
from db.engine import Database
from planner.geometry import WorldFeature, WorldLayout
from planner.layout_io import layout_from_data
from planner.leak_ensemble import reference_frame
from planner.meshes import fitting_mesh, pipe_mesh
from planner.model import FittingSpec, PipeSpec
from planner.pipeline import prepare
from planner.plan import Plan, plan_from_dict
from simulator.sensor import SensorProfile
from sniffpath.conventions import PROBE_AXIS_PROBE, FloatArray, matrix_from_quat_wxyz, quat_wxyz_from_matrix
from web.catalog import MemoCatalog, catalog_of

PIPE_SEGMENTS_AROUND = 12
CIRCLE_SEGMENTS = 20

KIND_COLOURS: dict[str, tuple[int, int, int]] = {
    "straight": (30, 120, 230),
    "plunging": (240, 140, 20),
    "loop": (150, 60, 200),
    "transit": (150, 150, 150),
    "dwell": (220, 30, 30),
}
"""Trajectory colour per segment kind (RGB)."""


@dataclass
class FittingBatch:
    """One fitting type: its body ``vertices (V, 3)`` / ``faces (F, 3)`` and the instances' ``wxyzs (K, 4)`` / ``positions (K, 3)``."""

    type_name: str
    vertices: FloatArray
    faces: np.ndarray
    wxyzs: FloatArray
    positions: FloatArray


@dataclass
class PreparedPlan:
    """A stored plan ready to draw and to step through."""

    plan_id: int
    name: str
    plan: Plan
    world: WorldLayout
    sensor: SensorProfile
    pipe_vertices: FloatArray
    pipe_faces: np.ndarray
    fittings: list[FittingBatch]
    circle_segments: FloatArray
    """(M, 2, 3) all sealing circles."""
    path_segments: FloatArray
    """(N-1, 2, 3) consecutive poses."""
    kind_colours: np.ndarray
    speed_colours: np.ndarray
    probe_axes: FloatArray
    """(N, 3) the probe's +z in the world frame."""
    arc_m: FloatArray
    """(N,) path length up to each pose."""
    v_max_of_pose: FloatArray
    """(N,) admissible speed of the segment each pose belongs to."""
    features: list[WorldFeature] = field(default_factory=list)
    centre_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    extent_m: float = 1.0

    @property
    def n_poses(self) -> int:
        return self.plan.n_poses


def _circle_points(feature: WorldFeature, n: int) -> FloatArray:
    u, w = reference_frame(feature.axis_world)
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    ring = feature.centre_world_m + feature.radius_m * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * w)
    return np.stack([ring[:-1], ring[1:]], axis=1)


def speed_colours(v_m_s: FloatArray, v_max_m_s: float) -> np.ndarray:
    """RGB ``(N, 3)`` uint8: slow (red) through yellow to fast (green), scaled to ``v_max_m_s``."""
    x = np.clip(np.asarray(v_m_s) / max(v_max_m_s, 1e-9), 0.0, 1.0)
    r = np.where(x < 0.5, 1.0, 2.0 * (1.0 - x))
    g = np.where(x < 0.5, 2.0 * x, 1.0)
    return (np.stack([r, g, 0.15 * np.ones_like(x)], axis=1) * 230).astype(np.uint8)


def prepare_plan(plan_id: int, name: str, document: dict[str, Any], catalog: MemoCatalog) -> PreparedPlan:
    """Meshes, circles, path and per-pose arrays of a plan document (``sniffpath.plan/1`` with its layout)."""
    plan = plan_from_dict(document, f"plan {plan_id}")
    if plan.layout is None:
        raise ValueError(f"plan {plan_id} carries no layout")
    layout, world = prepare(layout_from_data(plan.layout), catalog)
    sensor = catalog.sensor_profile(plan.sensor)
    if sensor is None:
        raise ValueError(f"plan {plan_id}: unknown sensor profile {plan.sensor!r}")

    pipe_v: list[FloatArray] = []
    pipe_f: list[np.ndarray] = []
    offset = 0
    by_type: dict[str, list[FittingSpec]] = {}
    for c in layout.components:
        if isinstance(c, PipeSpec):
            m = pipe_mesh(c, PIPE_SEGMENTS_AROUND)
            pipe_v.append(np.asarray(m.vertices))
            pipe_f.append(np.asarray(m.faces) + offset)
            offset += len(m.vertices)
        else:
            by_type.setdefault(c.fitting_type, []).append(c)
    fittings = []
    for type_name, instances in by_type.items():
        ftype = catalog.fitting_type(type_name)
        assert ftype is not None
        body = fitting_mesh(ftype)
        T = np.stack([f.T_world_component for f in instances])
        fittings.append(
            FittingBatch(
                type_name,
                np.asarray(body.vertices),
                np.asarray(body.faces),
                quat_wxyz_from_matrix(T[:, :3, :3]),
                T[:, :3, 3].copy(),
            )
        )
    features = [f for fs in world.features.values() for f in fs]
    circles = np.concatenate([_circle_points(f, CIRCLE_SEGMENTS) for f in features]) if features else np.zeros((0, 2, 3))
    pos = plan.positions_world_m
    n = plan.n_poses
    segs = np.stack([pos[:-1], pos[1:]], axis=1) if n > 1 else np.zeros((0, 2, 3))
    kinds = [plan.segments[int(k)].kind for k in plan.segment_of_pose]
    kind_rgb = np.array([KIND_COLOURS.get(k, (100, 100, 100)) for k in kinds], dtype=np.uint8)
    v_max_of_pose = np.array([plan.segments[int(k)].v_max_m_s for k in plan.segment_of_pose], dtype=np.float64)
    inspect_v = [s.v_max_m_s for s in plan.segments if s.kind != "transit"] or [0.05]
    speed_rgb = speed_colours(plan.v_m_s, max(inspect_v))
    # A segment between pose i and i+1 takes the colour of the pose it arrives at.
    kind_c = np.repeat(kind_rgb[1:, None, :], 2, axis=1) if n > 1 else np.zeros((0, 2, 3), np.uint8)
    speed_c = np.repeat(speed_rgb[1:, None, :], 2, axis=1) if n > 1 else np.zeros((0, 2, 3), np.uint8)
    R = matrix_from_quat_wxyz(plan.wxyz)
    axes = R @ PROBE_AXIS_PROBE
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))] if n else np.zeros(0)
    allpts = np.concatenate([pos] + [c.axis_world_m for c in layout.pipes] + [f.positions for f in fittings])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    return PreparedPlan(
        plan_id=plan_id,
        name=name,
        plan=plan,
        world=world,
        sensor=sensor,
        pipe_vertices=np.concatenate(pipe_v) if pipe_v else np.zeros((0, 3)),
        pipe_faces=np.concatenate(pipe_f) if pipe_f else np.zeros((0, 3), np.int64),
        fittings=fittings,
        circle_segments=circles,
        path_segments=segs,
        kind_colours=kind_c,
        speed_colours=speed_c,
        probe_axes=axes,
        arc_m=arc,
        v_max_of_pose=v_max_of_pose,
        features=features,
        centre_m=(lo + hi) / 2,
        extent_m=max(float(np.linalg.norm(hi - lo)), 0.05),
    )


class PlanCache:
    """Prepared plans by id (a few, most recent kept): every browser on the same plan shares one."""

    def __init__(self, database: Database, keep: int = 4) -> None:
        self.database = database
        self.keep = keep
        self._plans: dict[int, PreparedPlan] = {}

    def get(self, plan_id: int) -> PreparedPlan:
        if plan_id in self._plans:
            prepared = self._plans.pop(plan_id)
        else:
            stored = documents.get_plan(self.database, plan_id)
            prepared = prepare_plan(plan_id, stored.name, stored.document, catalog_of(self.database))
        self._plans[plan_id] = prepared
        while len(self._plans) > self.keep:
            self._plans.pop(next(iter(self._plans)))
        return prepared

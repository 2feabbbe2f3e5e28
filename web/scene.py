"""What the guidance viewer draws, prepared once per plan and shared by every browser showing it.

A few dozen scene nodes whatever the plant's size (DESIGN.md §7), and little to
send: every straight pipe is one instance of a unit tube (pipes with corners get
a mesh of their own), each fitting type one batched (instanced) mesh, the
sealing circles a point cloud of their centres plus full circles near the
current pose, and the trajectory in chunks of :data:`CHUNK_POSES` poses drawn
with one line per :data:`COARSE_EVERY` poses, coloured as the pose it reaches. Near
the current pose — the chunk holding it and its neighbours, the *window* — the
chunks are hidden and a detail node draws every pose-to-pose segment, every pose
as an axis frame and every sealing circle; :func:`window_of` and
:func:`window_detail` give what the window shows. Metres, world frame,
quaternions wxyz; arrays sent to the browser are float32.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from db import documents
from db.engine import Database
from planner.geometry import WorldFeature, WorldLayout
from planner.layout_io import layout_from_data
from planner.meshes import fitting_mesh, pipe_mesh
from planner.model import FittingSpec, PipeSpec
from planner.pipeline import prepare
from planner.plan import Plan, plan_from_dict
from simulator.sensor import SensorProfile
from sniffpath.conventions import PROBE_AXIS_PROBE, FloatArray, matrix_from_quat_wxyz, quat_wxyz_from_matrix
from web.catalog import MemoCatalog, catalog_of

PIPE_SEGMENTS_AROUND = 12
CIRCLE_SEGMENTS = 24
"""Segments of one sealing circle drawn in the window."""
CHUNK_POSES = 2048
"""Poses per trajectory chunk (one line-segments node each)."""
COARSE_EVERY = 24
"""Outside the window the trajectory keeps one vertex per this many poses: a software-rendering browser stalls on tens of thousands of lines."""
MAX_OVERVIEW_AXES = 400
"""Every k-th pose is drawn as an axis frame (to click on), at most this many: axis frames are what a software-rendering browser finds dearest."""
NEAR_AXES = 150
"""Poses either side of the current one drawn as axis frames."""

KIND_COLOURS: dict[str, tuple[int, int, int]] = {
    "straight": (30, 120, 230),
    "plunging": (240, 140, 20),
    "loop": (150, 60, 200),
    "transit": (150, 150, 150),
    "dwell": (220, 30, 30),
}
"""Trajectory colour per segment kind (RGB)."""
CIRCLE_COLOUR = (230, 30, 30)


@dataclass
class FittingBatch:
    """One fitting type: its body ``vertices (V, 3)`` / ``faces (F, 3)`` and the instances' ``wxyzs (K, 4)`` / ``positions (K, 3)``."""

    type_name: str
    vertices: FloatArray
    faces: np.ndarray
    wxyzs: FloatArray
    positions: FloatArray


@dataclass
class PipeBatch:
    """Straight pipes as instances of one unit tube: ``wxyzs (K, 4)``, ``positions (K, 3)`` (mid-points), ``scales (K, 3)`` (r, r, length)."""

    vertices: np.ndarray
    faces: np.ndarray
    wxyzs: np.ndarray
    positions: np.ndarray
    scales: np.ndarray


@dataclass
class PathChunk:
    """Poses ``start .. stop`` (inclusive) of the trajectory, decimated: ``segments (M, 2, 3)`` float32 and their colours ``(M, 2, 3)`` uint8."""

    start: int
    stop: int
    segments: np.ndarray
    kind_colours: np.ndarray
    speed_colours: np.ndarray


@dataclass
class WindowDetail:
    """What the window ``[start, stop]`` of poses shows at full resolution."""

    start: int
    stop: int
    chunks: range
    """The chunks it hides."""
    segments: np.ndarray
    """(M, 2, 3) float32 every pose-to-pose segment of non-zero length."""
    kind_colours: np.ndarray
    speed_colours: np.ndarray
    circles: np.ndarray
    """(C, 2, 3) float32 the sealing circles of the components the window visits."""


@dataclass
class PreparedPlan:
    """A stored plan ready to draw and to step through."""

    plan_id: int
    name: str
    plan: Plan
    world: WorldLayout
    sensor: SensorProfile
    pipes: PipeBatch
    bent_pipe_vertices: FloatArray
    """(V, 3) pipes with corners, one mesh."""
    bent_pipe_faces: np.ndarray
    fittings: list[FittingBatch]
    circle_centres: np.ndarray
    """(F, 3) float32 the centre of every sealing circle."""
    chunks: list[PathChunk]
    pose_kind_rgb: np.ndarray
    """(N, 3) uint8 colour of the segment kind of each pose."""
    pose_speed_rgb: np.ndarray
    """(N, 3) uint8 colour of the planned speed at each pose."""
    probe_axes: FloatArray
    """(N, 3) the probe's +z in the world frame."""
    arc_m: FloatArray
    """(N,) path length up to each pose."""
    v_max_of_pose: FloatArray
    """(N,) admissible speed of the segment each pose belongs to."""
    features: list[WorldFeature] = field(default_factory=list)
    features_of_component: dict[str, np.ndarray] = field(default_factory=dict)
    """Indices into :attr:`features` per component id."""
    centre_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    extent_m: float = 1.0

    @property
    def n_poses(self) -> int:
        return self.plan.n_poses

    @property
    def axes_stride(self) -> int:
        """Outside the window every ``axes_stride``-th pose is drawn."""
        return max(1, -(-self.n_poses // MAX_OVERVIEW_AXES))

    def scene_size(self) -> dict[str, int]:
        """What one browser receives for the whole plan, with the window at the first pose."""
        detail = window_detail(self, 0)
        shown = sum(len(c.segments) for i, c in enumerate(self.chunks) if i not in detail.chunks)
        return {
            "path_line_segments": shown + len(detail.segments),
            "circle_line_segments": len(detail.circles),
            "circle_points": len(self.circle_centres),
            "mesh_vertices": len(self.pipes.vertices)
            + len(self.bent_pipe_vertices)
            + sum(len(f.vertices) for f in self.fittings),
            "mesh_instances": len(self.pipes.positions) + sum(len(f.positions) for f in self.fittings),
            "pose_axes": len(range(0, self.n_poses, self.axes_stride)) + len(near_poses(self, 0)),
            "scene_nodes": len(self.chunks) + len(self.fittings) + 8,
        }


def speed_colours(v_m_s: FloatArray, v_max_m_s: float) -> np.ndarray:
    """RGB ``(N, 3)`` uint8: slow (red) through yellow to fast (green), scaled to ``v_max_m_s``."""
    x = np.clip(np.asarray(v_m_s) / max(v_max_m_s, 1e-9), 0.0, 1.0)
    r = np.where(x < 0.5, 1.0, 2.0 * (1.0 - x))
    g = np.where(x < 0.5, 2.0 * x, 1.0)
    return (np.stack([r, g, 0.15 * np.ones_like(x)], axis=1) * 230).astype(np.uint8)


def _perpendiculars(d: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit vectors ``a, b (K, 3)`` with ``(a, b, d)`` right-handed, for unit ``d (K, 3)``."""
    ref = np.where(np.abs(d[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    a = np.cross(d, ref)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    return a, np.cross(d, a)


def circle_segments(centres: FloatArray, axes: FloatArray, radii: FloatArray, n: int = CIRCLE_SEGMENTS) -> np.ndarray:
    """``(K * n, 2, 3)`` float32: circles of ``radii (K,)`` about ``centres (K, 3)``, normal to unit ``axes (K, 3)``."""
    if len(centres) == 0:
        return np.zeros((0, 2, 3), np.float32)
    u, w = _perpendiculars(np.asarray(axes, dtype=np.float64))
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    ring = centres[:, None, :] + radii[:, None, None] * (
        np.cos(a)[None, :, None] * u[:, None, :] + np.sin(a)[None, :, None] * w[:, None, :]
    )
    return np.stack([ring[:, :-1], ring[:, 1:]], axis=2).reshape(-1, 2, 3).astype(np.float32)


def unit_tube(n_around: int = PIPE_SEGMENTS_AROUND) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder of radius 1 along z from -0.5 to 0.5: ``vertices (2n + 2, 3)``, ``faces (4n, 3)`` wound outward."""
    phi = np.linspace(0.0, 2 * np.pi, n_around, endpoint=False)
    ring = np.stack([np.cos(phi), np.sin(phi), np.zeros(n_around)], axis=1)
    half = np.array([0.0, 0.0, 0.5])
    verts = np.concatenate([ring - half, ring + half, [-half, half]])
    k = np.arange(n_around)
    k1 = (k + 1) % n_around
    bottom, top = 2 * n_around, 2 * n_around + 1
    faces = np.concatenate(
        [
            np.stack([k, k1, k1 + n_around], axis=1),
            np.stack([k, k1 + n_around, k + n_around], axis=1),
            np.stack([np.full(n_around, bottom), k1, k], axis=1),
            np.stack([np.full(n_around, top), k + n_around, k1 + n_around], axis=1),
        ]
    )
    return verts.astype(np.float32), faces.astype(np.uint32)


def _pipes(pipes: list[PipeSpec]) -> tuple[PipeBatch, FloatArray, np.ndarray]:
    """Straight pipes as unit-tube instances; the others (corners) lofted into one mesh."""
    starts, ends, radii = [], [], []
    bent_v: list[FloatArray] = []
    bent_f: list[np.ndarray] = []
    offset = 0
    for c in pipes:
        pts = np.asarray(c.axis_world_m, dtype=np.float64)
        d = pts[-1] - pts[0]
        length = float(np.linalg.norm(d))
        straight = length > 0 and (len(pts) == 2 or float(np.abs(np.cross(pts - pts[0], d / length)).max()) < 1e-9)
        if straight:
            starts.append(pts[0])
            ends.append(pts[-1])
            radii.append(c.radius_m)
        else:
            m = pipe_mesh(c, PIPE_SEGMENTS_AROUND)
            bent_v.append(np.asarray(m.vertices))
            bent_f.append(np.asarray(m.faces) + offset)
            offset += len(m.vertices)
    verts, faces = unit_tube()
    if starts:
        s, e, r = np.array(starts), np.array(ends), np.array(radii)
        d = e - s
        length = np.linalg.norm(d, axis=1)
        z = d / length[:, None]
        x, y = _perpendiculars(z)
        wxyzs = quat_wxyz_from_matrix(np.stack([x, y, z], axis=2))
        batch = PipeBatch(
            verts,
            faces,
            wxyzs.astype(np.float32),
            ((s + e) / 2).astype(np.float32),
            np.stack([r, r, length], axis=1).astype(np.float32),
        )
    else:
        batch = PipeBatch(verts, faces, np.zeros((0, 4), np.float32), np.zeros((0, 3), np.float32), np.zeros((0, 3), np.float32))
    return (
        batch,
        np.concatenate(bent_v) if bent_v else np.zeros((0, 3)),
        np.concatenate(bent_f) if bent_f else np.zeros((0, 3), np.int64),
    )


def _chunks(pos: FloatArray, kind_rgb: np.ndarray, speed_rgb: np.ndarray) -> list[PathChunk]:
    """The trajectory in chunks of :data:`CHUNK_POSES` poses, one vertex kept per :data:`COARSE_EVERY` poses.

    A line from kept pose a to kept pose b takes the colour of b (the pose it
    arrives at): far from the probe the colours are a sample of the segments'.
    """
    n = len(pos)
    if n < 2:
        return []
    keep = np.zeros(n, dtype=bool)
    keep[::COARSE_EVERY] = True
    keep[::CHUNK_POSES] = True
    keep[-1] = True
    kept = np.flatnonzero(keep)
    out = []
    for start in range(0, n - 1, CHUNK_POSES):
        stop = min(start + CHUNK_POSES, n - 1)
        idx = kept[np.searchsorted(kept, start) : np.searchsorted(kept, stop, side="right")]
        a, b = idx[:-1], idx[1:]
        nonzero = np.any(pos[a] != pos[b], axis=1)
        a, b = a[nonzero], b[nonzero]
        out.append(
            PathChunk(
                start,
                stop,
                np.stack([pos[a], pos[b]], axis=1).astype(np.float32),
                np.repeat(kind_rgb[b][:, None, :], 2, axis=1),
                np.repeat(speed_rgb[b][:, None, :], 2, axis=1),
            )
        )
    return out


def window_of(index: int, n_poses: int) -> range:
    """The chunks the window around pose ``index`` covers: its own and both neighbours."""
    n_chunks = max(1, -(-(n_poses - 1) // CHUNK_POSES))
    c = min(max(index, 0) // CHUNK_POSES, n_chunks - 1)
    return range(max(c - 1, 0), min(c + 2, n_chunks))


def window_detail(p: PreparedPlan, index: int) -> WindowDetail:
    """Full-resolution path, poses and sealing circles of the window around pose ``index``."""
    n = p.n_poses
    chunks = window_of(index, n)
    start = chunks.start * CHUNK_POSES
    stop = min(chunks.stop * CHUNK_POSES, n - 1)
    pos = p.plan.positions_world_m[start : stop + 1]
    a = np.arange(start, stop)
    nonzero = np.any(pos[1:] != pos[:-1], axis=1)
    a = a[nonzero]
    b = a + 1
    allpos = p.plan.positions_world_m
    comps = {c for c in p.plan.component_of_pose[start : stop + 1] if c is not None}
    idx = [p.features_of_component[c] for c in sorted(comps) if c in p.features_of_component]
    fi = np.concatenate(idx) if idx else np.zeros(0, np.int64)
    feats = [p.features[int(i)] for i in fi]
    circles = circle_segments(
        np.array([f.centre_world_m for f in feats]).reshape(-1, 3),
        np.array([f.axis_world for f in feats]).reshape(-1, 3),
        np.array([f.radius_m for f in feats]),
    )
    return WindowDetail(
        start=start,
        stop=stop,
        chunks=chunks,
        segments=np.stack([allpos[a], allpos[b]], axis=1).astype(np.float32),
        kind_colours=np.repeat(p.pose_kind_rgb[b][:, None, :], 2, axis=1),
        speed_colours=np.repeat(p.pose_speed_rgb[b][:, None, :], 2, axis=1),
        circles=circles,
    )


def near_poses(p: PreparedPlan, index: int) -> range:
    """The poses drawn as axis frames around pose ``index``: :data:`NEAR_AXES` either side."""
    return range(max(index - NEAR_AXES, 0), min(index + NEAR_AXES + 1, p.n_poses))


def prepare_plan(plan_id: int, name: str, document: dict[str, Any], catalog: MemoCatalog) -> PreparedPlan:
    """Meshes, circles, path chunks and per-pose arrays of a plan document (``sniffpath.plan/1`` with its layout)."""
    plan = plan_from_dict(document, f"plan {plan_id}")
    if plan.layout is None:
        raise ValueError(f"plan {plan_id} carries no layout")
    layout, world = prepare(layout_from_data(plan.layout), catalog)
    sensor = catalog.sensor_profile(plan.sensor)
    if sensor is None:
        raise ValueError(f"plan {plan_id}: unknown sensor profile {plan.sensor!r}")

    pipes, bent_v, bent_f = _pipes([c for c in layout.components if isinstance(c, PipeSpec)])
    by_type: dict[str, list[FittingSpec]] = {}
    for c in layout.components:
        if isinstance(c, FittingSpec):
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
    of_component: dict[str, list[int]] = {}
    for i, f in enumerate(features):
        of_component.setdefault(f.component_id, []).append(i)
    centres = np.array([f.centre_world_m for f in features], dtype=np.float32).reshape(-1, 3)

    pos = plan.positions_world_m
    n = plan.n_poses
    kind_table = np.array([KIND_COLOURS.get(s.kind, (100, 100, 100)) for s in plan.segments], dtype=np.uint8).reshape(-1, 3)
    seg = np.asarray(plan.segment_of_pose, dtype=np.int64)
    kind_rgb = kind_table[seg] if n else np.zeros((0, 3), np.uint8)
    v_max_of_pose = np.array([s.v_max_m_s for s in plan.segments], dtype=np.float64)[seg] if n else np.zeros(0)
    inspect_v = [s.v_max_m_s for s in plan.segments if s.kind != "transit"] or [0.05]
    speed_rgb = speed_colours(plan.v_m_s, max(inspect_v))
    axes = matrix_from_quat_wxyz(plan.wxyz) @ PROBE_AXIS_PROBE
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))] if n else np.zeros(0)
    allpts = np.concatenate([pos] + [c.axis_world_m for c in layout.pipes] + [f.positions for f in fittings])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    return PreparedPlan(
        plan_id=plan_id,
        name=name,
        plan=plan,
        world=world,
        sensor=sensor,
        pipes=pipes,
        bent_pipe_vertices=bent_v,
        bent_pipe_faces=bent_f,
        fittings=fittings,
        circle_centres=centres,
        chunks=_chunks(pos, kind_rgb, speed_rgb),
        pose_kind_rgb=kind_rgb,
        pose_speed_rgb=speed_rgb,
        probe_axes=axes,
        arc_m=arc,
        v_max_of_pose=v_max_of_pose,
        features=features,
        features_of_component={k: np.array(v, dtype=np.int64) for k, v in of_component.items()},
        centre_m=(lo + hi) / 2,
        extent_m=max(float(np.linalg.norm(hi - lo)), 0.05),
    )


class PlanCache:
    """Prepared plans by id (a few, most recent kept): every browser on the same plan shares one."""

    def __init__(self, database: Database, keep: int = 4) -> None:
        self.database = database
        self.keep = keep
        self._plans: dict[int, PreparedPlan] = {}
        self._lock = threading.Lock()  # browsers opening the same plan at once prepare it once

    def get(self, plan_id: int) -> PreparedPlan:
        with self._lock:
            if plan_id in self._plans:
                prepared = self._plans.pop(plan_id)
            else:
                stored = documents.get_plan(self.database, plan_id)
                prepared = prepare_plan(plan_id, stored.name, stored.document, catalog_of(self.database))
            self._plans[plan_id] = prepared
            while len(self._plans) > self.keep:
                self._plans.pop(next(iter(self._plans)))
            return prepared

"""Stage 3 of the pipeline: rule-conformant path segments per component.

Per component (paper Sec. pipe:component): initialisation (type, pose, access
direction, mode), feature segmentation (one path per pipe run or sealing circle),
filtering of unreachable poses, and the ordering of the remaining segments.

- horizontal pipe run: straight pass along the top zenith, probe vertical (pointing down);
- vertical pipe run: lateral plunging path on the most open side, probe at the axis;
- transition (bend, inclined run): the rules' conservative choice (plunging), probe at the axis;
- horizontal fitting: straight pass over the nuts following the body's top profile,
  probe vertical; or a plunging loop round each sealing circle when asked;
- vertical fitting: a plunging loop round each sealing circle, probe at the axis.

A pose is unreachable when its handle comes from outside the access cone round the
component's ``access_direction``, crosses a mounting surface, or the probe rod
collides with any component (its own nuts included).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from planner.collision import ObstacleIndex, ProbeBody
from planner.errors import InputError, Problem
from planner.geometry import PipeRun, WorldFeature, WorldLayout
from planner.model import ComponentSpec, FittingSpec, PipeSpec
from rules.path_shapes import plunging_line, plunging_loop, straight_line
from rules.table import TOPOLOGY_RULES
from simulator.bodies import Cylinder
from sniffpath.conventions import UP_WORLD, FloatArray, any_perpendicular


@dataclass(frozen=True)
class GenerationOptions:
    standoff_m: float = 0.002
    """Gap between the probe tip and the surface in the near-surface zone."""
    straight_spacing_m: float = 0.02
    """Pose spacing on straight passes (lines need few poses)."""
    curved_spacing_m: float = 0.005
    """Pose spacing on plunging paths and loops (they need their curvature resolved)."""
    access_cone_deg: float = 100.0
    """A pose is reachable when its handle is within this angle of the access direction."""
    probe: ProbeBody = field(default_factory=ProbeBody)
    force: bool = False
    """Accept every mode override that breaks the rules (the plan records warnings)."""


@dataclass
class PathSegment:
    """Poses of one inspection segment before timing.

    ``positions_m`` ``(N, 3)`` tips; ``pointing`` ``(N, 3)`` unit probe +z;
    ``feature_of_pose`` N ids or None. ``closed`` segments (loops) may start at any pose.
    """

    component_id: str
    feature_id: str | None
    topology: str
    kind: str
    positions_m: FloatArray
    pointing: FloatArray
    feature_of_pose: list[str | None]
    closed: bool = False
    v_max_m_s: float = 0.0

    def reversed(self) -> PathSegment:
        return replace(
            self,
            positions_m=self.positions_m[::-1].copy(),
            pointing=self.pointing[::-1].copy(),
            feature_of_pose=self.feature_of_pose[::-1],
        )

    def rotated(self, start: int) -> PathSegment:
        """A closed segment starting at pose ``start`` and returning to it."""
        idx = np.r_[np.arange(start, len(self.positions_m)), np.arange(0, start + 1)]
        return replace(
            self,
            positions_m=self.positions_m[idx],
            pointing=self.pointing[idx],
            feature_of_pose=[self.feature_of_pose[i] for i in idx],
            closed=False,
        )

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.diff(self.positions_m, axis=0), axis=1).sum())


@dataclass
class ComponentPaths:
    component_id: str
    segments: list[PathSegment]
    removed_poses: int = 0
    warnings: list[str] = field(default_factory=list)


def _topology_of_run(run: PipeRun) -> str:
    return {"horizontal": "horizontal_pipe", "vertical": "vertical_pipe", "transition": "transition"}[run.orientation]


def _fitting_topology(orientation: str) -> str:
    return {"horizontal": "horizontal_fitting", "vertical": "vertical_fitting", "transition": "transition"}[orientation]


def _rule_path(topology: str) -> str:
    return TOPOLOGY_RULES[topology].preferred_path


def _mode_path(mode: str, topology: str) -> str:
    """The path kind a component's ``mode`` asks for on a topology."""
    if mode == "auto":
        return _rule_path(topology)
    if mode == "straight":
        return "straight"
    return "loop" if topology.endswith("fitting") or topology == "transition_fitting" else "plunging"


def _admissible(topology: str, path: str) -> bool:
    rule = TOPOLOGY_RULES[topology]
    loops = {"plunging", "loop"}
    paths = [rule.preferred_path, *[a[0] for a in rule.alternatives]]
    return any(p == path or (p in loops and path in loops) for p in paths)


def choose_path(component: ComponentSpec, topology: str, options: GenerationOptions, where: str) -> tuple[str, str | None]:
    """The path kind for a component's run or body, and a warning if an override was forced.

    Raises InputError when the mode breaks the rules and neither the component nor the
    options set ``force``.
    """
    mode = component.attributes.mode
    path = _mode_path(mode, topology)
    if _admissible(topology, path):
        return path, None
    rule_path = _rule_path(topology)
    message = (
        f"mode '{mode}' breaks the rules for the {topology.replace('_', ' ')}{where} "
        f"(the rule is the {rule_path} path); set attributes.force: true to accept it"
    )
    if component.attributes.force or options.force:
        return (
            path,
            f"{component.id}: forced mode '{mode}' on the {topology.replace('_', ' ')}{where}, against the rule ({rule_path})",
        )
    raise InputError([Problem(f"components[{component.index}].attributes.mode", message)])


# --- pipes ---------------------------------------------------------------------------


def _open_side(
    points_m: FloatArray,
    tangent: FloatArray,
    obstacles: ObstacleIndex,
    options: GenerationOptions,
    radius_m: float,
    preferred: FloatArray | None,
) -> FloatArray:
    """The horizontal-ish side with the most room for the probe rod, or the access direction."""
    if preferred is not None:
        side = preferred - np.dot(preferred, tangent) * tangent
        if np.linalg.norm(side) > 1e-6:
            return side / np.linalg.norm(side)
    u = any_perpendicular(tangent)
    w = np.cross(tangent, u)
    best, best_gap = u, -np.inf
    mid = points_m[len(points_m) // 2]
    for ang in np.radians(np.arange(0, 360, 45)):
        side = np.cos(ang) * u + np.sin(ang) * w
        tip = mid + side * (radius_m + options.standoff_m)
        gap = float(obstacles.rod_clearance_m(tip[None], side[None], options.probe)[0])
        # Prefer sides that are not below the pipe: a handle from below is awkward and often blocked.
        gap -= 0.002 * max(0.0, -float(np.dot(side, UP_WORLD)))
        if gap > best_gap + 1e-9:
            best, best_gap = side, gap
    return best


def pipe_segments(
    pipe: PipeSpec, runs: list[PipeRun], obstacles: ObstacleIndex, options: GenerationOptions
) -> tuple[list[PathSegment], list[str]]:
    segs: list[PathSegment] = []
    warnings: list[str] = []
    access = None if pipe.attributes.access_direction is None else np.asarray(pipe.attributes.access_direction)
    for run in runs:
        topology = _topology_of_run(run)
        where = f" run {run.index}" if len(runs) > 1 else ""
        path, warn = choose_path(pipe, topology, options, where)
        if warn:
            warnings.append(warn)
        pts = run.points_world_m
        near = run.radius_m + options.standoff_m
        for k in range(len(pts) - 1):
            a, b = pts[k], pts[k + 1]
            tangent = (b - a) / np.linalg.norm(b - a)
            if path == "straight":
                top = UP_WORLD - np.dot(UP_WORLD, tangent) * tangent
                if np.linalg.norm(top) < 1e-6:  # a straight line up a vertical pipe: along the open side
                    top = _open_side(pts, tangent, obstacles, options, run.radius_m, access)
                top /= np.linalg.norm(top)
                pos, pointing = straight_line(a + top * near, b + top * near, -top, options.straight_spacing_m)
                kind = "straight"
            else:
                side = UP_WORLD - np.dot(UP_WORLD, tangent) * tangent
                if topology == "vertical_pipe" or np.linalg.norm(side) < 1e-6:
                    side = _open_side(pts, tangent, obstacles, options, run.radius_m, access)
                pos, pointing = plunging_line(a, b, side, near, options.curved_spacing_m)
                kind = "plunging"
            if segs and segs[-1].topology == topology and segs[-1].kind == kind:
                # Consecutive pieces of one bend continue the same segment.
                last = segs[-1]
                last.positions_m = np.concatenate([last.positions_m, pos[1:]])
                last.pointing = np.concatenate([last.pointing, pointing[1:]])
                last.feature_of_pose += [None] * (len(pos) - 1)
                continue
            segs.append(PathSegment(pipe.id, None, topology, kind, pos, pointing, [None] * len(pos)))
    return segs, warnings


# --- fittings --------------------------------------------------------------------------


def _envelope_radius(body: tuple[Cylinder, ...], centre: FloatArray, axis: FloatArray, s_lo: float, s_hi: float) -> float:
    """Largest radius of body cylinders coaxial with ``axis`` through ``centre`` that overlap the axial window."""
    r = 0.0
    for c in body:
        ca = c.axis
        if abs(float(np.dot(ca, axis))) < 0.999:
            continue  # a branch: not part of this axis' profile
        s0 = float(np.dot(np.asarray(c.start_m) - centre, axis))
        s1 = float(np.dot(np.asarray(c.end_m) - centre, axis))
        lo, hi = min(s0, s1), max(s0, s1)
        if hi >= s_lo and lo <= s_hi:
            off = np.asarray(c.start_m) - centre - s0 * axis
            if np.linalg.norm(off) < 1e-6:
                r = max(r, c.radius_m)
    return r


def straight_pass_over_fitting(
    fitting: FittingSpec, features: list[WorldFeature], body: tuple[Cylinder, ...], options: GenerationOptions
) -> PathSegment:
    """A straight pass above the fitting's main axis, following the top of its body profile.

    It runs from 10 mm before the first sealing circle to 10 mm after the last (about
    20 mm per sealing point), the probe vertical. Poses sit over every circle.
    """
    axis = fitting.axis_world
    centre = fitting.position_world_m
    up = UP_WORLD - np.dot(UP_WORLD, axis) * axis
    up /= np.linalg.norm(up)
    s_feat = sorted(float(np.dot(f.centre_world_m - centre, axis)) for f in features) or [0.0]
    half = 0.5 * 0.02
    s_all = np.union1d(np.arange(s_feat[0] - half, s_feat[-1] + half + 1e-9, options.curved_spacing_m), np.array(s_feat))
    rod = options.probe.radius_m
    heights = np.array([_envelope_radius(body, centre, axis, s - rod, s + rod) for s in s_all])
    pos = centre + s_all[:, None] * axis + (heights + options.standoff_m)[:, None] * up
    feats: list[str | None] = []
    for s in s_all:
        near = [f for f in features if abs(float(np.dot(f.centre_world_m - centre, axis)) - s) <= half]
        feats.append(near[0].feature_id if near else None)
    pointing = np.broadcast_to(-up, pos.shape).copy()
    return PathSegment(fitting.id, None, "horizontal_fitting", "straight", pos, pointing, feats)


def loop_round_feature(
    fitting: FittingSpec,
    feature: WorldFeature,
    body: tuple[Cylinder, ...],
    topology: str,
    obstacles: ObstacleIndex,
    options: GenerationOptions,
) -> PathSegment:
    """A plunging loop round one sealing circle, moved clear of the nuts where the rod would hit them.

    The loop stays in the circle's plane at the circle's radius plus the stand-off
    when the probe fits there; otherwise it is shifted along the axis away from the
    body (out over the tube) by up to two rod diameters, and failing that widened to
    clear the body's profile.
    """
    axis = feature.axis_world / np.linalg.norm(feature.axis_world)
    centre0 = feature.centre_world_m
    body_centre = fitting.position_world_m
    outward = 1.0 if float(np.dot(centre0 - body_centre, axis)) >= 0 else -1.0
    rod = options.probe.radius_m
    start_dir = UP_WORLD if abs(float(np.dot(UP_WORLD, axis))) < 0.99 else None
    own = ObstacleIndex({fitting.id: body})
    candidates: list[tuple[FloatArray, float]] = []
    near0 = feature.radius_m + options.standoff_m
    for shift in (0.0, rod + 0.0005, rod + 0.002, 2 * rod + 0.002):
        candidates.append((centre0 + outward * shift * axis, near0))
    env = _envelope_radius(
        body,
        body_centre,
        axis,
        float(np.dot(centre0 - body_centre, axis)) - rod - 0.001,
        float(np.dot(centre0 - body_centre, axis)) + rod + 0.001,
    )
    candidates.append((centre0, max(env, feature.radius_m) + options.standoff_m))
    pos = pointing = None
    for c, near in candidates:
        pos, pointing = plunging_loop(c, axis, near, options.curved_spacing_m, start_direction=start_dir)
        if not own.rod_collides(pos, -pointing, options.probe).any():
            break
    assert pos is not None and pointing is not None
    return PathSegment(
        fitting.id, feature.feature_id, topology, "loop", pos, pointing, [feature.feature_id] * len(pos), closed=True
    )


def fitting_segments(
    fitting: FittingSpec, world: WorldLayout, obstacles: ObstacleIndex, options: GenerationOptions
) -> tuple[list[PathSegment], list[str]]:
    topology = _fitting_topology(world.orientations[fitting.id])
    path, warn = choose_path(fitting, topology, options, "")
    warnings = [warn] if warn else []
    features = world.features[fitting.id]
    body = world.bodies[fitting.id]
    if not features:
        warnings.append(f"{fitting.id}: fitting type {fitting.fitting_type!r} has no sealing features; nothing to inspect")
        return [], warnings
    if path == "straight" and topology == "horizontal_fitting":
        return [straight_pass_over_fitting(fitting, features, body, options)], warnings
    if path == "straight":
        # Forced straight on a vertical or inclined fitting: a line along its open side.
        axis = fitting.axis_world
        s = [float(np.dot(f.centre_world_m - fitting.position_world_m, axis)) for f in features]
        side = _open_side(np.array([fitting.position_world_m]), axis, obstacles, options, max(f.radius_m for f in features), None)
        env = max(_envelope_radius(body, fitting.position_world_m, axis, -1.0, 1.0), max(f.radius_m for f in features))
        a = fitting.position_world_m + (min(s) - 0.01) * axis + side * (env + options.standoff_m)
        b = fitting.position_world_m + (max(s) + 0.01) * axis + side * (env + options.standoff_m)
        pos, pointing = straight_line(a, b, -side, options.curved_spacing_m)
        return [PathSegment(fitting.id, None, topology, "straight", pos, pointing, [None] * len(pos))], warnings
    return [loop_round_feature(fitting, f, body, topology, obstacles, options) for f in features], warnings


# --- reachability ---------------------------------------------------------------------


def reachable_mask(
    segment: PathSegment, access: FloatArray | None, obstacles: ObstacleIndex, options: GenerationOptions
) -> np.ndarray:
    """Boolean ``(N,)``: poses whose handle is inside the access cone and whose rod is clear."""
    handle = -segment.pointing
    ok = np.ones(len(handle), dtype=bool)
    if access is not None:
        ok &= handle @ access >= np.cos(np.radians(options.access_cone_deg))
    ok &= ~obstacles.rod_collides(segment.positions_m, handle, options.probe)
    return ok


def split_reachable(segment: PathSegment, ok: np.ndarray) -> list[PathSegment]:
    """The reachable runs of a segment; a loop broken once becomes one arc that starts after the gap."""
    n = len(ok)
    if ok.all():
        return [segment]
    if not ok.any():
        return []
    idx = np.arange(n)
    if segment.closed:
        first_bad = int(np.argmin(ok))
        idx = np.r_[np.arange(first_bad, n), np.arange(0, first_bad)]
    runs: list[list[int]] = []
    current: list[int] = []
    for i in idx:
        if ok[i]:
            current.append(int(i))
        elif current:
            runs.append(current)
            current = []
    if current:
        runs.append(current)
    out = []
    for r in runs:
        if len(r) < 2:
            continue  # a lone pose is not a path
        out.append(
            replace(
                segment,
                positions_m=segment.positions_m[r],
                pointing=segment.pointing[r],
                feature_of_pose=[segment.feature_of_pose[i] for i in r],
                closed=False,
            )
        )
    return out


def component_paths(
    component: ComponentSpec, world: WorldLayout, obstacles: ObstacleIndex, options: GenerationOptions
) -> ComponentPaths:
    """Stage 3 for one component: generate, filter unreachable poses, keep the reachable runs."""
    if isinstance(component, PipeSpec):
        raw, warnings = pipe_segments(component, world.runs[component.id], obstacles, options)
    else:
        raw, warnings = fitting_segments(component, world, obstacles, options)
    access = None if component.attributes.access_direction is None else np.asarray(component.attributes.access_direction)
    kept: list[PathSegment] = []
    removed = 0
    for seg in raw:
        ok = reachable_mask(seg, access, obstacles, options)
        removed += int((~ok).sum())
        kept += split_reachable(seg, ok)
    if removed:
        warnings.append(f"{component.id}: {removed} unreachable poses removed (access direction, mounting surface or collision)")
    covered = {s.feature_id for s in kept if s.feature_id}
    for seg in raw:
        if seg.feature_id and seg.feature_id not in covered:
            warnings.append(f"{component.id}: sealing feature {seg.feature_id} cannot be reached; it is not inspected")
    return ComponentPaths(component.id, kept, removed, warnings)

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

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from planner.collision import ObstacleIndex, ProbeBody, rod_samples
from planner.errors import InputError, Problem
from planner.geometry import PipeRun, WorldFeature, WorldLayout, classify_direction
from planner.model import ComponentSpec, FittingSpec, PipeSpec
from rules.path_shapes import plunging_loop, plunging_polyline, polyline_length_m, straight_line
from rules.table import TOPOLOGY_RULES
from simulator.bodies import Cylinder, signed_distance_rowwise, stack_cylinders
from sniffpath.conventions import UP_WORLD, FloatArray, any_perpendicular


@dataclass(frozen=True)
class GenerationOptions:
    standoff_m: float = 0.002
    """Gap between the probe tip and the surface in the near-surface zone (plunging paths and loops dip to it)."""
    straight_standoff_m: float = 0.005
    """Gap of a straight pass above the surface: the stand-off of the study's straight passes the simulator is calibrated on."""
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

    def with_poses(self, positions_m: FloatArray, pointing: FloatArray, feature_of_pose: list[str | None]) -> PathSegment:
        """This open segment with other poses (``dataclasses.replace`` costs more than the rest of a split here)."""
        return PathSegment(
            self.component_id,
            self.feature_id,
            self.topology,
            self.kind,
            positions_m,
            pointing,
            feature_of_pose,
            False,
            self.v_max_m_s,
        )

    def reversed(self) -> PathSegment:
        return replace(
            self,
            positions_m=self.positions_m[::-1].copy(),
            pointing=self.pointing[::-1].copy(),
            feature_of_pose=self.feature_of_pose[::-1],
        )

    def rotated(self, start: int) -> PathSegment:
        """A closed segment starting at pose ``start`` and returning to it."""
        n = len(self.positions_m)
        idx = (np.arange(n + 1) + start) % n
        features = self.feature_of_pose
        return self.with_poses(self.positions_m[idx], self.pointing[idx], features[start:] + features[: start + 1])

    @property
    def length_m(self) -> float:
        return polyline_length_m(self.positions_m)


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


_SIDE_ANGLES_RAD = np.radians(np.arange(0, 360, 45))


def _preferred_side(tangent: FloatArray, preferred: FloatArray | None) -> FloatArray | None:
    """The access direction normal to the run, if one is given and not along the run."""
    if preferred is None:
        return None
    side = preferred - np.dot(preferred, tangent) * tangent
    return side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-6 else None


def _side_candidates(
    points_m: FloatArray, tangent: FloatArray, radius_m: float, options: GenerationOptions
) -> tuple[FloatArray, FloatArray]:
    """Eight sides ``(8, 3)`` round the run, and probe tips ``(P*8, 3)`` at three places along it (P <= 3)."""
    u = any_perpendicular(tangent)
    w = np.cross(tangent, u)
    sides = np.cos(_SIDE_ANGLES_RAD)[:, None] * u + np.sin(_SIDE_ANGLES_RAD)[:, None] * w
    k = len(points_m) - 1
    probes = points_m[[k // 4, k // 2, (3 * k) // 4]] if k >= 2 else points_m[:1]
    return sides, (probes[:, None, :] + sides[None, :, :] * (radius_m + options.standoff_m)).reshape(-1, 3)


def _best_side(sides: FloatArray, gaps: FloatArray, options: GenerationOptions) -> FloatArray:
    """The side with the most clear probe places (``gaps`` ``(P, 8)``), not below the pipe if it can be."""
    clear = (gaps >= options.probe.clearance_m).sum(axis=0)
    # Prefer sides that are not below the pipe: a handle from below is awkward and often blocked.
    below = np.maximum(0.0, -(sides @ UP_WORLD))
    score = clear * 10.0 - below + 1e-3 * gaps.min(axis=0)
    return np.asarray(sides[int(np.argmax(score))], dtype=np.float64)


def _open_side(
    points_m: FloatArray,
    tangent: FloatArray,
    obstacles: ObstacleIndex,
    options: GenerationOptions,
    radius_m: float,
    preferred: FloatArray | None,
) -> FloatArray:
    """The horizontal-ish side with the most room for the probe rod, or the access direction."""
    chosen = _preferred_side(tangent, preferred)
    if chosen is not None:
        return chosen
    sides, tips = _side_candidates(points_m, tangent, radius_m, options)
    gaps = obstacles.rod_clearance_m(tips, np.tile(sides, (len(tips) // len(sides), 1)), options.probe)
    return _best_side(sides, gaps.reshape(-1, len(sides)), options)


def _first_vertical_run(runs: list[PipeRun]) -> tuple[PipeRun, FloatArray] | None:
    vertical = [r for r in runs if r.orientation == "vertical"]
    if not vertical:
        return None
    v = vertical[0].points_world_m
    return vertical[0], (v[-1] - v[0]) / np.linalg.norm(v[-1] - v[0])


def working_sides(
    pipes: list[PipeSpec], world: WorldLayout, obstacles: ObstacleIndex, options: GenerationOptions
) -> dict[str, FloatArray]:
    """Each pipe's working side (:func:`pipe_segments`) for every pipe with a vertical run, in one collision query.

    Thousands of vertical runs each asking for 24 probe poses would spend their time
    on per-query overhead.
    """
    out: dict[str, FloatArray] = {}
    asks: list[tuple[str, FloatArray, int]] = []
    tips_all: list[FloatArray] = []
    handles_all: list[FloatArray] = []
    for pipe in pipes:
        first = _first_vertical_run(world.runs[pipe.id])
        if first is None:
            continue
        run, tangent = first
        access = None if pipe.attributes.access_direction is None else np.asarray(pipe.attributes.access_direction)
        chosen = _preferred_side(tangent, access)
        if chosen is not None:
            out[pipe.id] = chosen
            continue
        sides, tips = _side_candidates(run.points_world_m, tangent, run.radius_m, options)
        asks.append((pipe.id, sides, len(tips)))
        tips_all.append(tips)
        handles_all.append(np.tile(sides, (len(tips) // len(sides), 1)))
    if asks:
        gaps = obstacles.rod_clearance_m(np.concatenate(tips_all), np.concatenate(handles_all), options.probe)
        k = 0
        for pipe_id, sides, n in asks:
            out[pipe_id] = _best_side(sides, gaps[k : k + n].reshape(-1, len(sides)), options)
            k += n
    return out


def pipe_segments(
    pipe: PipeSpec,
    runs: list[PipeRun],
    obstacles: ObstacleIndex,
    options: GenerationOptions,
    working_side: FloatArray | None = None,
) -> tuple[list[PathSegment], list[str]]:
    """One segment per run: straight along the top zenith, or plunging beside the axis (bends as one curve).

    ``working_side`` is the pipe's side from :func:`working_sides` when the caller has it.
    """
    segs: list[PathSegment] = []
    warnings: list[str] = []
    access = None if pipe.attributes.access_direction is None else np.asarray(pipe.attributes.access_direction)
    # One working side for the whole pipe, so its plunging runs and bends join up: the
    # most open side of its first vertical run, else the top.
    first = _first_vertical_run(runs)
    if working_side is not None:
        side_of_pipe = working_side
    elif first is not None:
        side_of_pipe = _open_side(first[0].points_world_m, first[1], obstacles, options, first[0].radius_m, access)
    else:
        side_of_pipe = UP_WORLD if access is None else access
    for run in runs:
        topology = _topology_of_run(run)
        where = f" run {run.index}" if len(runs) > 1 else ""
        path, warn = choose_path(pipe, topology, options, where)
        if warn:
            warnings.append(warn)
        pts = run.points_world_m
        tangent = (pts[-1] - pts[0]) / np.linalg.norm(pts[-1] - pts[0])
        if path == "straight":
            top = UP_WORLD - np.dot(UP_WORLD, tangent) * tangent
            if np.linalg.norm(top) < 1e-6:  # a forced straight line up a vertical pipe: along the open side
                top = _open_side(pts, tangent, obstacles, options, run.radius_m, access)
            top /= np.linalg.norm(top)
            above = run.radius_m + options.straight_standoff_m
            pos, pointing = straight_line(pts[0] + top * above, pts[-1] + top * above, -top, options.straight_spacing_m)
            kind = "straight"
        else:
            hint = side_of_pipe
            if topology == "transition":
                # A bend or an inclined run works from its upper side, where the buoyant gas goes.
                up = UP_WORLD - np.dot(UP_WORLD, tangent) * tangent
                if np.linalg.norm(up) > 1e-3:
                    hint = up / np.linalg.norm(up)
            pos, pointing = plunging_polyline(pts, hint, run.radius_m + options.standoff_m, options.curved_spacing_m)
            kind = "plunging"
        segs.append(PathSegment(pipe.id, f"run{run.index}", topology, kind, pos, pointing, [None] * len(pos)))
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


def straight_pass_over_leg(
    fitting: FittingSpec, features: list[WorldFeature], body: tuple[Cylinder, ...], topology: str, options: GenerationOptions
) -> PathSegment:
    """A straight pass above one line of sealing circles, following the top of the body profile.

    It runs from 10 mm before the first circle to 10 mm after the last (about 20 mm
    per sealing point), the probe vertical, with a pose over every circle.
    """
    axis = features[0].axis_world / np.linalg.norm(features[0].axis_world)
    origin = features[0].centre_world_m
    up = UP_WORLD - np.dot(UP_WORLD, axis) * axis
    if np.linalg.norm(up) < 1e-6:  # a forced straight pass on a vertical line: along its open side
        up = np.array([1.0, 0.0, 0.0]) - axis[0] * axis
    up /= np.linalg.norm(up)
    s_feat = sorted(float(np.dot(f.centre_world_m - origin, axis)) for f in features)
    half = 0.5 * 0.02
    s_all = np.union1d(np.arange(s_feat[0] - half, s_feat[-1] + half + 1e-9, options.curved_spacing_m), np.array(s_feat))
    rod = options.probe.radius_m
    radius = max(f.radius_m for f in features)
    heights = np.array([max(_envelope_radius(body, origin, axis, x - rod, x + rod), radius) for x in s_all])
    pos = origin + s_all[:, None] * axis + (heights + options.straight_standoff_m)[:, None] * up
    feats: list[str | None] = []
    for x in s_all:
        near = [f for f in features if abs(float(np.dot(f.centre_world_m - origin, axis)) - x) <= half]
        feats.append(near[0].feature_id if near else None)
    pointing = np.broadcast_to(-up, pos.shape).copy()
    return PathSegment(fitting.id, None, topology, "straight", pos, pointing, feats)


def _rod_hits_body(tips: FloatArray, pointing: FloatArray, body: tuple[Cylinder, ...], probe: ProbeBody) -> bool:
    """Whether the rod at any of these poses comes too close to the given cylinders (exact, no index)."""
    samples = rod_samples(tips, -pointing, probe).reshape(-1, 3)
    starts, ends, radii = stack_cylinders(body)
    n, c = len(samples), len(radii)
    d = signed_distance_rowwise(np.repeat(samples, c, axis=0), np.tile(starts, (n, 1)), np.tile(ends, (n, 1)), np.tile(radii, n))
    return bool((d.min() if len(d) else np.inf) < probe.radius_m + probe.clearance_m)


@lru_cache(maxsize=256)
def _canonical_loop(near_mm: float, spacing_mm: float) -> tuple[FloatArray, FloatArray]:
    """A plunging loop round the z axis starting on +x (lengths in whole 0.01 mm steps, for caching)."""
    return plunging_loop(
        np.zeros(3), np.array([0.0, 0.0, 1.0]), near_mm / 1000.0, spacing_mm / 1000.0, start_direction=np.array([1.0, 0.0, 0.0])
    )


def _loop(
    centre: FloatArray, axis: FloatArray, near_m: float, spacing_m: float, start_dir: FloatArray | None
) -> tuple[FloatArray, FloatArray]:
    pos0, dir0 = _canonical_loop(round(near_m * 1000.0, 2), round(spacing_m * 1000.0, 2))
    a = axis / np.linalg.norm(axis)
    u = any_perpendicular(a) if start_dir is None else start_dir - np.dot(start_dir, a) * a
    if np.linalg.norm(u) < 1e-9:
        u = any_perpendicular(a)
    u = u / np.linalg.norm(u)
    R = np.stack([u, np.cross(a, u), a], axis=1)
    return centre + pos0 @ R.T, dir0 @ R.T


def loop_round_feature(
    fitting: FittingSpec, feature: WorldFeature, body: tuple[Cylinder, ...], topology: str, options: GenerationOptions
) -> PathSegment:
    """A plunging loop round one sealing circle, moved clear of the nuts where the rod would hit them.

    The loop stays in the circle's plane at the circle's radius plus the stand-off
    when the probe fits there; otherwise it is shifted along the axis away from the
    body (out over the tube) by up to two rod diameters, and failing that widened to
    clear the body's profile — the collision with the union nuts that the study's
    prototype still had.
    """
    axis = feature.axis_world / np.linalg.norm(feature.axis_world)
    centre0 = feature.centre_world_m
    s0 = float(np.dot(centre0 - fitting.position_world_m, axis))
    outward = 1.0 if s0 >= 0 else -1.0
    rod = options.probe.radius_m
    start_dir = UP_WORLD if abs(float(np.dot(UP_WORLD, axis))) < 0.99 else None
    near0 = feature.radius_m + options.standoff_m
    candidates = [(centre0 + outward * shift * axis, near0) for shift in (0.0, rod + 0.0005, rod + 0.002, 2 * rod + 0.002)]
    env = _envelope_radius(body, fitting.position_world_m, axis, s0 - rod - 0.001, s0 + rod + 0.001)
    candidates.append((centre0, max(env, feature.radius_m) + options.standoff_m))
    for c, near in candidates:
        pos, pointing = _loop(c, axis, near, options.curved_spacing_m, start_dir)
        if not _rod_hits_body(pos, pointing, body, options.probe):
            break
    return PathSegment(
        fitting.id, feature.feature_id, topology, "loop", pos, pointing, [feature.feature_id] * len(pos), closed=True
    )


def feature_lines(features: list[WorldFeature]) -> list[list[WorldFeature]]:
    """Sealing circles grouped by the straight line their axes share (a union: one line; a tee: run and branch)."""
    groups: list[list[WorldFeature]] = []
    for f in features:
        a = f.axis_world / np.linalg.norm(f.axis_world)
        for g in groups:
            g0 = g[0]
            b = g0.axis_world / np.linalg.norm(g0.axis_world)
            off = f.centre_world_m - g0.centre_world_m
            if abs(float(np.dot(a, b))) > 0.999 and np.linalg.norm(off - np.dot(off, b) * b) < 1e-4:
                g.append(f)
                break
        else:
            groups.append([f])
    return groups


def fitting_segments(fitting: FittingSpec, world: WorldLayout, options: GenerationOptions) -> tuple[list[PathSegment], list[str]]:
    """Per line of sealing circles: a straight pass where the line is horizontal, loops where it is vertical.

    A tee on a horizontal run with its branch up thus gets a straight pass over the
    run's nuts and loops round the branch's; the mode override applies to every line.
    """
    features = world.features[fitting.id]
    body = world.bodies[fitting.id]
    if not features:
        return [], [f"{fitting.id}: fitting type {fitting.fitting_type!r} has no sealing features; nothing to inspect"]
    warnings: list[str] = []
    lines = feature_lines(features)
    choices = []
    for line in lines:
        topology = _fitting_topology(classify_direction(line[0].axis_world / np.linalg.norm(line[0].axis_world)))
        where = f" line through {line[0].feature_id}" if len(lines) > 1 else ""
        path, warn = choose_path(fitting, topology, options, where)
        if warn:
            warnings.append(warn)
        choices.append((path, topology))

    def generate() -> list[PathSegment]:
        out: list[PathSegment] = []
        for line, (path, topology) in zip(lines, choices, strict=True):
            if path == "straight":
                out.append(straight_pass_over_leg(fitting, line, body, topology, options))
            else:
                out += [loop_round_feature(fitting, f, body, topology, options) for f in line]
        return out

    return _at_fitting(fitting, (tuple(choices), options), generate), warnings


def _at_fitting(fitting: FittingSpec, key: tuple[object, ...], generate: Callable[[], list[PathSegment]]) -> list[PathSegment]:
    """``generate()``'s paths for this fitting, cached by type, rotation and ``key``.

    Identical fittings at the same orientation get identical paths up to translation,
    so the paths are kept relative to the fitting's origin and moved to each one.
    """
    full_key = (fitting.fitting_type, np.round(fitting.T_world_component[:3, :3], 9).tobytes(), *key)
    cached = _FITTING_PATHS.get(full_key)
    if cached is None:
        cached = [replace(seg, positions_m=seg.positions_m - fitting.position_world_m) for seg in generate()]
        if len(_FITTING_PATHS) > 4096:
            _FITTING_PATHS.clear()
        _FITTING_PATHS[full_key] = cached
    return [replace(seg, component_id=fitting.id, positions_m=seg.positions_m + fitting.position_world_m) for seg in cached]


_FITTING_PATHS: dict[object, list[PathSegment]] = {}
"""Generated fitting paths relative to the fitting's origin (:func:`_at_fitting`), by type, rotation and what was generated."""


# --- reachability ---------------------------------------------------------------------


def split_reachable(segment: PathSegment, ok: np.ndarray) -> list[PathSegment]:
    """The reachable runs of a segment; a loop broken once becomes one arc that starts after the gap."""
    n = len(ok)
    if ok.all():
        return [segment]
    if not ok.any():
        return []
    features = segment.feature_of_pose
    order = np.arange(n)
    if segment.closed:  # start the walk at the first gap, so the arc across the loop's seam stays whole
        first_bad = int(np.argmin(ok))
        order = (order + first_bad) % n
        features = features[first_bad:] + features[:first_bad]
    padded = np.zeros(n + 2, dtype=np.int8)  # (np.r_ costs more than the rest of this function)
    padded[1:-1] = ok[order]
    edges = np.diff(padded)
    out = []
    for a, b in zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True):
        if b - a < 2:
            continue  # a lone pose is not a path
        r = order[a:b]
        out.append(segment.with_poses(segment.positions_m[r], segment.pointing[r], features[a:b]))
    return out


REMOVED_SHARE_WARNING = 0.25
"""Warn about removed poses only when a component loses more than this share of them."""


def _reachable_mask(
    flat: list[tuple[ComponentSpec, PathSegment]], obstacles: ObstacleIndex, options: GenerationOptions
) -> list[np.ndarray]:
    """Per segment, which poses are reachable: rod clear, handle inside the access cone. One batched query."""
    if not flat:
        return []
    tips = np.concatenate([seg.positions_m for _, seg in flat])
    handles = -np.concatenate([seg.pointing for _, seg in flat])
    clear = ~obstacles.rod_collides(tips, handles, options.probe)
    masks = []
    k = 0
    for c, seg in flat:
        n = len(seg.positions_m)
        ok = clear[k : k + n].copy()
        k += n
        if c.attributes.access_direction is not None:
            ok &= -seg.pointing @ np.asarray(c.attributes.access_direction) >= np.cos(np.radians(options.access_cone_deg))
        masks.append(ok)
    return masks


def _loops_for_blocked_passes(
    components: list[ComponentSpec],
    raw: dict[str, list[PathSegment]],
    out: dict[str, ComponentPaths],
    world: WorldLayout,
    options: GenerationOptions,
) -> list[tuple[ComponentSpec, PathSegment]]:
    """Loops round the sealing circles a fitting's straight pass cannot reach (the rules' admissible alternative).

    A tee's run nuts next to a branch that rises from the body block the vertical
    probe over them, while a loop round each circle still finds room beside and
    below. Only for fittings in ``auto`` mode: a mode the user chose is kept.
    """
    extra: list[tuple[ComponentSpec, PathSegment]] = []
    for c in components:
        if not isinstance(c, FittingSpec) or c.attributes.mode != "auto":
            continue
        covered = {f for s in out[c.id].segments for f in s.feature_of_pose if f}
        for seg in raw[c.id]:
            if seg.kind != "straight" or not _admissible(seg.topology or "", "loop"):
                continue
            missing = sorted({f for f in seg.feature_of_pose if f} - covered)
            for f in world.features[c.id]:
                if f.feature_id not in missing:
                    continue
                topology = seg.topology or ""
                # Called at once by _at_fitting when not cached, so the loop variables are current.
                loops = _at_fitting(
                    c,
                    ("blocked-pass loop", f.feature_id, topology, options),
                    lambda: [loop_round_feature(c, f, world.bodies[c.id], topology, options)],  # noqa: B023
                )
                extra += [(c, loop) for loop in loops]
    return extra


def filter_reachable(
    components: list[ComponentSpec],
    raw: dict[str, list[PathSegment]],
    obstacles: ObstacleIndex,
    options: GenerationOptions,
    world: WorldLayout | None = None,
) -> dict[str, ComponentPaths]:
    """Drop unreachable poses of every component at once (one batched collision query), keep the reachable runs.

    With ``world``, sealing circles that a fitting's straight pass cannot reach get a
    loop of their own where that is reachable (:func:`_loops_for_blocked_passes`).
    """
    flat = [(c, seg) for c in components for seg in raw[c.id]]
    out = {c.id: ComponentPaths(c.id, []) for c in components}
    for (c, seg), ok in zip(flat, _reachable_mask(flat, obstacles, options), strict=True):
        paths = out[c.id]
        paths.removed_poses += int((~ok).sum())
        paths.segments += split_reachable(seg, ok)
    if world is not None:
        extra = _loops_for_blocked_passes(components, raw, out, world, options)
        for (c, seg), ok in zip(extra, _reachable_mask(extra, obstacles, options), strict=True):
            out[c.id].segments += split_reachable(seg, ok)
    for c in components:
        paths = out[c.id]
        total = sum(len(seg.positions_m) for seg in raw[c.id])
        if total and paths.removed_poses > REMOVED_SHARE_WARNING * total:
            paths.warnings.append(
                f"{c.id}: {paths.removed_poses} of {total} poses unreachable (access direction, mounting surface or collision) and removed"
            )
        covered = {s.feature_id for s in paths.segments if s.feature_id}
        covered |= {f for s in paths.segments for f in s.feature_of_pose if f}
        for seg in raw[c.id]:
            wanted = {seg.feature_id} if seg.feature_id else {f for f in seg.feature_of_pose if f}
            for fid in sorted(wanted - covered):
                what = f"run {fid[3:]}" if isinstance(c, PipeSpec) else f"sealing feature {fid}"
                paths.warnings.append(f"{c.id}: {what} cannot be reached; it is not inspected")
    return out

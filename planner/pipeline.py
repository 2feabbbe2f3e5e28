"""The planning pipeline: layout + catalog -> one continuous, timed, rule-conformant trajectory.

Stage 1 frames (:mod:`planner.geometry`), stage 2 order (:mod:`planner.ordering`),
stage 3 per-component generation (:mod:`planner.generation`), stage 4 linking
(:mod:`planner.linking`), then speeds (:mod:`planner.speeds`) and timing. The
verification against the worst-case leak ensemble is :mod:`planner.verify`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.catalog import FeatureCatalog, FittingType
from planner.chains import Link, links_from_ports
from planner.collector import collector_paused
from planner.collision import ObstacleIndex
from planner.errors import InputError, Problem
from planner.generation import (
    GenerationOptions,
    PathSegment,
    filter_reachable,
    fitting_segments,
    pipe_segments,
    working_sides,
)
from planner.geometry import WorldLayout, build_world
from planner.layout import LayoutFile
from planner.leak_ensemble import Site, feature_site, run_site
from planner.linking import Transit, TransitOptions, order_segments, plan_transits
from planner.model import FittingSpec, Layout, PipeSpec, check_fitting_types, resolve_layout
from planner.order_worker import PendingOrder, Worker, start_order, uses_worker
from planner.ordering import STRATEGIES, Node
from planner.plan import OrderStep, Plan, Segment, pose_steps
from planner.speeds import SpeedDesign, SpeedDesigner
from rules.table import TABLE_SENSOR
from simulator.sensor import SensorProfile
from sniffpath.conventions import (
    FloatArray,
    R_world_probe_from_directions,
    quat_wxyz_from_matrix,
    quats_in_one_hemisphere,
    transform_points,
)

Progress = Callable[[str], None]


@dataclass(frozen=True)
class PlanOptions:
    sensor: str = "XXS-H2"
    min_rate_mln_min: float = 20.0
    strategy: str | None = None
    """Overrides the layout's strategy when set."""
    required_margin: float = 1.0
    """SM_kons every feature must reach (1 = just the threshold)."""
    speed_floor_m_s: float = 0.005
    """Below this speed a segment runs at the floor and holds a dwell instead."""
    transit_speed_m_s: float = 0.05
    n_directions: int = 8
    repetitions: int = 5
    seed: int = 0
    order_time_budget_s: float = 120.0
    """A safety net for the order's search. It ends well before on plants up to 20,000
    fittings (about 6 s at 5,000, in the worker alongside generation; 22 s at 20,000), so the
    order, and the plan, do not depend on how busy the machine is; a search cut short by
    this bound would."""
    repair: bool = True
    """Verify the plan and repair what misses ``required_margin`` (slower segments, dwells; :mod:`planner.repair`)."""
    repair_rounds: int = 4
    """At most this many verify-and-repair rounds."""
    repair_max_dwell_s: float | None = None
    """Longest dwell a repair may hold; None: three T90 of the sensor (a held reading has all but settled)."""
    generation: GenerationOptions = field(default_factory=GenerationOptions)
    transit: TransitOptions = field(default_factory=TransitOptions)


def _noop(_: str) -> None:
    return None


def sensor_from(catalog: FeatureCatalog, name: str) -> SensorProfile:
    s = catalog.sensor_profile(name)
    if s is None:
        known = ", ".join(catalog.sensor_profile_names()) or "(none)"
        raise InputError([Problem("sensor", f"unknown sensor profile {name!r}; known: {known}")])
    return s


def check_options(options: PlanOptions) -> None:
    problems = []
    if not np.isfinite(options.min_rate_mln_min) or options.min_rate_mln_min <= 0:
        problems.append(Problem("min_rate_mln_min", f"must be > 0, got {options.min_rate_mln_min!r}"))
    if options.strategy is not None and options.strategy not in STRATEGIES:
        problems.append(Problem("strategy", f"must be one of {', '.join(STRATEGIES)}, got {options.strategy!r}"))
    if not np.isfinite(options.required_margin) or options.required_margin <= 0:
        problems.append(Problem("required_margin", f"must be > 0, got {options.required_margin!r}"))
    if not np.isfinite(options.speed_floor_m_s) or options.speed_floor_m_s <= 0:
        problems.append(Problem("speed_floor_m_s", f"must be > 0, got {options.speed_floor_m_s!r}"))
    if options.repair_rounds < 1:
        problems.append(Problem("repair_rounds", f"must be at least 1, got {options.repair_rounds}"))
    if options.repair_max_dwell_s is not None and not (
        np.isfinite(options.repair_max_dwell_s) and options.repair_max_dwell_s > 0
    ):
        problems.append(Problem("repair_max_dwell_s", f"must be > 0, got {options.repair_max_dwell_s!r}"))
    if options.n_directions < 8:
        problems.append(Problem("n_directions", f"must be at least 8, got {options.n_directions}"))
    if problems:
        raise InputError(problems)


def ordering_nodes(world: WorldLayout) -> tuple[list[Node], list[Link]]:
    """Stage 2 input: one node per component, and the links where pipes meet fitting ports."""
    return layout_nodes(world.layout, world.fitting_types)


def layout_nodes(layout: Layout, fitting_types: Mapping[str, FittingType]) -> tuple[list[Node], list[Link]]:
    """:func:`ordering_nodes` from the resolved layout alone (no bodies or features needed)."""
    nodes = []
    pipe_ends = []
    ports = []
    for k, c in enumerate(layout.components):
        if isinstance(c, PipeSpec):
            nodes.append(Node(c.id, c.axis_world_m[0], c.axis_world_m[-1], c.attributes.order_hint, c.index))
            pipe_ends.append((k, c.axis_world_m[0], c.axis_world_m[-1]))
        else:
            nodes.append(Node(c.id, c.position_world_m, c.position_world_m, c.attributes.order_hint, c.index))
            ft = fitting_types[c.fitting_type]
            if ft.ports:
                ports.append((k, transform_points(c.T_world_component, np.array([p.position_m for p in ft.ports]))))
    return nodes, links_from_ports(pipe_ends, ports)


def sites_of(component_id: str, world: WorldLayout, options: PlanOptions) -> list[Site]:
    """The leak sites of a component: its sealing circles, or its pipe runs."""
    c = world.layout.component(component_id)
    body = world.bodies[component_id]
    if isinstance(c, FittingSpec):
        return [feature_site(f, body, options.min_rate_mln_min, options.n_directions) for f in world.features[component_id]]
    return [run_site(r, body, options.min_rate_mln_min, options.n_directions) for r in world.runs[component_id]]


@dataclass
class _Run:
    """Consecutive poses of one segment, before times are known."""

    positions: FloatArray
    pointing: FloatArray
    v_m_s: float
    hold_s: float
    component_id: str | None
    feature_id: str | None
    topology: str | None
    kind: str
    feature_of_pose: list[str | None]


class _Assembler:
    """Collects segments and transits in order; :meth:`finish` lays out the pose arrays and times."""

    def __init__(self, options: PlanOptions) -> None:
        self.options = options
        self.runs: list[_Run] = []
        self.warnings: list[str] = []

    def add_transit(self, tr: Transit, label: str) -> None:
        if not tr.clear:
            self.warnings.append(f"transit {label}: no collision-free move found; the straight move is kept, check it on site")
        if len(tr.positions_m) == 2:  # a move that goes nowhere adds no poses
            step, turn = tr.positions_m[1] - tr.positions_m[0], tr.pointing[1] @ tr.pointing[0]
            if step @ step < 1e-18 and turn > 1 - 1e-9:
                return
        n = len(tr.positions_m) - 1
        v = self.options.transit_speed_m_s
        self.runs.append(_Run(tr.positions_m[1:], tr.pointing[1:], v, 0.0, None, None, None, "transit", [None] * n))

    def inspect(self, s: PathSegment, v: float, dwell_pose: int | None = None, dwell_s: float = 0.0) -> None:
        """The segment's poses at speed ``v``; with a dwell, split after ``dwell_pose`` by a hold there."""
        if dwell_pose is None:  # the common case, without the slicing below
            self.runs.append(
                _Run(s.positions_m, s.pointing, v, 0.0, s.component_id, s.feature_id, s.topology, s.kind, s.feature_of_pose)
            )
            return
        cut = dwell_pose + 1
        for n_part, (i0, i1) in enumerate([(0, cut), (cut, len(s.positions_m))]):
            if i1 > i0:
                self.runs.append(
                    _Run(
                        s.positions_m[i0:i1],
                        s.pointing[i0:i1],
                        v,
                        0.0,
                        s.component_id,
                        s.feature_id,
                        s.topology,
                        s.kind,
                        s.feature_of_pose[i0:i1],
                    )
                )
            if n_part == 0:
                k = dwell_pose
                self.runs.append(
                    _Run(
                        s.positions_m[k : k + 1],
                        s.pointing[k : k + 1],
                        0.0,
                        dwell_s,
                        s.component_id,
                        s.feature_id,
                        s.topology,
                        "dwell",
                        s.feature_of_pose[k : k + 1],
                    )
                )

    def finish(
        self,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, np.ndarray, list[str | None], list[str | None], list[Segment]]:
        """Positions (N, 3), pointing (N, 3), speeds (N,), times (N,), segment of pose (N,), component and feature ids, segments."""
        if not self.runs:
            z = np.zeros((0, 3))
            return z, z, np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64), [], [], []
        counts = np.array([len(r.positions) for r in self.runs])
        pos = np.concatenate([r.positions for r in self.runs])
        pointing = np.concatenate([r.pointing for r in self.runs])
        v = np.repeat([r.v_m_s for r in self.runs], counts)
        hold = np.repeat([r.hold_s for r in self.runs], counts)
        step, dt = pose_steps(pos, v, hold)
        t = np.cumsum(dt)
        seg_of_pose = np.repeat(np.arange(len(self.runs)), counts)
        stops = np.cumsum(counts)
        starts = stops - counts
        seg_len = np.add.reduceat(step, starts)
        seg_dur = np.add.reduceat(dt, starts)
        # Plain Python numbers first: indexing numpy arrays element by element costs more than the Segments.
        columns = zip(seg_len.tolist(), seg_dur.tolist(), starts.tolist(), stops.tolist(), strict=True)
        segments = [
            Segment(i, r.component_id, r.feature_id, r.topology, r.kind, r.v_m_s, length, duration, start, stop)
            for i, (r, (length, duration, start, stop)) in enumerate(zip(self.runs, columns, strict=True))
        ]
        comp = [r.component_id for r in self.runs for _ in range(len(r.positions))]
        feat = [f for r in self.runs for f in r.feature_of_pose]
        return pos, pointing, v, t, seg_of_pose, comp, feat, segments


def _start_order(
    layout: Layout, fitting_types: Mapping[str, FittingType], options: PlanOptions, worker: Worker | None = None
) -> PendingOrder:
    nodes, links = layout_nodes(layout, fitting_types)
    strategy = options.strategy or layout.strategy
    return start_order(strategy, nodes, layout.start_world_m, links, options.order_time_budget_s, worker)


def _wxyz_from_pointing(pointing: FloatArray, block: int = 16_384) -> FloatArray:
    """Probe orientations ``(N, 4)`` wxyz from pointing directions ``(N, 3)``, in blocks.

    The conversion's temporaries are ~130 bytes a pose: in one piece, 400,000 poses
    would map 50 MB of fresh pages, which costs more here than the arithmetic.
    """
    return np.concatenate(
        [quat_wxyz_from_matrix(R_world_probe_from_directions(pointing[i : i + block])) for i in range(0, len(pointing), block)]
    )


def _generate(
    layout: Layout, world: WorldLayout, options: PlanOptions, core_busy: Callable[[], bool] | None = None
) -> tuple[dict[str, list[PathSegment]], list[str], ObstacleIndex]:
    """Every component's paths before reachability, their warnings in layout order, and the collision index.

    ``core_busy``: true while an order worker holds the other core (the collision queries then use one thread).
    (Building the index on a thread while fitting paths are generated gained nothing:
    the order worker has the other core then, and both hold the GIL often.)
    """
    obstacles = ObstacleIndex(world.bodies, layout.mounting_planes, core_busy)
    sides = working_sides(layout.pipes, world, obstacles, options.generation)
    generated = {
        c.id: pipe_segments(c, world.runs[c.id], obstacles, options.generation, sides.get(c.id))
        if isinstance(c, PipeSpec)
        else fitting_segments(c, world, options.generation)
        for c in layout.components
    }
    raw = {c.id: generated[c.id][0] for c in layout.components}
    return raw, [w for c in layout.components for w in generated[c.id][1]], obstacles


def plan_world(
    layout: Layout,
    world: WorldLayout,
    catalog: FeatureCatalog,
    options: PlanOptions,
    progress: Progress = _noop,
    layout_data: dict[str, Any] | None = None,
    order: PendingOrder | None = None,
) -> Plan:
    """Stages 2-4 and the speeds for a layout in the world frame.

    ``order``: stage 2 already started for this layout (:func:`plan_layout` starts it
    before stage 1 ends); without it, it is started here.
    """
    sensor = sensor_from(catalog, options.sensor)
    strategy = options.strategy or layout.strategy
    t0 = time.perf_counter()
    # Stage 2 needs only the nodes: on a large layout it runs in a worker while stage 3 runs here.
    collect_order = order or _start_order(layout, world.fitting_types, options)
    t1 = time.perf_counter()
    # Generation leaves the order worker a core while it searches.
    raw, gen_warnings, obstacles = _generate(layout, world, options, lambda: collect_order.searching)
    reachable = filter_reachable(list(layout.components), raw, obstacles, options.generation, world)
    progress(f"generate: {sum(len(v) for v in raw.values())} segments, reachability checked in {time.perf_counter() - t1:.2f} s")
    visits, in_worker = collect_order()
    where = "in a worker, alongside generation" if in_worker else "in-process"
    progress(f"order: {len(visits)} components by '{strategy}' ({where}), ready {time.perf_counter() - t0:.2f} s after the start")
    t2 = time.perf_counter()
    designer = SpeedDesigner(sensor, options.required_margin, options.speed_floor_m_s, options.repetitions, options.seed)
    asm = _Assembler(options)
    asm.warnings += gen_warnings
    order_steps: list[OrderStep] = []
    here = visits[0].entry_m if visits else np.zeros(3)
    # Pass 1: the order of segments and their speeds.
    planned: list[tuple[PathSegment, SpeedDesign]] = []
    for visit in visits:
        paths = reachable[visit.component_id]
        asm.warnings += paths.warnings
        segs = order_segments(here, paths.segments)
        if not segs:
            asm.warnings.append(f"{visit.component_id}: no reachable inspection pose; the component is not inspected")
            order_steps.append(OrderStep(visit.component_id, visit.entry_m, visit.exit_m))
            continue
        sites = sites_of(visit.component_id, world, options) if sensor.name != TABLE_SENSOR else []
        for s in segs:
            relevant = [st for st in sites if st.feature_id == s.feature_id] if s.feature_id else sites
            design = designer.design(s, relevant)
            if design.dwell_pose is not None and not np.isfinite(design.dwell_s):
                asm.warnings.append(
                    f"{s.component_id}: {sensor.name} cannot reach SM_kons {options.required_margin:g} on this {s.kind} path even holding still"
                )
            planned.append((s, design))
        order_steps.append(OrderStep(visit.component_id, segs[0].positions_m[0], segs[-1].positions_m[-1]))
        here = segs[-1].positions_m[-1]
    # Pass 2: every transit planned in batches of collision queries.
    ends = [(planned[i][0], planned[i + 1][0]) for i in range(len(planned) - 1)]
    transits = plan_transits(
        np.array([x.positions_m[-1] for x, _ in ends]).reshape(-1, 3),
        np.array([x.pointing[-1] for x, _ in ends]).reshape(-1, 3),
        np.array([y.positions_m[0] for _, y in ends]).reshape(-1, 3),
        np.array([y.pointing[0] for _, y in ends]).reshape(-1, 3),
        obstacles,
        options.generation.probe,
        options.transit,
    )
    blocked = sum(1 for t in transits if not t.clear)
    progress(
        f"link: {len(transits)} transits, {sum(1 for t in transits if len(t.positions_m) > 2)} round an obstacle, {blocked} without a clear way"
    )
    for i, (s, design) in enumerate(planned):
        if i > 0:
            asm.add_transit(transits[i - 1], f"to {s.component_id}")
        dwell_s = design.dwell_s if np.isfinite(design.dwell_s) else 0.0
        asm.inspect(s, design.v_m_s, design.dwell_pose if dwell_s > 0 else None, dwell_s)
    positions, pointing, v, t, seg_of_pose, comp, feat, segments = asm.finish()
    progress(f"link + speeds: {len(positions)} poses, {len(segments)} segments in {time.perf_counter() - t2:.2f} s")
    wxyz = quats_in_one_hemisphere(_wxyz_from_pointing(pointing)) if len(positions) else np.zeros((0, 4))
    return Plan(
        layout_name=layout.name,
        sensor=sensor.name,
        min_rate_mln_min=options.min_rate_mln_min,
        strategy=strategy,
        order=order_steps,
        segments=segments,
        positions_world_m=positions,
        wxyz=wxyz,
        v_m_s=v,
        t_s=t,
        segment_of_pose=seg_of_pose,
        component_of_pose=comp,
        feature_of_pose=feat,
        warnings=list(dict.fromkeys(asm.warnings)),
        layout=layout_data,
    )


def prepare(layout_file: LayoutFile, catalog: FeatureCatalog) -> tuple[Layout, WorldLayout]:
    """Stage 1: resolve units and poses, check fitting types, put everything in the world frame."""
    layout = resolve_layout(layout_file)
    return layout, build_world(layout, catalog, check_fitting_types(layout, catalog))


@collector_paused()
def plan_layout(
    layout_file: LayoutFile, catalog: FeatureCatalog, options: PlanOptions | None = None, progress: Progress = _noop
) -> Plan:
    """Plan a validated layout file against a feature catalog; with ``options.repair``, verify and repair it."""
    options = options or PlanOptions()
    check_options(options)
    sensor_from(catalog, options.sensor)
    t0 = time.perf_counter()
    # A large layout's order worker starts now, so its start-up overlaps stage 1, and it
    # gets its job as soon as the poses are resolved, before bodies and features are built.
    worker = Worker.start() if uses_worker(options.strategy or layout_file.strategy, len(layout_file.components)) else None
    try:
        layout = resolve_layout(layout_file)
        types = check_fitting_types(layout, catalog)
        order = _start_order(layout, types, options, worker)
        world = build_world(layout, catalog, types)
        progress(f"frames: {len(layout.components)} components in the world frame in {time.perf_counter() - t0:.2f} s")
        layout_data = layout_file.model_dump(mode="json", exclude_none=True)
        plan = plan_world(layout, world, catalog, options, progress, layout_data, order=order)
    finally:
        if worker is not None:
            worker.close()
    if not options.repair:
        return plan
    from planner.repair import repair_plan  # it verifies, and verification plans the baseline with this module

    return repair_plan(plan, layout, world, catalog, options, progress).plan


def straight_only(layout_file: LayoutFile) -> LayoutFile:
    """The layout with every component forced to the straight path: the scan an operator makes without SniffPath."""
    data = layout_file.model_dump(mode="json", exclude_none=True)
    for c in data["components"]:
        attrs = c.setdefault("attributes", {})
        attrs["mode"] = "straight"
        attrs["force"] = True
        attrs.pop("access_direction", None)
    return LayoutFile.model_validate(data)

"""One browser's guidance state: the plan it shows, the current pose, playback, the probe, the virtual leak, the live reading.

Every viser client gets its own :class:`GuidanceSession` (keyed by the client id in
:class:`web.viewer.ViewerHub`), with client-scoped scene nodes and GUI, so several
browsers step through plans independently. The hub calls :meth:`GuidanceSession.tick`
at :data:`TICK_HZ`; each tick moves the probe (auto-play or hand-dragged), feeds the
tip concentration to the session's streaming sensor and redraws the chart.

Playback moves a cursor along the plan: at the planned speed the cursor is the
plan's own time (dwells included); at a chosen speed it is the path length,
covered at that speed (no dwells) — too fast for the segment's admissible speed
raises a warning, and the reading shows what that costs. ``time ×`` runs the
simulated clock faster than the wall clock (the sensor sees simulated time).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import viser
import viser.uplot

from planner.errors import InputError
from planner.model import FittingSpec, PipeSpec
from web.leaks import LeakPlace, virtual_leak
from web.live import LiveReading
from web.scene import (
    CIRCLE_COLOUR,
    KIND_COLOURS,
    NEAR_AXES,
    PreparedPlan,
    WindowDetail,
    near_poses,
    window_detail,
    window_of,
)

if TYPE_CHECKING:
    from web.viewer import ViewerHub

TICK_HZ = 25.0
CHART_SAMPLES = 750
"""Bounded chart buffer: 30 s at 25 Hz."""
PIPE_COLOUR = (185, 190, 200)
QUIET_CHART_S = 1.0
"""With the probe at rest and no leak the chart is redrawn this often (s), not at every tick."""
SPEED_TOLERANCE = 1.05
TIME_FACTORS = ("1", "2", "5", "10", "20")
PLAYBACK_SPEEDS = ("planned", "chosen")
COLOUR_BY = ("segment kind", "speed")


class GuidanceSession:
    """The guidance state of one viser client."""

    def __init__(self, hub: ViewerHub, client: viser.ClientHandle, plan_id: int | None = None) -> None:
        """``plan_id``: the stored plan to open (default, or if there is no such plan: the newest)."""
        self.hub = hub
        self.client = client
        self.lock = threading.RLock()
        self.prepared: PreparedPlan | None = None
        self.live: LiveReading | None = None
        self.index = 0
        self.t_cursor = 0.0  # plan time (planned speed)
        self.s_cursor = 0.0  # path length (chosen speed)
        self.playing = False
        self.dragging_position: np.ndarray | None = None
        self.t_sim = 0.0
        self.position = np.zeros(3)
        self.axis = np.array([0.0, 0.0, 1.0])
        self.speed_m_s = 0.0
        self.v_max_m_s = 0.0
        self.detected_at: float | None = None
        self.leak_label = "none"
        self.buffer: deque[tuple[float, float, float]] = deque(maxlen=CHART_SAMPLES)
        self.nodes: dict[str, Any] = {}
        self._last_panel = 0.0
        self._last_chart = 0.0
        self.window: WindowDetail | None = None
        self.near: range | None = None
        self._build_gui(plan_id)

    # --- GUI -------------------------------------------------------------------------

    def _build_gui(self, plan_id: int | None) -> None:
        gui = self.client.gui
        gui.configure_theme(show_share_button=False, control_width="large", titlebar_content=None, show_logo=False)
        options = self.hub.plan_options(must_hold=plan_id)
        asked = next((o for o in options if o.split(":")[0] == str(plan_id)), None)
        self.plan_dropdown = gui.add_dropdown(
            "Plan", options or ("(no stored plan)",), initial_value=asked or (options[0] if options else None)
        )
        self.plan_dropdown.on_update(lambda _: self._load_selected())
        with gui.add_folder("Step through the poses"):
            self.prev_button = gui.add_button("Previous", icon=viser.Icon.ARROW_LEFT, hint="key: arrow left")
            self.next_button = gui.add_button("Next", icon=viser.Icon.ARROW_RIGHT, hint="key: arrow right")
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, hint="key: space")
            self.pose_slider = gui.add_slider("Pose", min=0, max=1, step=1, initial_value=0)
            self.playback = gui.add_dropdown("Playback speed", PLAYBACK_SPEEDS, initial_value="planned")
            self.chosen_speed = gui.add_number("Chosen speed (mm/s)", 20.0, min=0.5, max=500.0, step=0.5)
            self.time_factor = gui.add_dropdown(
                "Time ×", TIME_FACTORS, initial_value="1", hint="simulated seconds per wall-clock second"
            )
            self.colour_by = gui.add_dropdown("Colour path by", COLOUR_BY, initial_value="segment kind")
            self.drag_probe = gui.add_checkbox("Drag the probe by hand", False)
        self.panel = gui.add_markdown("")
        self.reading = gui.add_markdown("")
        self.chart = gui.add_uplot(
            data=(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2)),
            series=(
                viser.uplot.Series(label="t (s)"),
                viser.uplot.Series(label="tip (ppm)", stroke="#999999", width=1),
                viser.uplot.Series(label="reading (ppm)", stroke="#1e78e6", width=2),
                viser.uplot.Series(label="threshold", stroke="#dc1e1e", width=1, dash=(6.0, 4.0)),
            ),
            title="Simulated sensor",
            scales={"x": {"time": False}},
            aspect=1.6,
        )
        with gui.add_folder("Virtual leak"):
            self.leak_component = gui.add_text("Component", "", hint="a component id; empty: the one at the current pose")
            self.leak_feature = gui.add_dropdown("Sealing feature", ("(nearest)",), initial_value="(nearest)")
            self.leak_direction = gui.add_slider("Outflow direction (deg)", min=0, max=345, step=15, initial_value=0)
            self.leak_rate = gui.add_number("Rate (mln/min)", 20.0, min=0.1, max=1000.0, step=0.1)
            self.leak_geometry = gui.add_dropdown("Geometry", ("auto", "gap", "hole", "slit"), initial_value="auto")
            self.place_button = gui.add_button("Place leak", icon=viser.Icon.MAP_PIN)
            self.remove_button = gui.add_button("Remove leak", icon=viser.Icon.TRASH)
            self.reset_button = gui.add_button("Reset sensor", icon=viser.Icon.REFRESH)
        self.prev_button.on_click(lambda _: self.step(-1))
        self.next_button.on_click(lambda _: self.step(+1))
        self.play_button.on_click(lambda _: self.toggle_play())
        self.pose_slider.on_update(lambda _: self._slider_moved())
        self.colour_by.on_update(lambda _: self._colour_path())
        self.drag_probe.on_update(lambda _: self._toggle_drag())
        self.playback.on_update(lambda _: self._sync_cursors_from_index())
        self.place_button.on_click(lambda _: self.place_leak())
        self.remove_button.on_click(lambda _: self.remove_leak())
        self.reset_button.on_click(lambda _: self.reset_sensor())
        self.leak_component.on_update(lambda _: self._fill_features())
        for label, key, action in (
            ("Next pose", "arrowright", lambda: self.step(+1)),
            ("Previous pose", "arrowleft", lambda: self.step(-1)),
            ("Play / pause", "space", self.toggle_play),
        ):
            command = gui.add_command(label, hotkey=key)  # type: ignore[arg-type]
            command.on_trigger(_caller(action))
        self._load_selected()

    # --- loading a plan --------------------------------------------------------------------

    def _load_selected(self) -> None:
        value = self.plan_dropdown.value
        if not value or not value.split(":")[0].isdigit():
            self.panel.content = "No stored plan yet: upload a layout and plan it on the [planning page](/)."
            return
        self.load(int(value.split(":")[0]))

    def select_plan(self, plan_id: int) -> None:
        """Show stored plan ``plan_id`` (refreshes the dropdown)."""
        options = self.hub.plan_options(must_hold=plan_id)
        match = next((o for o in options if o.split(":")[0] == str(plan_id)), None)
        if match is None:
            return
        self.plan_dropdown.options = options
        if self.plan_dropdown.value == match:
            self.load(plan_id)
        else:
            self.plan_dropdown.value = match  # type: ignore[misc]  # triggers the load; viser setter

    def load(self, plan_id: int) -> None:
        prepared = self.hub.plans.get(plan_id)
        with self.lock:
            self.prepared = prepared
            self.live = LiveReading(prepared.sensor)
            self.playing = False
            self.play_button.label = "Play"
            self.index = 0
            self.t_cursor = self.s_cursor = 0.0
            self.buffer.clear()
            self.detected_at = None
            self.leak_label = "none"
            n = prepared.n_poses
            self.pose_slider.max = max(n - 1, 1)
            self.pose_slider.value = 0  # type: ignore[misc]  # viser's setter (mypy cannot see asymmetric properties)
            self._draw(prepared)
            self._move_probe_to_index()
        self._fill_features()

    def _draw(self, p: PreparedPlan) -> None:
        scene = self.client.scene
        for node in reversed(list(self.nodes.values())):  # children (added later) first
            node.remove()
        self.nodes = {}
        self.window = None
        self.near = None
        with self.client.atomic():
            if len(p.pipes.positions):
                self.nodes["pipes"] = scene.add_batched_meshes_simple(
                    "/components/pipes",
                    p.pipes.vertices,
                    p.pipes.faces,
                    p.pipes.wxyzs,
                    p.pipes.positions,
                    batched_scales=p.pipes.scales,
                    batched_colors=PIPE_COLOUR,
                    lod="off",
                    cast_shadow=False,
                    receive_shadow=False,
                )
            if len(p.bent_pipe_faces):
                self.nodes["bent_pipes"] = scene.add_mesh_simple(
                    "/components/bent_pipes", p.bent_pipe_vertices, p.bent_pipe_faces, color=PIPE_COLOUR
                )
            for k, batch in enumerate(p.fittings):
                self.nodes[f"fittings{k}"] = scene.add_batched_meshes_simple(
                    f"/components/fittings/{k}",
                    batch.vertices,
                    batch.faces,
                    batch.wxyzs,
                    batch.positions,
                    batched_colors=(200, 165, 90),
                    lod="off",
                    cast_shadow=False,
                    receive_shadow=False,
                )
            if len(p.circle_centres):
                self.nodes["circle_points"] = scene.add_point_cloud(
                    "/sealing_circles/all",
                    p.circle_centres,
                    CIRCLE_COLOUR,
                    point_size=0.004,
                    point_shape="circle",
                )
            speed = self.colour_by.value == "speed"
            for k, chunk in enumerate(p.chunks):
                self.nodes[f"chunk{k}"] = scene.add_line_segments(
                    f"/trajectory/{k}",
                    chunk.segments,
                    chunk.speed_colours if speed else chunk.kind_colours,
                    thickness=2.0,
                    thickness_units="screen",
                )
            shown = np.arange(0, p.n_poses, p.axes_stride)
            axes = scene.add_batched_axes(
                "/poses/all",
                p.plan.wxyz[shown],
                p.plan.positions_world_m[shown],
                axes_length=min(0.006, p.extent_m / 150),
                axes_radius=min(0.0004, p.extent_m / 2000),
            )
            axes.on_click(self._pose_clicked)
            self.nodes["poses"] = axes
            probe = scene.add_frame("/probe", show_axes=True, axes_length=0.02, axes_radius=0.0012, origin_radius=0.003)
            self.nodes["probe"] = probe
            self.nodes["probe_body"] = scene.add_icosphere("/probe/tip", radius=0.0035, color=(20, 200, 60))
            self._update_window()
            self._update_near_poses()
            self.client.camera.look_at = tuple(p.centre_m)
            self.client.camera.position = tuple(p.centre_m + np.array([0.35, -0.55, 0.35]) * p.extent_m)
            self.client.camera.up_direction = (0.0, 0.0, 1.0)

    def _update_window(self) -> None:
        """Show the chunks around the current pose at full resolution (every segment, pose and sealing circle)."""
        p = self.prepared
        if p is None or p.n_poses < 2:
            return
        chunks = window_of(self.index, p.n_poses)
        if self.window is not None and self.window.chunks == chunks:
            return
        old = self.window.chunks if self.window is not None else range(0)
        detail = window_detail(p, self.index)
        scene = self.client.scene
        with self.client.atomic():
            for k in old:
                if k not in chunks:
                    self.nodes[f"chunk{k}"].visible = True
            for k in chunks:
                self.nodes[f"chunk{k}"].visible = False
            for key in ("detail_path", "detail_circles"):
                node = self.nodes.pop(key, None)
                if node is not None:
                    node.remove()
            if len(detail.segments):
                speed = self.colour_by.value == "speed"
                self.nodes["detail_path"] = scene.add_line_segments(
                    "/trajectory/detail",
                    detail.segments,
                    detail.speed_colours if speed else detail.kind_colours,
                    thickness=2.0,
                    thickness_units="screen",
                )
            if len(detail.circles):
                self.nodes["detail_circles"] = scene.add_line_segments(
                    "/sealing_circles/near", detail.circles, CIRCLE_COLOUR, thickness=2.5, thickness_units="screen"
                )
        self.window = detail

    def _update_near_poses(self) -> None:
        """Draw the poses around the current one as axis frames (moved on when the probe nears their end)."""
        p = self.prepared
        if p is None:
            return
        near, h = self.near, NEAR_AXES // 2
        if near is not None:
            low_ok = near.start == 0 or self.index >= near.start + h
            high_ok = near.stop == p.n_poses or self.index < near.stop - h
            if low_ok and high_ok and self.index in near:
                return
        near = near_poses(p, self.index)
        self.near = near
        old = self.nodes.pop("near_poses", None)
        if old is not None:
            old.remove()
        axes = self.client.scene.add_batched_axes(
            "/poses/near",
            p.plan.wxyz[near.start : near.stop],
            p.plan.positions_world_m[near.start : near.stop],
            axes_length=min(0.006, p.extent_m / 150),
            axes_radius=min(0.0004, p.extent_m / 2000),
        )
        axes.on_click(self._near_pose_clicked)
        self.nodes["near_poses"] = axes

    def _colour_path(self) -> None:
        p = self.prepared
        if p is None:
            return
        speed = self.colour_by.value == "speed"
        with self.client.atomic():
            for k, chunk in enumerate(p.chunks):
                node = self.nodes.get(f"chunk{k}")
                if node is not None:
                    node.colors = chunk.speed_colours if speed else chunk.kind_colours
            detail = self.nodes.get("detail_path")
            if detail is not None and self.window is not None:
                detail.colors = self.window.speed_colours if speed else self.window.kind_colours

    # --- stepping and playback -------------------------------------------------------------

    def step(self, delta: int) -> None:
        with self.lock:
            if self.prepared is None:
                return
            self.playing = False
            self.play_button.label = "Play"
            self.go_to(int(np.clip(self.index + delta, 0, self.prepared.n_poses - 1)))

    def go_to(self, index: int) -> None:
        with self.lock:
            if self.prepared is None:
                return
            self.index = int(np.clip(index, 0, self.prepared.n_poses - 1))
            self._sync_cursors_from_index()
            self._move_probe_to_index()
            self.panel.content = self._panel_text(self.prepared)  # now, not at the next tick
            if int(self.pose_slider.value) != self.index:
                self.pose_slider.value = self.index  # type: ignore[misc]  # viser's setter (mypy cannot see asymmetric properties)

    def _sync_cursors_from_index(self) -> None:
        p = self.prepared
        if p is None:
            return
        self.t_cursor = float(p.plan.t_s[self.index])
        self.s_cursor = float(p.arc_m[self.index])

    def _slider_moved(self) -> None:
        if int(self.pose_slider.value) != self.index:
            self.go_to(int(self.pose_slider.value))

    def _pose_clicked(self, event: Any) -> None:
        if event.instance_index is not None and self.prepared is not None:
            self.playing = False
            self.play_button.label = "Play"
            self.go_to(int(event.instance_index) * self.prepared.axes_stride)

    def _near_pose_clicked(self, event: Any) -> None:
        if event.instance_index is not None and self.near is not None:
            self.playing = False
            self.play_button.label = "Play"
            self.go_to(self.near.start + int(event.instance_index))

    def toggle_play(self) -> None:
        with self.lock:
            if self.prepared is None:
                return
            if not self.playing and self.index >= self.prepared.n_poses - 1:
                self.go_to(0)
            self.playing = not self.playing
            self.play_button.label = "Pause" if self.playing else "Play"
            if self.playing and self.drag_probe.value:
                self.drag_probe.value = False  # type: ignore[misc]  # viser's setter (mypy cannot see asymmetric properties)

    def _move_probe_to_index(self) -> None:
        p = self.prepared
        if p is None or p.n_poses == 0:
            return
        self.position = p.plan.positions_world_m[self.index].copy()
        self.axis = p.probe_axes[self.index].copy()
        probe = self.nodes.get("probe")
        if probe is not None:
            probe.position = tuple(self.position)
            probe.wxyz = tuple(p.plan.wxyz[self.index])
        self._update_window()
        self._update_near_poses()

    def _advance(self, dt_sim: float) -> None:
        """Move the cursor by ``dt_sim`` simulated seconds; sets the probe pose, speed and index."""
        p = self.prepared
        assert p is not None
        plan = p.plan
        n = p.n_poses
        if self.playback.value == "planned":
            self.t_cursor = min(self.t_cursor + dt_sim, float(plan.t_s[-1]))
            i = int(np.clip(np.searchsorted(plan.t_s, self.t_cursor, side="right") - 1, 0, n - 1))
            j = min(i + 1, n - 1)
            span = float(plan.t_s[j] - plan.t_s[i])
            f = 0.0 if span <= 0 else (self.t_cursor - float(plan.t_s[i])) / span
            self.speed_m_s = float(plan.v_m_s[j]) if j > i else 0.0
            done = self.t_cursor >= float(plan.t_s[-1])
        else:
            v = float(self.chosen_speed.value) / 1000.0
            self.s_cursor = min(self.s_cursor + v * dt_sim, float(p.arc_m[-1]))
            i = int(np.clip(np.searchsorted(p.arc_m, self.s_cursor, side="right") - 1, 0, n - 1))
            j = min(i + 1, n - 1)
            span = float(p.arc_m[j] - p.arc_m[i])
            f = 0.0 if span <= 0 else (self.s_cursor - float(p.arc_m[i])) / span
            self.speed_m_s = v
            done = self.s_cursor >= float(p.arc_m[-1])
        pos = plan.positions_world_m
        self.position = pos[i] + f * (pos[j] - pos[i])
        self.axis = p.probe_axes[j] if f > 0.5 else p.probe_axes[i]
        self.v_max_m_s = float(p.v_max_of_pose[j])
        self.index = j if f >= 0.999 else i
        probe = self.nodes.get("probe")
        if probe is not None:
            probe.position = tuple(self.position)
            probe.wxyz = tuple(plan.wxyz[j if f > 0.5 else i])
        self._update_window()
        self._update_near_poses()
        if done:
            self.playing = False
            self.play_button.label = "Play"

    # --- dragging by hand ------------------------------------------------------------------

    def _toggle_drag(self) -> None:
        with self.lock:
            control = self.nodes.pop("drag", None)
            if control is not None:
                control.remove()
            self.dragging_position = None
            if not self.drag_probe.value or self.prepared is None:
                return
            self.playing = False
            self.play_button.label = "Play"
            control = self.client.scene.add_transform_controls(
                "/drag_probe", scale=0.06, position=self.position.copy(), disable_rotations=True, depth_test=False
            )
            control.on_update(self._dragged)
            self.nodes["drag"] = control

    def _dragged(self, event: Any) -> None:
        with self.lock:
            self.dragging_position = np.array(event.target.position, dtype=np.float64)

    # --- virtual leak --------------------------------------------------------------------------

    def _component_for_leak(self) -> str | None:
        p = self.prepared
        if p is None:
            return None
        typed = self.leak_component.value.strip()
        if typed:
            return typed
        comp = p.plan.component_of_pose[self.index]
        if comp is None:  # a transit: the nearest component on the way
            comp = next((c for c in p.plan.component_of_pose[self.index :] if c is not None), None)
        return comp

    def _fill_features(self) -> None:
        p = self.prepared
        if p is None:
            return
        comp = self.leak_component.value.strip()
        feats = [f.feature_id for f in p.world.features.get(comp, [])] if comp else []
        self.leak_feature.options = ("(nearest)", *feats)
        self.leak_feature.value = "(nearest)"  # type: ignore[misc]  # viser's setter (mypy cannot see asymmetric properties)

    def place_leak(self) -> None:
        """Put the virtual leak at the chosen (or current) component: a sealing feature, or the pipe point nearest the probe."""
        with self.lock:
            p = self.prepared
            comp = self._component_for_leak()
            if p is None or comp is None or self.live is None:
                return
            try:
                component = p.world.layout.component(comp)
            except KeyError:
                self.reading.content = f"**No component `{comp}`** in this layout."
                return
            feature_id = None if self.leak_feature.value == "(nearest)" else self.leak_feature.value
            along = 0.5
            if isinstance(component, FittingSpec) and feature_id is None:
                feats = p.world.features.get(comp, [])
                if feats:
                    feature_id = min(feats, key=lambda f: float(np.linalg.norm(f.centre_world_m - self.position))).feature_id
            if isinstance(component, PipeSpec):
                along = _along_nearest(component.axis_world_m, self.position)
            geometry = None if self.leak_geometry.value == "auto" else self.leak_geometry.value
            try:
                leak = virtual_leak(
                    p.world,
                    LeakPlace(comp, feature_id, along),
                    float(self.leak_rate.value),
                    float(self.leak_direction.value),
                    geometry,
                )
            except InputError as exc:
                self.reading.content = f"**Cannot place the leak:** {exc}"
                return
            self.live.set_leak(leak)
            self.detected_at = None
            where = f"{comp} / {feature_id}" if feature_id else f"{comp} at {along:.0%} of its length"
            self.leak_label = f"{leak.geometry} {leak.rate_mln_min:g} mln/min at {where}, outflow {self.leak_direction.value:g}°"
            old = self.nodes.pop("leak", None)
            if old is not None:
                old.remove()
            self.nodes["leak"] = self.client.scene.add_icosphere(
                "/leak", radius=0.004, color=(255, 0, 200), position=tuple(leak.position_world_m)
            )
            self.nodes["leak_arrow"] = self.client.scene.add_line_segments(
                "/leak/outflow",
                np.array([[[0.0, 0.0, 0.0], list(leak.outflow_world * 0.03)]]),
                (255, 0, 200),
                thickness=4,
                thickness_units="screen",
            )

    def remove_leak(self) -> None:
        with self.lock:
            if self.live is not None:
                self.live.set_leak(None)
            self.leak_label = "none"
            for key in ("leak_arrow", "leak"):
                node = self.nodes.pop(key, None)
                if node is not None:
                    node.remove()

    def reset_sensor(self) -> None:
        with self.lock:
            if self.live is not None:
                self.live.reset()
            self.buffer.clear()
            self.detected_at = None

    # --- the tick --------------------------------------------------------------------------------

    def tick(self, dt_wall: float) -> None:
        """Advance the probe and the sensor by one tick; redraw the chart and the panel."""
        with self.lock:
            p, live = self.prepared, self.live
            if p is None or live is None or p.n_poses == 0:
                return
            dt_sim = dt_wall * float(self.time_factor.value)
            self.t_sim += dt_sim
            if self.dragging_position is not None:
                previous = self.position
                self.position = self.dragging_position
                moved = float(np.linalg.norm(self.position - previous))
                self.speed_m_s = 0.7 * self.speed_m_s + 0.3 * (moved / dt_sim if dt_sim > 0 else 0.0)
                nearest = int(np.argmin(np.linalg.norm(p.plan.positions_world_m - self.position, axis=1)))
                self.index = nearest
                self.v_max_m_s = float(p.v_max_of_pose[nearest])
                self.axis = p.probe_axes[nearest]
                probe = self.nodes.get("probe")
                if probe is not None:
                    probe.position = tuple(self.position)
                self._update_window()
                self._update_near_poses()
            elif self.playing:
                self._advance(dt_sim)
            else:
                self.speed_m_s = 0.0
                self.v_max_m_s = float(p.v_max_of_pose[self.index])
            sample = live.step(self.t_sim, self.position, self.axis)
            self.buffer.append((self.t_sim, sample.c_tip_ppm, sample.reading_ppm))
            if sample.detected and self.detected_at is None:
                self.detected_at = self.t_sim
            now = time.monotonic()
            # Nothing moves and no leak: the chart is a flat line; redraw it once a second, not at every tick
            # (a slow browser that falls behind the messages falls behind the operator too).
            quiet = not self.playing and self.dragging_position is None and live.field is None and sample.reading_ppm < 1e-9
            with self.client.atomic():
                if not quiet or now - self._last_chart >= QUIET_CHART_S:
                    self._last_chart = now
                    data = np.array(self.buffer)
                    threshold = np.full(len(data), p.sensor.threshold_ppm)
                    self.chart.data = (data[:, 0], data[:, 1], data[:, 2], threshold)
                if self.playing and int(self.pose_slider.value) != self.index:
                    self.pose_slider.value = self.index  # type: ignore[misc]  # viser's setter (mypy cannot see asymmetric properties)
                if now - self._last_panel > 0.2:
                    self._last_panel = now
                    panel = self._panel_text(p)
                    if panel != self.panel.content:
                        self.panel.content = panel
                    reading = self._reading_text(p, sample.c_tip_ppm, sample.reading_ppm)
                    if reading != self.reading.content:
                        self.reading.content = reading

    def _panel_text(self, p: PreparedPlan) -> str:
        plan = p.plan
        i = self.index
        seg = plan.segments[int(plan.segment_of_pose[i])]
        dwell = sum(
            float(plan.t_s[k] - plan.t_s[k - 1]) for k in range(max(seg.pose_start, 1), seg.pose_stop) if plan.v_m_s[k] == 0.0
        )
        comp = seg.component_id or "transit"
        feature = f" / {seg.feature_id}" if seg.feature_id else ""
        colour = "#{:02x}{:02x}{:02x}".format(*KIND_COLOURS.get(seg.kind, (100, 100, 100)))
        total_t = float(plan.t_s[-1]) if plan.n_poses else 0.0
        return (
            f"**Pose {i + 1} of {plan.n_poses}** ({100.0 * (i + 1) / plan.n_poses:.0f} %)  \n"
            f"Component: **{comp}**{feature}  \n"
            f"Segment: <span style='color:{colour}'>■</span> **{seg.kind}**"
            f"{' (' + seg.topology.replace('_', ' ') + ')' if seg.topology else ''}  \n"
            f"Admissible speed: **{seg.v_max_m_s * 1000:.1f} mm/s**  \n"
            f"Dwell in this segment: **{dwell:.1f} s**  \n"
            f"Plan time: {float(plan.t_s[i]):.1f} s of {total_t:.1f} s"
        )

    def _reading_text(self, p: PreparedPlan, c_tip: float, reading: float) -> str:
        s = p.sensor
        lines = [
            f"Sensor **{s.name}** (T90 {s.t90_s:g} s, delay {s.delay_s:g} s, threshold {s.threshold_ppm:g} ppm)  ",
            f"Leak: {self.leak_label}  ",
            f"Reading: **{reading:.1f} ppm** (tip {c_tip:.1f} ppm)  ",
        ]
        if self.detected_at is not None:
            lines.append(f"<span style='color:#0a0;font-weight:bold'>DETECTED</span> at t = {self.detected_at:.1f} s  ")
        else:
            lines.append("not detected yet  ")
        if self.speed_m_s > self.v_max_m_s * SPEED_TOLERANCE and self.speed_m_s > 1e-4:
            lines.append(
                f"<span style='color:#d00;font-weight:bold'>TOO FAST</span>: "
                f"{self.speed_m_s * 1000:.1f} mm/s > admissible {self.v_max_m_s * 1000:.1f} mm/s  "
            )
        else:
            lines.append(f"Probe speed {self.speed_m_s * 1000:.1f} mm/s (admissible {self.v_max_m_s * 1000:.1f} mm/s)  ")
        return "\n".join(lines)


def _caller(action: Callable[[], None]) -> Callable[[Any], None]:
    def call(_: Any) -> None:
        action()

    return call


def _along_nearest(points: np.ndarray, p: np.ndarray) -> float:
    """The fraction along polyline ``points (K, 3)`` of the point nearest ``p (3,)``."""
    seg = np.diff(points, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    cum = np.r_[0.0, np.cumsum(lengths)]
    best, best_s = np.inf, 0.0
    for k in range(len(seg)):
        u = float(np.clip(np.dot(p - points[k], seg[k]) / max(lengths[k] ** 2, 1e-18), 0.0, 1.0))
        d = float(np.linalg.norm(points[k] + u * seg[k] - p))
        if d < best:
            best, best_s = d, cum[k] + u * lengths[k]
    return best_s / max(cum[-1], 1e-12)

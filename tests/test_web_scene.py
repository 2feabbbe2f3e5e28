"""The guidance scene of a generated plant: light to send, yet every pose, segment and sealing circle near the probe is drawn."""

from __future__ import annotations

import numpy as np
import pytest

from planner.catalog_file import builtin_catalog
from planner.examples import electrolyzer
from planner.layout_io import layout_from_data
from planner.meshes import pipe_mesh
from planner.model import PipeSpec
from planner.pipeline import PlanOptions, plan_layout, prepare
from planner.plan import plan_to_dict
from sniffpath.conventions import matrix_from_quat_wxyz
from web.catalog import MemoCatalog
from web.scene import (
    CHUNK_POSES,
    COARSE_EVERY,
    NEAR_AXES,
    PreparedPlan,
    near_poses,
    prepare_plan,
    unit_tube,
    window_detail,
    window_of,
)


@pytest.fixture(scope="module")
def prepared() -> PreparedPlan:
    catalog = builtin_catalog()
    plan = plan_layout(layout_from_data(electrolyzer(60, seed=2)), catalog, PlanOptions())
    assert plan.n_poses > 2 * CHUNK_POSES  # several chunks
    return prepare_plan(1, "generated", plan_to_dict(plan), MemoCatalog(catalog))


def test_far_from_the_probe_the_path_is_decimated_but_follows_the_poses(prepared: PreparedPlan) -> None:
    p = prepared
    pos = p.plan.positions_world_m
    n = p.n_poses
    coarse = sum(len(c.segments) for c in p.chunks)
    assert coarse <= n / COARSE_EVERY + len(p.chunks)  # far fewer lines than poses
    # Chunks tile the path; every line joins two poses of its chunk, in order, and takes the colour of the pose it reaches.
    assert [c.start for c in p.chunks] == list(range(0, n - 1, CHUNK_POSES)) and p.chunks[-1].stop == n - 1
    for chunk in p.chunks:
        part = pos[chunk.start : chunk.stop + 1]
        for k in (0, len(chunk.segments) // 2, len(chunk.segments) - 1):
            a, b = chunk.segments[k].astype(np.float64)
            at_a = np.flatnonzero(np.linalg.norm(part - a, axis=1) < 1e-6)
            at_b = np.flatnonzero(np.linalg.norm(part - b, axis=1) < 1e-6)
            pairs = [(ia, ib) for ia in at_a for ib in at_b if 0 < ib - ia <= COARSE_EVERY]
            assert pairs, (chunk.start, k)
            assert any((p.pose_kind_rgb[chunk.start + ib] == chunk.kind_colours[k, 1]).all() for _, ib in pairs)


def test_the_window_draws_every_segment_pose_and_sealing_circle_near_the_probe(prepared: PreparedPlan) -> None:
    p = prepared
    index = CHUNK_POSES + 10
    detail = window_detail(p, index)
    assert list(detail.chunks) == list(window_of(index, p.n_poses)) == [0, 1, 2]
    assert detail.start <= index <= detail.stop
    pos = p.plan.positions_world_m[detail.start : detail.stop + 1]
    moving = int(np.any(pos[1:] != pos[:-1], axis=1).sum())
    assert len(detail.segments) == moving  # every pose-to-pose segment (dwells have none)
    near = near_poses(p, index)
    assert near.start < index < near.stop - 1 and len(near) == 2 * NEAR_AXES + 1
    visited = {c for c in p.plan.component_of_pose[detail.start : detail.stop + 1] if c}
    n_circles = sum(len(p.world.features.get(c, [])) for c in visited)
    assert n_circles > 0 and len(detail.circles) == n_circles * 24
    # The circles lie at their radius around their centre.
    f = p.world.features[sorted(c for c in visited if c in p.world.features)[0]][0]
    ring = detail.circles[:, 0].astype(np.float64)
    d = np.linalg.norm(ring - f.centre_world_m, axis=1)
    assert np.isclose(d, f.radius_m, atol=1e-6).sum() >= 24


def test_straight_pipes_are_unit_tube_instances_that_cover_the_pipe(prepared: PreparedPlan) -> None:
    p = prepared
    layout, _ = prepare(layout_from_data(p.plan.layout or {}), builtin_catalog())
    pipes = [c for c in layout.components if isinstance(c, PipeSpec)]
    assert len(p.pipes.positions) == len(pipes) and len(p.bent_pipe_faces) == 0
    verts, faces = unit_tube()
    for k in (0, len(pipes) // 2):
        R = matrix_from_quat_wxyz(p.pipes.wxyzs[k].astype(np.float64))
        world = (verts * p.pipes.scales[k]) @ R.T + p.pipes.positions[k]
        expected = np.asarray(pipe_mesh(pipes[k], 12).vertices)
        assert np.allclose(world.min(axis=0), expected.min(axis=0), atol=1e-5)
        assert np.allclose(world.max(axis=0), expected.max(axis=0), atol=1e-5)
    # Outward winding: each side face's normal points away from the axis.
    tri = verts[faces[:12]]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert (np.einsum("ij,ij->i", normal[:, :2], tri.mean(axis=1)[:, :2]) > 0).all()


def test_what_a_browser_receives_is_a_fraction_of_the_full_resolution_scene(prepared: PreparedPlan) -> None:
    size = prepared.scene_size()
    n = prepared.n_poses
    assert size["path_line_segments"] < n - 1  # the window is a third of this small plan
    assert size["circle_points"] == len(prepared.features)
    assert size["circle_line_segments"] < 24 * len(prepared.features)
    assert size["scene_nodes"] < 100

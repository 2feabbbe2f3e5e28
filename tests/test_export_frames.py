"""Output frames: poses relative to a reference component, quaternions in one hemisphere."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.errors import InputError
from planner.exports.frames import T_world_component_of, plan_layout, poses_in_frame
from planner.plan import Plan
from tests.test_export_plans import (
    T_world_probe_of,
    assert_one_hemisphere,
    assert_poses_close,
    fixture_plan,
    rotated_union_plan,
)


def test_world_frame_is_the_plan() -> None:
    plan = fixture_plan()
    poses = poses_in_frame(plan, "world")
    assert poses.frame_id == "world"
    assert_poses_close(T_world_probe_of(plan), poses.positions_m, Rotation.from_quat(poses.wxyz, scalar_first=True).as_matrix())
    assert_one_hemisphere(poses.wxyz)
    assert poses.wxyz[0, 0] >= 0


def test_component_frame_is_T_component_world_times_the_poses() -> None:
    plan = rotated_union_plan()
    poses = poses_in_frame(plan, "union")
    # Expected, built from the layout numbers directly: axis (0.6, 0.8, 0), roll 30°.
    x = np.array([0.6, 0.8, 0.0])
    z0 = np.array([0.0, 0.0, 1.0])
    y0 = np.cross(z0, x)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    R = np.stack([x, c * y0 + s * z0, -s * y0 + c * z0], axis=1)
    T_world_union = np.eye(4)
    T_world_union[:3, :3] = R
    T_world_union[:3, 3] = [0.010, -0.005, 0.060]
    np.testing.assert_allclose(T_world_component_of(plan_layout(plan), "union"), T_world_union, atol=1e-12)
    expected = np.linalg.inv(T_world_union) @ T_world_probe_of(plan)
    assert_poses_close(expected, poses.positions_m, Rotation.from_quat(poses.wxyz, scalar_first=True).as_matrix())
    assert_one_hemisphere(poses.wxyz)
    np.testing.assert_allclose(poses.T_frame_probe, expected, atol=1e-9)


def test_pipe_frame_starts_at_its_first_axis_point() -> None:
    plan = fixture_plan()
    T = T_world_component_of(plan_layout(plan), "pipe_left")
    np.testing.assert_allclose(T[:3, 3], [-0.2226, 0.0, 0.05], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)  # along +x, up is up
    poses = poses_in_frame(plan, "pipe_left")
    np.testing.assert_allclose(poses.positions_m[0], [0.0, 0.0, 0.10], atol=1e-12)


def test_unknown_frame_lists_the_components() -> None:
    with pytest.raises(InputError, match=r"frame: no component 'nope' in the plan's layout; known: world, pipe_left, union"):
        poses_in_frame(fixture_plan(), "nope")


def test_component_frame_needs_the_layout() -> None:
    plan: Plan = fixture_plan()
    plan.layout = None
    with pytest.raises(InputError, match="carries no layout"):
        poses_in_frame(plan, "union")
    assert poses_in_frame(plan, "world").positions_m.shape == (plan.n_poses, 3)

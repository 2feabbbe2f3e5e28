"""Output frames of an export: the world, or a reference component of the plan's layout.

AR registration and robot bases are set up on the part, not on the room, so an
export can give its poses relative to one component: ``p_frame = T_component_world ·
p_world``. A fitting's frame is its ``T_world_component``. A pipe has no pose of its
own in the layout; its frame is defined here: origin at the first axis point, local
+x along the first segment, local +z as close to world up as that allows (the same
rule as a fitting given by axis and roll 0,
``sniffpath.conventions.R_world_component_from_axis_roll``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from planner.errors import InputError, Problem
from planner.layout_io import layout_from_data
from planner.model import FittingSpec, Layout, PipeSpec, resolve_layout
from planner.plan import Plan
from sniffpath.conventions import (
    FloatArray,
    R_world_component_from_axis_roll,
    T_from_R_t,
    matrix_from_quat_wxyz,
    quat_multiply_wxyz,
    quat_wxyz_from_matrix,
    quats_in_one_hemisphere,
    transform_points,
)

WORLD = "world"


def plan_layout(plan: Plan) -> Layout:
    """The plan's embedded layout, resolved to SI; InputError if the plan carries none."""
    if plan.layout is None:
        raise InputError([Problem("layout", "the plan carries no layout; it is needed for component frames and meshes")])
    return resolve_layout(layout_from_data(plan.layout, "plan.layout"))


def T_world_component_of(layout: Layout, component_id: str) -> FloatArray:
    """The pose ``(4, 4)`` of a component in the world (a pipe's is defined in the module notes)."""
    try:
        comp = layout.component(component_id)
    except KeyError:
        known = ", ".join(c.id for c in layout.components)
        raise InputError(
            [Problem("frame", f"no component {component_id!r} in the plan's layout; known: world, {known}")]
        ) from None
    if isinstance(comp, FittingSpec):
        return np.asarray(comp.T_world_component, dtype=np.float64)
    assert isinstance(comp, PipeSpec)
    pts = comp.axis_world_m
    axis = pts[1] - pts[0]
    R = R_world_component_from_axis_roll(axis / np.linalg.norm(axis), 0.0)
    return T_from_R_t(R, pts[0])


def T_frame_world_for(plan: Plan, frame: str) -> FloatArray:
    """``T_frame_world`` ``(4, 4)``: identity for ``"world"``, else the inverse pose of that component."""
    if frame == WORLD:
        return np.eye(4)
    return invert_T(T_world_component_of(plan_layout(plan), frame))


def invert_T(T_a_b: ArrayLike) -> FloatArray:
    """``T_b_a`` ``(4, 4)`` of a rigid transform ``T_a_b`` (rotation transposed, not a general inverse)."""
    T = np.asarray(T_a_b, dtype=np.float64)
    R = T[:3, :3]
    return T_from_R_t(R.T, -R.T @ T[:3, 3])


@dataclass(frozen=True)
class FramedPoses:
    """The plan's poses expressed in one output frame.

    ``positions_m`` ``(N, 3)`` metres and ``wxyz`` ``(N, 4)`` unit quaternions, both
    in frame ``frame_id`` (``R_frame_probe``); consecutive quaternions in one
    hemisphere. ``T_frame_world`` ``(4, 4)`` maps world points into the frame.
    """

    frame_id: str
    T_frame_world: FloatArray
    positions_m: FloatArray
    wxyz: FloatArray

    @cached_property
    def T_frame_probe(self) -> FloatArray:
        """Every pose as a homogeneous transform, ``(N, 4, 4)``."""
        T = np.tile(np.eye(4), (len(self.positions_m), 1, 1))
        T[:, :3, :3] = matrix_from_quat_wxyz(self.wxyz)
        T[:, :3, 3] = self.positions_m
        return T


def poses_in_frame(plan: Plan, frame: str = WORLD) -> FramedPoses:
    """The plan's poses in ``frame`` ("world" or a component id of the plan's layout)."""
    T_frame_world = T_frame_world_for(plan, frame)
    return framed(plan, frame, T_frame_world)


def framed(plan: Plan, frame_id: str, T_frame_world: FloatArray) -> FramedPoses:
    """The plan's poses mapped by ``T_frame_world`` ``(4, 4)`` and labelled ``frame_id``."""
    positions = transform_points(T_frame_world, plan.positions_world_m) if plan.n_poses else np.zeros((0, 3))
    q_frame_world = quat_wxyz_from_matrix(T_frame_world[:3, :3])
    wxyz = quat_multiply_wxyz(q_frame_world, plan.wxyz) if plan.n_poses else np.zeros((0, 4))
    if plan.n_poses:
        wxyz = wxyz / np.linalg.norm(wxyz, axis=1, keepdims=True)
        if wxyz[0, 0] < 0:  # start with w >= 0, then follow the list without sign jumps
            wxyz = -wxyz
        wxyz = quats_in_one_hemisphere(wxyz)
    return FramedPoses(frame_id, T_frame_world, positions, wxyz)

"""URScript export for Universal Robots: one ``movel`` per pose, dwells as ``sleep``.

Program shape::

    def sniffpath_plan():
      set_tcp(p[x, y, z, rx, ry, rz])        # only when a tool offset is given
      # segment 1: straight, pipe_left, v_max 0.02 m/s
      movel(p[x, y, z, rx, ry, rz], a=0.5, v=0.02)
      ...
      sleep(3.0)                              # after the move to a dwell pose
    end

- Poses are TCP targets in the robot **base** frame: ``T_base_probe =
  T_frame_base⁻¹ · T_frame_probe``, where ``T_frame_base`` is the base's pose in the
  export's output frame (world or the reference component; default identity).
- Metres and axis-angle rotation vectors in radians (UR's ``p[...]``; Polyscope
  *displays* millimetres, the script does not).
- The TCP is the probe tip and its +z the probe's pointing direction, which is UR's
  tool-z convention. ``set_tcp`` receives the tool offset (``T_flange_tcp``).
- ``v`` is the plan's speed of the move arriving at the pose, in m/s. A dwell pose
  (speed 0) still gets its zero-length ``movel`` (URScript needs ``v > 0``; the
  previous move's speed is used) followed by ``sleep(hold seconds)``.
- ``r`` (blend radius) is written only if ``blend_radius_m > 0``; it is clipped to
  0.45 of the shorter neighbouring move so blends never overlap, and is 0 at dwells
  and at the last pose. Without blending the robot stops at every pose, which only
  ever makes the pass slower than planned (conservative for detection).
- Numbers are fixed-point with 9 decimals (URScript has no exponent notation).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from planner.errors import InputError, Problem
from planner.exports.frames import FramedPoses, invert_T
from planner.plan import Plan
from sniffpath.conventions import (
    FloatArray,
    T_from_R_t,
    matrix_from_quat_wxyz,
    quat_wxyz_from_matrix,
    quat_wxyz_from_rotvec,
    rotvec_from_quat_wxyz,
)

DEFAULT_ACCELERATION_M_S2 = 0.5
PROGRAM_NAME = "sniffpath_plan"


def T_from_pose_input(value: ArrayLike | None, name: str) -> FloatArray:
    """A rigid transform ``(4, 4)`` from a ``(4, 4)`` matrix or a UR pose ``(6,)`` ``[x, y, z, rx, ry, rz]`` (m, rad).

    None gives the identity. InputError says what was received.
    """
    if value is None:
        return np.eye(4)
    a = np.asarray(value, dtype=np.float64)
    if a.shape == (6,) and np.all(np.isfinite(a)):
        return T_from_R_t(matrix_from_quat_wxyz(quat_wxyz_from_rotvec(a[3:])), a[:3])
    if a.shape == (4, 4) and np.all(np.isfinite(a)):
        R = a[:3, :3]
        if np.abs(R @ R.T - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0 or np.abs(a[3] - [0, 0, 0, 1]).max() > 0:
            raise InputError([Problem(name, "a (4, 4) transform must be rigid: orthonormal rotation, last row 0 0 0 1")])
        return a
    raise InputError([Problem(name, f"expected [x, y, z, rx, ry, rz] (m, rad) or a (4, 4) transform, got shape {a.shape}")])


def ur_pose_from_T(T: FloatArray) -> FloatArray:
    """``[x, y, z, rx, ry, rz]`` ``(6,)`` of a transform ``(4, 4)``: metres and rotation vector (rad)."""
    return np.concatenate([T[:3, 3], rotvec_from_quat_wxyz(quat_wxyz_from_matrix(T[:3, :3]))])


def _num(x: float) -> str:
    text = f"{x:.9f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if text == "-0.0" else text


def _pose_literal(pose: FloatArray) -> str:
    return "p[" + ", ".join(_num(float(c)) for c in pose) + "]"


def plan_urscript(
    plan: Plan,
    poses: FramedPoses,
    *,
    T_frame_base: FloatArray | None = None,
    T_flange_tcp: FloatArray | None = None,
    acceleration_m_s2: float = DEFAULT_ACCELERATION_M_S2,
    blend_radius_m: float = 0.0,
) -> bytes:
    """The URScript program (UTF-8 bytes) that drives the TCP through the plan's poses."""
    if not (np.isfinite(acceleration_m_s2) and acceleration_m_s2 > 0):
        raise InputError([Problem("acceleration_m_s2", f"must be > 0, got {acceleration_m_s2!r}")])
    if not (np.isfinite(blend_radius_m) and blend_radius_m >= 0):
        raise InputError([Problem("blend_radius_m", f"must be >= 0, got {blend_radius_m!r}")])
    T_base_frame = invert_T(np.eye(4) if T_frame_base is None else T_frame_base)
    T_base_probe = T_base_frame[None, :, :] @ poses.T_frame_probe
    n = plan.n_poses
    steps = np.linalg.norm(np.diff(T_base_probe[:, :3, 3], axis=0), axis=1) if n > 1 else np.zeros(0)
    kinds = {s.index: s for s in plan.segments}

    lines = [
        f"# SniffPath plan '{plan.layout_name}': {n} poses, sensor {plan.sensor}",
        f"# Targets: TCP (probe tip, +z = pointing direction) in the robot base frame; plan frame '{poses.frame_id}'.",
        "# Units: metres, rotation vectors in radians, v in m/s, a in m/s^2, sleep in seconds.",
        f"def {PROGRAM_NAME}():",
    ]
    if T_flange_tcp is not None:
        lines.append(f"  set_tcp({_pose_literal(ur_pose_from_T(T_flange_tcp))})")
    a_text = _num(acceleration_m_s2)
    last_v = next((float(v) for v in plan.v_m_s if v > 0), 0.01)
    current_seg: int | None = None
    for i in range(n):
        seg = int(plan.segment_of_pose[i])
        if seg != current_seg:
            s = kinds.get(seg)
            if s is not None:
                where = s.component_id or "between components"
                lines.append(f"  # segment {seg}: {s.kind}, {where}, v_max {_num(s.v_max_m_s)} m/s")
            current_seg = seg
        v = float(plan.v_m_s[i])
        dwell = v <= 0.0 and i > 0
        v_move = last_v if v <= 0.0 else v
        last_v = v_move
        move = f"  movel({_pose_literal(ur_pose_from_T(T_base_probe[i]))}, a={a_text}, v={_num(v_move)}"
        if blend_radius_m > 0 and 0 < i < n - 1 and not dwell and plan.v_m_s[i + 1] > 0:
            r = min(blend_radius_m, 0.45 * float(min(steps[i - 1], steps[i])))
            move += f", r={_num(r)}"
        lines.append(move + ")")
        if dwell:
            lines.append(f"  sleep({_num(float(plan.t_s[i] - plan.t_s[i - 1]))})")
    lines.append("end")
    return ("\n".join(lines) + "\n").encode("utf-8")

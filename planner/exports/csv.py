"""CSV export: one row per pose, every column named with its unit and order.

Columns (``units="m"``; with ``"mm"`` the lengths and the speed say ``mm``):

``index, time_s, x_m, y_m, z_m, qx, qy, qz, qw, speed_m_s, segment, kind,
component_id, feature_id``

- ``x, y, z``: probe tip position in the output frame.
- ``qx, qy, qz, qw``: unit quaternion of ``R_frame_probe`` (scalar last, spelled out
  because SniffPath keeps scalar-first inside); consecutive rows in one hemisphere.
  The probe frame's +z is the direction the probe points.
- ``time_s``: when the probe arrives at the pose, from the start of the plan.
- ``speed``: speed of the move that arrives at this pose (0 on a dwell, whose hold
  time is the step in ``time_s``).
- ``segment``/``kind``: the plan segment's index and kind (straight, plunging, loop,
  transit, dwell); ``component_id``/``feature_id`` empty where none applies.

Plain RFC 4180 CSV (comma, ``\\r\\n`` line ends as the standard says, header first,
no comment lines) so spreadsheets and pandas read it as is.
"""

from __future__ import annotations

import csv
import io

from planner.exports.frames import FramedPoses
from planner.plan import Plan
from sniffpath.conventions import length_from_m, quat_xyzw_from_wxyz

DIGITS = 9
"""Decimals written: 1 nm in metres, well inside ``TOL.pose_position_m``."""


def csv_columns(units: str) -> list[str]:
    """The header row for ``units`` ("m" or "mm")."""
    return [
        "index",
        "time_s",
        f"x_{units}",
        f"y_{units}",
        f"z_{units}",
        "qx",
        "qy",
        "qz",
        "qw",
        f"speed_{units}_s",
        "segment",
        "kind",
        "component_id",
        "feature_id",
    ]


def _num(x: float, digits: int = DIGITS) -> str:
    text = f"{x:.{digits}f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if text == "-0.0" else text


def plan_csv(plan: Plan, poses: FramedPoses, units: str = "m") -> bytes:
    """The CSV text (UTF-8 bytes) of ``poses`` with the plan's times, speeds and labels."""
    pos = length_from_m(poses.positions_m, units)
    speed = length_from_m(plan.v_m_s, units)
    q = quat_xyzw_from_wxyz(poses.wxyz)
    kinds = {s.index: s.kind for s in plan.segments}
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\r\n")
    writer.writerow(csv_columns(units))
    for i in range(plan.n_poses):
        seg = int(plan.segment_of_pose[i])
        writer.writerow(
            [
                i,
                _num(float(plan.t_s[i]), 6),
                *(_num(float(c)) for c in pos[i]),
                *(_num(float(c)) for c in q[i]),
                _num(float(speed[i])),
                seg,
                kinds.get(seg, ""),
                plan.component_of_pose[i] or "",
                plan.feature_of_pose[i] or "",
            ]
        )
    return buf.getvalue().encode("utf-8")

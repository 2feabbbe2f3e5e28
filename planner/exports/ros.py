"""ROS 2 exports: ``geometry_msgs/msg/PoseArray`` and ``nav_msgs/msg/Path`` as YAML, plus a speed sidecar.

The message YAML has the shape ``ros2 topic echo`` prints (and ``ros2 topic pub``
accepts): ``header`` with ``stamp {sec, nanosec}`` and ``frame_id``, then ``poses``
with ``position {x, y, z}`` (metres) and ``orientation {x, y, z, w}`` (scalar last,
REP 103). For a Path each pose is a ``PoseStamped`` with its own header, whose stamp
is the time from the start of the plan at which the probe arrives there (add the
start time of the run). The message header's stamp is zero.

Neither message carries speed, so it goes into a **separate sidecar file**
(``*.speeds.yaml``, format ``sniffpath.pose_speeds/1``) with parallel lists, one
entry per pose of the message in the same order: ``speed_m_s`` (speed of the move
arriving at the pose; 0 on a dwell), ``time_from_start_s``, ``segment``, ``kind``,
``component_id``, ``feature_id``; and the plan's segments with their admissible
speed ``v_max_m_s``.
"""

from __future__ import annotations

import math
from typing import Any

import yaml

from planner.exports.frames import FramedPoses
from planner.plan import Plan
from sniffpath.conventions import quat_xyzw_from_wxyz

SIDECAR_FORMAT = "sniffpath.pose_speeds/1"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
PATH = "nav_msgs/msg/Path"


def stamp_from_s(t_s: float) -> dict[str, int]:
    """A ``builtin_interfaces/Time`` dict from seconds (>= 0), nanoseconds rounded."""
    sec = math.floor(t_s)
    nanosec = round((t_s - sec) * 1e9)
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return {"sec": int(sec), "nanosec": int(nanosec)}


def _pose_dicts(poses: FramedPoses) -> list[dict[str, Any]]:
    q = quat_xyzw_from_wxyz(poses.wxyz)
    return [
        {
            "position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
            "orientation": {"x": float(o[0]), "y": float(o[1]), "z": float(o[2]), "w": float(o[3])},
        }
        for p, o in zip(poses.positions_m, q, strict=True)
    ]


def pose_array_msg(poses: FramedPoses) -> dict[str, Any]:
    """A ``geometry_msgs/msg/PoseArray`` as nested dicts (metres, xyzw)."""
    return {"header": {"stamp": stamp_from_s(0.0), "frame_id": poses.frame_id}, "poses": _pose_dicts(poses)}


def path_msg(plan: Plan, poses: FramedPoses) -> dict[str, Any]:
    """A ``nav_msgs/msg/Path`` as nested dicts; each PoseStamped stamped with its time from start."""
    return {
        "header": {"stamp": stamp_from_s(0.0), "frame_id": poses.frame_id},
        "poses": [
            {"header": {"stamp": stamp_from_s(float(t)), "frame_id": poses.frame_id}, "pose": pose}
            for t, pose in zip(plan.t_s, _pose_dicts(poses), strict=True)
        ],
    }


def speed_sidecar(plan: Plan, poses: FramedPoses, msg_type: str) -> dict[str, Any]:
    """The per-pose speed sidecar (``sniffpath.pose_speeds/1``) that goes with a message."""
    kinds = {s.index: s.kind for s in plan.segments}
    return {
        "format": SIDECAR_FORMAT,
        "message_type": msg_type,
        "frame_id": poses.frame_id,
        "poses": plan.n_poses,
        "speed_m_s": [float(v) for v in plan.v_m_s],
        "time_from_start_s": [float(t) for t in plan.t_s],
        "segment": [int(s) for s in plan.segment_of_pose],
        "kind": [kinds.get(int(s), "") for s in plan.segment_of_pose],
        "component_id": list(plan.component_of_pose),
        "feature_id": list(plan.feature_of_pose),
        "segments": [
            {
                "index": s.index,
                "kind": s.kind,
                "v_max_m_s": float(s.v_max_m_s),
                "pose_start": s.pose_start,
                "pose_stop": s.pose_stop,
                "component_id": s.component_id,
                "feature_id": s.feature_id,
            }
            for s in plan.segments
        ],
    }


def dump_yaml(data: dict[str, Any]) -> bytes:
    """Block-style YAML in the key order given (as ``ros2 topic echo``), UTF-8."""
    text: str = yaml.safe_dump(data, sort_keys=False, default_flow_style=False, allow_unicode=True, width=1000)
    return text.encode("utf-8")


def dump_sidecar(data: dict[str, Any]) -> bytes:
    """The sidecar with its per-pose lists on one line each (flow style inside, block outside)."""
    head = {k: v for k, v in data.items() if not isinstance(v, list)}
    out = dump_yaml(head).decode()
    for key, value in data.items():
        if isinstance(value, list):
            out += yaml.safe_dump({key: value}, sort_keys=False, default_flow_style=None, width=1_000_000)
    return out.encode("utf-8")

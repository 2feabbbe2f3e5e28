"""The plan: one continuous trajectory of probe poses, its segments and its order.

The in-memory :class:`Plan` holds poses as arrays (SI, world frame, quaternions
wxyz); :func:`plan_to_dict` / :func:`plan_from_dict` convert it to and from the
native file format ``sniffpath.plan/1``.

Timing convention: ``t_s[i]`` is when the probe arrives at pose ``i``;
``v_m_s[i]`` is the speed of the move that arrives at pose ``i`` (the first
pose's is its segment's speed). A dwell is a pose repeated at the same place with
``v_m_s = 0``; its time step is the hold time.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import orjson

from planner.errors import InputError, Problem
from sniffpath.conventions import FloatArray, quats_in_one_hemisphere

PLAN_FORMAT = "sniffpath.plan/1"

Topology = Literal["horizontal_pipe", "vertical_pipe", "horizontal_fitting", "vertical_fitting", "transition"]
SegmentKind = Literal["straight", "plunging", "loop", "transit", "dwell"]
TOPOLOGIES: tuple[str, ...] = ("horizontal_pipe", "vertical_pipe", "horizontal_fitting", "vertical_fitting", "transition")
SEGMENT_KINDS: tuple[str, ...] = ("straight", "plunging", "loop", "transit", "dwell")


def pose_steps(positions_m: FloatArray, v_m_s: FloatArray, hold_s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Move lengths ``(N,)`` and durations ``(N,)`` into each pose under the plan's timing convention.

    ``v_m_s`` ``(N,)`` is the speed arriving at a pose; where it is 0 (a dwell) the
    duration is ``hold_s`` ``(N,)``. The first pose has no move. Arrival times are the
    cumulative sum of the durations.
    """
    step = np.r_[0.0, np.linalg.norm(np.diff(positions_m, axis=0), axis=1)] if len(positions_m) else np.zeros(0)
    moving = v_m_s > 0
    return step, np.where(moving, step / np.where(moving, v_m_s, 1.0), hold_s)


@dataclass(frozen=True)
class Segment:
    """A run of consecutive poses with one kind and one admissible speed.

    Poses ``pose_start`` .. ``pose_stop - 1`` belong to it. ``topology`` is None for
    transit moves between components.
    """

    index: int
    component_id: str | None
    feature_id: str | None
    topology: str | None
    kind: str
    v_max_m_s: float
    length_m: float
    duration_s: float
    pose_start: int
    pose_stop: int


@dataclass(frozen=True)
class OrderStep:
    component_id: str
    entry_world_m: FloatArray
    exit_world_m: FloatArray


@dataclass
class Plan:
    """A planned inspection trajectory.

    Arrays: ``positions_world_m`` (N, 3), ``wxyz`` (N, 4), ``v_m_s`` (N,), ``t_s`` (N,),
    ``segment_of_pose`` (N,) int. ``component_of_pose`` and ``feature_of_pose`` are
    lists of N ids (None where none applies). ``layout`` is the layout in file form,
    kept so that a plan file alone can be verified, viewed and exported.
    """

    layout_name: str
    sensor: str
    min_rate_mln_min: float
    strategy: str
    order: list[OrderStep]
    segments: list[Segment]
    positions_world_m: FloatArray
    wxyz: FloatArray
    v_m_s: FloatArray
    t_s: FloatArray
    segment_of_pose: np.ndarray
    component_of_pose: list[str | None]
    feature_of_pose: list[str | None]
    warnings: list[str] = field(default_factory=list)
    layout: dict[str, Any] | None = None

    @property
    def n_poses(self) -> int:
        return int(self.positions_world_m.shape[0])

    def totals(self) -> dict[str, float]:
        inspection = sum(s.length_m for s in self.segments if s.kind not in ("transit",))
        transit = sum(s.length_m for s in self.segments if s.kind == "transit")
        duration = float(self.t_s[-1]) if self.n_poses else 0.0
        return {
            "inspection_length_m": float(inspection),
            "transit_length_m": float(transit),
            "duration_s": duration,
            "poses": float(self.n_poses),
        }


def _rounded(a: FloatArray) -> list[Any]:
    """``a`` rounded to 9 decimals (nanometres, nanoseconds) as nested Python lists."""
    return list(np.round(np.asarray(a, dtype=np.float64), 9).tolist())


def _pose_numbers(plan: Plan) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The numbers the plan file gives each pose, rounded to 9 decimals: positions ``(N, 3)``, wxyz ``(N, 4)`` in
    one hemisphere, speeds ``(N,)`` and times ``(N,)``."""
    q = quats_in_one_hemisphere(plan.wxyz) if plan.n_poses else plan.wxyz
    columns = (plan.positions_world_m.reshape(-1, 3), q.reshape(-1, 4), plan.v_m_s, plan.t_s)
    p, w, v, t = (np.asarray(np.round(a, 9), dtype=np.float64) for a in columns)
    return p, w, v, t


def _pose_columns(plan: Plan) -> tuple[list[Any], ...]:
    """Per-pose columns as Python lists: positions, wxyz, speeds, times, segments, component and feature ids."""
    return (
        *(a.tolist() for a in _pose_numbers(plan)),
        np.asarray(plan.segment_of_pose, dtype=np.int64).tolist(),
        list(plan.component_of_pose),
        list(plan.feature_of_pose),
    )


def plan_to_dict(plan: Plan, with_poses: bool = True) -> dict[str, Any]:
    """The native ``sniffpath.plan/1`` form (metres, wxyz); ``with_poses=False`` leaves ``poses`` empty."""
    poses = (
        [
            {"position": p, "wxyz": w, "v_m_s": v, "t_s": t, "segment": k, "component_id": c, "feature_id": f}
            for p, w, v, t, k, c, f in zip(*_pose_columns(plan), strict=True)
        ]
        if with_poses
        else []
    )
    return {
        "format": PLAN_FORMAT,
        "units": "m",
        "quaternion_order": "wxyz",
        "layout_name": plan.layout_name,
        "sensor": plan.sensor,
        "min_rate_mln_min": plan.min_rate_mln_min,
        "strategy": plan.strategy,
        "order": [
            {"component_id": o.component_id, "entry": entry, "exit": exit_}
            for o, entry, exit_ in zip(
                plan.order,
                _rounded(np.array([o.entry_world_m for o in plan.order]).reshape(-1, 3)),
                _rounded(np.array([o.exit_world_m for o in plan.order]).reshape(-1, 3)),
                strict=True,
            )
        ],
        "segments": [
            {
                "index": s.index,
                "component_id": s.component_id,
                "feature_id": s.feature_id,
                "topology": s.topology,
                "kind": s.kind,
                "v_max_m_s": s.v_max_m_s,
                "length_m": round(s.length_m, 9),
                "duration_s": round(s.duration_s, 9),
                "pose_start": s.pose_start,
                "pose_stop": s.pose_stop,
            }
            for s in plan.segments
        ],
        "poses": poses,
        "totals": plan.totals(),
        "warnings": list(plan.warnings),
        "layout": plan.layout,
    }


_POSE_LINE = '{"position": [%s], "wxyz": [%s], "v_m_s": %s, "t_s": %s, "segment": %d, "component_id": %s, "feature_id": %s}'


def _number_rows(a: FloatArray) -> list[str]:
    """Each row of ``a`` ``(N, k)`` or element of ``a`` ``(N,)`` as JSON number text (``"x, y, z"``; no brackets).

    orjson writes the numbers (shortest round-trip form, as ``repr``) straight from
    the array in native code; the one string is then cut into rows. Finite values only
    (orjson writes nan and inf as null).
    """
    a = np.ascontiguousarray(a, dtype=np.float64)
    if len(a) == 0:
        return []
    text = orjson.dumps(a, option=orjson.OPT_SERIALIZE_NUMPY).decode("ascii")
    if a.ndim == 1:
        return text[1:-1].split(",")
    return text[2:-2].replace(",", ", ").split("], [")


def plan_to_json(plan: Plan) -> str:
    """``plan_to_dict(plan)`` as JSON text: one line per pose, segment and order step.

    The same JSON values and key order as ``json.dumps(plan_to_dict(plan))`` (numbers
    may be spelt differently, ``1e-5`` for ``1e-05``), written far faster than the
    indented dump (565,000 poses: 1.6 s; the indented dump took 15.6 s for 400,000):
    pose numbers are formatted from the arrays by :func:`_number_rows`, not one
    Python float at a time, and ids are escaped once each.
    """
    encode = json.JSONEncoder(ensure_ascii=False).encode
    doc = plan_to_dict(plan, with_poses=False)
    columns = (plan.positions_world_m, plan.wxyz, plan.v_m_s, plan.t_s)
    if all(np.isfinite(a).all() for a in columns):
        numbers = [_number_rows(a) for a in _pose_numbers(plan)]
        escaped = {x: encode(x) for x in {*plan.component_of_pose, *plan.feature_of_pose}}
        ids = [list(map(escaped.__getitem__, plan.component_of_pose)), list(map(escaped.__getitem__, plan.feature_of_pose))]
        segment = np.asarray(plan.segment_of_pose, dtype=np.int64).tolist()
        pose_lines = [_POSE_LINE % row for row in zip(*numbers, segment, *ids, strict=True)]
    else:  # the encoder's spelling of inf and nan is kept for those
        pose_lines = [encode(pose) for pose in plan_to_dict(plan)["poses"]]
    # orjson writes inf and nan as null: the standard encoder takes a plan that has them.
    compact = _compact if _finite_segments_and_order(plan) else encode
    parts = []
    for key, value in doc.items():
        lines = (
            pose_lines if key == "poses" else [compact(x) for x in value] if key in ("order", "segments", "warnings") else None
        )
        if lines:
            body = ",\n  ".join(lines)
            parts.append(f" {encode(key)}: [\n  {body}\n ]")
        else:
            parts.append(f" {encode(key)}: {encode(value)}")
    return "{\n" + ",\n".join(parts) + "\n}\n"


def _compact(value: Any) -> str:
    return orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY).decode("utf-8")


def _finite_segments_and_order(plan: Plan) -> bool:
    numbers = [x for s in plan.segments for x in (s.v_max_m_s, s.length_m, s.duration_s)]
    ends = [o.entry_world_m for o in plan.order] + [o.exit_world_m for o in plan.order]
    return bool(np.isfinite(np.asarray(numbers, dtype=np.float64)).all() and all(np.isfinite(e).all() for e in ends))


def plan_from_dict(data: Any, source: str | None = None) -> Plan:
    """Read a ``sniffpath.plan/1`` dict back; InputError names the first broken field."""
    if not isinstance(data, dict):
        raise InputError([Problem("", "a plan must be an object at the top level")], source)
    if data.get("format") != PLAN_FORMAT:
        raise InputError([Problem("format", f"unsupported format {data.get('format')!r}; expected '{PLAN_FORMAT}'")], source)
    try:
        poses = data["poses"]
        n = len(poses)
        positions = np.array([p["position"] for p in poses], dtype=np.float64).reshape(n, 3)
        wxyz = np.array([p["wxyz"] for p in poses], dtype=np.float64).reshape(n, 4)
        segments = [
            Segment(
                index=int(s["index"]),
                component_id=s["component_id"],
                feature_id=s["feature_id"],
                topology=s["topology"],
                kind=s["kind"],
                v_max_m_s=float(s["v_max_m_s"]),
                length_m=float(s["length_m"]),
                duration_s=float(s["duration_s"]),
                pose_start=int(s["pose_start"]),
                pose_stop=int(s["pose_stop"]),
            )
            for s in data["segments"]
        ]
        order = [
            OrderStep(o["component_id"], np.asarray(o["entry"], dtype=np.float64), np.asarray(o["exit"], dtype=np.float64))
            for o in data["order"]
        ]
        return Plan(
            layout_name=str(data.get("layout_name", "")),
            sensor=str(data["sensor"]),
            min_rate_mln_min=float(data.get("min_rate_mln_min", 20.0)),
            strategy=str(data.get("strategy", "")),
            order=order,
            segments=segments,
            positions_world_m=positions,
            wxyz=wxyz,
            v_m_s=np.array([p["v_m_s"] for p in poses], dtype=np.float64),
            t_s=np.array([p["t_s"] for p in poses], dtype=np.float64),
            segment_of_pose=np.array([p["segment"] for p in poses], dtype=np.int64),
            component_of_pose=[p.get("component_id") for p in poses],
            feature_of_pose=[p.get("feature_id") for p in poses],
            warnings=list(data.get("warnings", [])),
            layout=data.get("layout"),
        )
    except KeyError as exc:
        raise InputError([Problem(str(exc.args[0]), "field required")], source) from None
    except (TypeError, ValueError) as exc:
        raise InputError([Problem("", f"malformed plan: {exc}")], source) from None

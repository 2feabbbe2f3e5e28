"""A real plan of the pipe-bend demonstrator, exported in every format and checked by real consumers."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.typesys import Stores, get_typestore

from planner.catalog_file import builtin_catalog
from planner.examples import paper_bend
from planner.exports import FORMATS, export_plan
from planner.layout_io import layout_from_data
from planner.pipeline import PlanOptions, plan_layout
from planner.plan import Plan
from tests.test_export_gltf import _validate, read_glb
from tests.test_export_ros import _roundtrip, build_msg
from tests.test_export_urscript import parse_urscript


@pytest.fixture(scope="module")
def plan() -> Plan:
    return plan_layout(layout_from_data(paper_bend()), builtin_catalog(), PlanOptions())


def test_every_format_exports(plan: Plan) -> None:
    for fmt in FORMATS:
        result = export_plan(plan, fmt, catalog=builtin_catalog() if fmt == "glb" else None)
        assert result.data, fmt


def test_csv_has_one_row_per_pose_with_the_plan_speeds(plan: Plan) -> None:
    rows = list(csv.DictReader(io.StringIO(export_plan(plan, "csv").data.decode())))
    assert len(rows) == plan.n_poses
    np.testing.assert_allclose([float(r["speed_m_s"]) for r in rows], plan.v_m_s, atol=1e-9)
    np.testing.assert_allclose([[float(r[k]) for k in ("x_m", "y_m", "z_m")] for r in rows], plan.positions_world_m, atol=1e-9)
    assert {r["kind"] for r in rows} >= {"straight", "plunging", "loop", "transit"}


def test_ros_messages_are_real_messages(plan: Plan) -> None:
    ts = get_typestore(Stores.ROS2_HUMBLE)
    for fmt, typename in (("ros-posearray", "geometry_msgs/msg/PoseArray"), ("ros-path", "nav_msgs/msg/Path")):
        result = export_plan(plan, fmt)
        msg = _roundtrip(ts, build_msg(ts, typename, yaml.safe_load(result.data)), typename)
        assert len(msg.poses) == plan.n_poses
        assert result.sidecar is not None
        speeds = yaml.safe_load(result.sidecar)["speed_m_s"]
        np.testing.assert_allclose(speeds, plan.v_m_s, atol=1e-9)


def test_urscript_has_a_move_per_pose_at_the_plan_speeds(plan: Plan) -> None:
    program = parse_urscript(export_plan(plan, "urscript").data.decode())
    assert len(program.moves) == plan.n_poses
    moving = plan.v_m_s > 0
    np.testing.assert_allclose(np.array([m["v"] for m in program.moves])[moving], plan.v_m_s[moving], atol=1e-9)
    assert len(program.sleeps) == int((~moving).sum())


def test_glb_of_the_real_plan_passes_the_khronos_validator(plan: Plan, tmp_path: Path) -> None:
    data = export_plan(plan, "glb", catalog=builtin_catalog()).data
    doc, _ = read_glb(data)
    assert {n.get("name") for n in doc["nodes"]} >= {"pipe_in", "union_low", "pipe_bend", "union_high", "pipe_out", "trajectory"}
    p = tmp_path / "bend.glb"
    p.write_bytes(data)
    (report,) = _validate([p])
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0, report["issues"]["messages"]

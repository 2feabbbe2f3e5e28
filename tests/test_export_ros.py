"""ROS 2 YAML exports: built into real ROS message objects with rosbags and serialised to CDR."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import yaml
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore
from scipy.spatial.transform import Rotation

from planner.exports import export_plan
from planner.exports.frames import poses_in_frame
from tests.test_export_plans import T_world_probe_of, assert_one_hemisphere, assert_poses_close, fixture_plan, rotated_union_plan


@pytest.fixture(scope="module")
def typestore() -> Typestore:
    return get_typestore(Stores.ROS2_HUMBLE)


def build_msg(ts: Typestore, typename: str, data: Any) -> Any:
    """A rosbags message object from ``ros2 topic echo``-shaped data; the keys must be exactly the message's fields."""
    _consts, fields = ts.fielddefs[typename]
    names = [name for name, _ in fields]
    assert isinstance(data, dict), f"{typename}: expected a mapping, got {type(data).__name__}"
    assert list(data) == names, f"{typename}: fields {list(data)}, message has {names}"
    values = {}
    for name, (nodetype, desc) in fields:
        value = data[name]
        if nodetype.name == "NAME":
            values[name] = build_msg(ts, desc, value)
        elif nodetype.name == "SEQUENCE":
            (inner_type, inner_desc), _bound = desc
            assert inner_type.name == "NAME"
            values[name] = [build_msg(ts, inner_desc, v) for v in value]
        else:
            base, _ = desc
            want = {"float64": float, "int32": int, "uint32": int, "string": str}[base]
            assert type(value) is want, f"{typename}.{name}: {base} field holds {value!r}"
            values[name] = value
    return ts.types[typename](**values)


def _roundtrip(ts: Typestore, msg: Any, typename: str) -> Any:
    raw = ts.serialize_cdr(msg, typename)
    assert len(raw) > 0
    return ts.deserialize_cdr(raw, typename)


def _xyzw(pose: Any) -> list[float]:
    o = pose.orientation
    return [o.x, o.y, o.z, o.w]


def test_pose_array_is_a_real_geometry_msgs_pose_array(typestore: Typestore) -> None:
    plan = fixture_plan()
    result = export_plan(plan, "ros-posearray")
    assert result.media_type == "application/yaml" and result.filename_suffix == ".posearray.yaml"
    data = yaml.safe_load(result.data)
    msg = _roundtrip(typestore, build_msg(typestore, "geometry_msgs/msg/PoseArray", data), "geometry_msgs/msg/PoseArray")
    assert msg.header.frame_id == "world"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    pos = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
    q = np.array([_xyzw(p) for p in msg.poses])
    assert_poses_close(T_world_probe_of(plan), pos, Rotation.from_quat(q).as_matrix())
    assert_one_hemisphere(q)


def test_path_is_a_real_nav_msgs_path_with_stamped_times(typestore: Typestore) -> None:
    plan = rotated_union_plan()
    result = export_plan(plan, "ros-path", frame="union")
    data = yaml.safe_load(result.data)
    msg = _roundtrip(typestore, build_msg(typestore, "nav_msgs/msg/Path", data), "nav_msgs/msg/Path")
    assert msg.header.frame_id == "union"
    assert all(p.header.frame_id == "union" for p in msg.poses)
    stamps = np.array([p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec for p in msg.poses])
    np.testing.assert_allclose(stamps, plan.t_s, atol=1e-9)
    expected = poses_in_frame(plan, "union").T_frame_probe
    pos = np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses])
    q = np.array([_xyzw(p.pose) for p in msg.poses])
    assert_poses_close(expected, pos, Rotation.from_quat(q).as_matrix())
    assert_one_hemisphere(q)


@pytest.mark.parametrize("fmt", ["ros-posearray", "ros-path"])
def test_speed_sidecar_has_one_entry_per_pose(fmt: str) -> None:
    plan = fixture_plan()
    result = export_plan(plan, fmt)
    assert result.sidecar is not None and result.sidecar_suffix == ".speeds.yaml"
    side = yaml.safe_load(result.sidecar)
    assert side["format"] == "sniffpath.pose_speeds/1"
    assert side["message_type"] == ("geometry_msgs/msg/PoseArray" if fmt == "ros-posearray" else "nav_msgs/msg/Path")
    assert side["poses"] == plan.n_poses
    np.testing.assert_allclose(side["speed_m_s"], plan.v_m_s, atol=0)
    np.testing.assert_allclose(side["time_from_start_s"], plan.t_s, atol=0)
    assert side["segment"] == plan.segment_of_pose.tolist()
    assert side["kind"] == [plan.segments[s].kind for s in plan.segment_of_pose]
    assert side["component_id"] == plan.component_of_pose
    assert [s["v_max_m_s"] for s in side["segments"]] == [s.v_max_m_s for s in plan.segments]


def test_yaml_has_the_ros2_topic_echo_shape() -> None:
    text = export_plan(fixture_plan(), "ros-posearray").data.decode()
    assert text.startswith("header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: world\nposes:\n- position:\n    x: ")
    assert "  orientation:\n    x: " in text

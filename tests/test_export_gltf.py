"""glTF export: parsed back, loaded by trimesh, and passed through the Khronos glTF validator."""

from __future__ import annotations

import json
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from planner.catalog_file import builtin_catalog
from planner.exports import export_plan
from planner.exports.frames import plan_layout, poses_in_frame
from planner.meshes import layout_meshes
from tests.conftest import ROOT
from tests.test_export_plans import assert_one_hemisphere, assert_poses_close, fixture_plan, rotated_union_plan

VALIDATOR = ROOT / "tools" / "gltf-validator"
# From +Z up to glTF +Y up: (x, y, z) -> (x, z, -y), written out rather than imported.
R_GLTF_ZUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def read_glb(data: bytes) -> tuple[dict[str, Any], bytes]:
    """The JSON document and binary chunk of a GLB, checking the container layout."""
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert magic == 0x46546C67 and version == 2 and length == len(data)
    json_len, json_type = struct.unpack_from("<II", data, 12)
    assert json_type == 0x4E4F534A and json_len % 4 == 0
    doc = json.loads(data[20 : 20 + json_len])
    offset = 20 + json_len
    blob = b""
    if offset < len(data):
        bin_len, bin_type = struct.unpack_from("<II", data, offset)
        assert bin_type == 0x004E4942 and bin_len % 4 == 0
        blob = data[offset + 8 : offset + 8 + bin_len]
    return doc, blob


def _pose_nodes(doc: dict[str, Any]) -> list[dict[str, Any]]:
    parent = next(n for n in doc["nodes"] if n.get("name") == "poses")
    return [doc["nodes"][i] for i in parent.get("children", [])]


@pytest.mark.parametrize("frame", ["world", "union"])
def test_pose_nodes_are_the_plan_in_y_up(frame: str) -> None:
    plan = rotated_union_plan()
    result = export_plan(plan, "glb", frame=frame)
    assert result.media_type == "model/gltf-binary" and result.filename_suffix == ".glb"
    doc, _ = read_glb(result.data)
    assert doc["asset"]["version"] == "2.0"
    nodes = _pose_nodes(doc)
    assert len(nodes) == plan.n_poses
    expected = poses_in_frame(plan, frame).T_frame_probe
    T_gltf = np.eye(4)
    T_gltf[:3, :3] = R_GLTF_ZUP
    expected_gltf = T_gltf @ expected
    pos = np.array([n["translation"] for n in nodes])
    q_xyzw = np.array([n["rotation"] for n in nodes])
    assert_poses_close(expected_gltf, pos, Rotation.from_quat(q_xyzw).as_matrix())
    assert_one_hemisphere(q_xyzw)
    # World up is glTF +Y; the probe points along each node's local +Z.
    top = nodes[2]  # first pose of the straight pass, pointing straight down
    if frame == "world":
        assert Rotation.from_quat(top["rotation"]).apply([0, 0, 1]) == pytest.approx([0, -1, 0], abs=1e-9)
    kinds = [plan.segments[s].kind for s in plan.segment_of_pose]
    assert [n["extras"]["kind"] for n in nodes] == kinds
    assert [n["extras"]["segment"] for n in nodes] == plan.segment_of_pose.tolist()
    np.testing.assert_allclose([n["extras"]["speed_m_s"] for n in nodes], plan.v_m_s, atol=0)


def test_meshes_and_trajectory_load_in_trimesh() -> None:
    plan = fixture_plan()
    data = export_plan(plan, "glb").data
    scene = trimesh.load(trimesh.util.wrap_as_stream(data), file_type="glb")
    assert isinstance(scene, trimesh.Scene)
    world_meshes = layout_meshes(plan_layout(plan), builtin_catalog())
    for cid, mesh in world_meshes.items():
        assert cid in scene.graph.nodes_geometry, f"no mesh node {cid!r} in the scene"
        T, geom_name = scene.graph[cid]
        np.testing.assert_allclose(T, np.eye(4))  # vertices are written in place, no node transform
        loaded = scene.geometry[geom_name]
        assert isinstance(loaded, trimesh.Trimesh)
        assert len(loaded.faces) == len(mesh.faces)
        expected = mesh.bounds @ R_GLTF_ZUP.T
        np.testing.assert_allclose(np.sort(loaded.bounds, axis=0), np.sort(expected, axis=0), atol=1e-6)
        assert loaded.is_watertight
    # The trajectory line: float32 positions of every pose, +Y up.
    doc, blob = read_glb(data)
    line_mesh = next(m for m in doc["meshes"] if m["name"] == "trajectory")
    prim = line_mesh["primitives"][0]
    assert prim["mode"] == 3  # LINE_STRIP
    acc = doc["accessors"][prim["attributes"]["POSITION"]]
    view = doc["bufferViews"][acc["bufferView"]]
    pts = np.frombuffer(blob, dtype="<f4", count=acc["count"] * 3, offset=view["byteOffset"]).reshape(-1, 3)
    np.testing.assert_allclose(pts, plan.positions_world_m @ R_GLTF_ZUP.T, atol=1e-7)


def _validate(paths: list[Path]) -> list[dict[str, Any]]:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the Khronos glTF validator runs on Node.js")
    if not (VALIDATOR / "node_modules" / "gltf-validator").is_dir():
        pytest.fail(f"the glTF validator is not installed: run `npm ci --prefix {VALIDATOR}` (make install does)")
    proc = subprocess.run([node, str(VALIDATOR / "validate.mjs"), *map(str, paths)], capture_output=True, text=True, timeout=60)
    assert proc.returncode in (0, 1), proc.stderr
    reports: list[dict[str, Any]] = json.loads(proc.stdout)
    return reports


def test_glb_passes_the_khronos_validator(tmp_path: Path) -> None:
    plan = rotated_union_plan()
    paths = []
    for frame in ("world", "union"):
        p = tmp_path / f"plan-{frame}.glb"
        p.write_bytes(export_plan(plan, "glb", frame=frame).data)
        paths.append(p)
    empty = fixture_plan()
    empty.segments, empty.positions_world_m, empty.wxyz = [], np.zeros((0, 3)), np.zeros((0, 4))
    empty.v_m_s, empty.t_s, empty.segment_of_pose = np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64)
    empty.component_of_pose, empty.feature_of_pose = [], []
    p = tmp_path / "no-poses.glb"
    p.write_bytes(export_plan(empty, "glb").data)
    paths.append(p)
    for path, report in zip(paths, _validate(paths), strict=True):
        issues = report["issues"]
        assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, f"{path.name}: {issues['messages']}"
        assert report["info"]["drawCallCount"] >= 3


def test_the_validator_does_catch_a_broken_file(tmp_path: Path) -> None:
    # Guards the guard: a POSITION accessor whose max is wrong must be an error.
    doc, blob = read_glb(export_plan(fixture_plan(), "glb").data)
    doc["accessors"][0]["max"] = [0.0, 0.0, 0.0]
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    data = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(text) + 8 + len(blob))
    data += struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(blob), 0x004E4942) + blob
    path = tmp_path / "broken.glb"
    path.write_bytes(data)
    (report,) = _validate([path])
    assert report["issues"]["numErrors"] > 0

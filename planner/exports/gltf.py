"""glTF 2.0 binary (``.glb``) export for AR engines: component meshes, the trajectory, the poses.

glTF is right-handed, metres, **+Y up**; SniffPath is +Z up. Everything is converted
once by ``R_gltf_frame`` (−90° about x: ``(x, y, z) → (x, z, −y)``), a proper
rotation, so handedness is kept: the output frame's +z (up) becomes glTF +Y and its
+y becomes glTF −Z. (Unity imports glTF into its left-handed frame itself.)

Scene content (all nodes are roots of scene 0):

- one node per component (name = component id, ``extras.component_id`` and
  ``extras.type``) with its triangle mesh, vertices already in glTF coordinates;
- node ``trajectory``: the probe-tip path as one ``LINE_STRIP`` primitive;
- node ``poses`` whose children are the poses in order, named ``pose <i>``, each
  with ``translation`` and ``rotation`` (quaternion x, y, z, w of the probe frame:
  the node's local +Z is the direction the probe points) and ``extras``:
  ``index``, ``segment``, ``kind``, ``speed_m_s``, ``time_s``, ``component_id``,
  ``feature_id``.

Vertex data are float32 (sub-micrometre near the origin; a plant 50 m across loses
a few micrometres at its far end), pose transforms are JSON numbers (float64).
The writer is self-contained (JSON + one binary buffer) so that every field is
ours to check against the Khronos validator.
"""

from __future__ import annotations

import json
import struct
from typing import Any

import numpy as np
import trimesh

from planner.exports.frames import FramedPoses
from planner.meshes import R_ZUP_FROM_GLTF
from planner.plan import Plan
from sniffpath.conventions import FloatArray, quat_multiply_wxyz, quat_wxyz_from_matrix, quat_xyzw_from_wxyz

R_GLTF_ZUP: FloatArray = R_ZUP_FROM_GLTF.T
"""Rotation ``(3, 3)`` from SniffPath's +Z-up axes to glTF's +Y-up axes."""

_FLOAT = 5126
_UINT = 5125
_ARRAY_BUFFER = 34962
_ELEMENT_ARRAY_BUFFER = 34963
_LINE_STRIP = 3
_TRIANGLES = 4
_GLB_MAGIC = 0x46546C67
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942

MATERIALS: list[dict[str, Any]] = [
    {
        "name": "pipe",
        "pbrMetallicRoughness": {"baseColorFactor": [0.72, 0.74, 0.77, 1.0], "metallicFactor": 0.9, "roughnessFactor": 0.35},
    },
    {
        "name": "fitting",
        "pbrMetallicRoughness": {"baseColorFactor": [0.85, 0.78, 0.55, 1.0], "metallicFactor": 0.9, "roughnessFactor": 0.3},
    },
    {
        "name": "trajectory",
        "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.45, 0.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
    },
]
_MATERIAL = {"pipe": 0, "fitting": 1, "trajectory": 2}


class _Builder:
    """Accumulates buffer views and accessors in one binary buffer (4-byte aligned)."""

    def __init__(self) -> None:
        self.blob = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def _view(self, data: bytes, target: int) -> int:
        self.blob += b"\0" * (-len(self.blob) % 4)
        self.views.append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": len(data), "target": target})
        self.blob += data
        return len(self.views) - 1

    def vec3(self, points: FloatArray) -> int:
        """An accessor for ``(N, 3)`` float32 positions, with the min/max glTF requires."""
        a = np.ascontiguousarray(points, dtype="<f4")
        view = self._view(a.tobytes(), _ARRAY_BUFFER)
        self.accessors.append(
            {
                "bufferView": view,
                "componentType": _FLOAT,
                "count": int(a.shape[0]),
                "type": "VEC3",
                # The bounds must be those of the float32 values actually stored.
                "min": [float(x) for x in a.min(axis=0)],
                "max": [float(x) for x in a.max(axis=0)],
            }
        )
        return len(self.accessors) - 1

    def indices(self, faces: np.ndarray) -> int:
        a = np.ascontiguousarray(faces, dtype="<u4").reshape(-1)
        view = self._view(a.tobytes(), _ELEMENT_ARRAY_BUFFER)
        self.accessors.append({"bufferView": view, "componentType": _UINT, "count": int(a.size), "type": "SCALAR"})
        return len(self.accessors) - 1


def _glb(doc: dict[str, Any], blob: bytes) -> bytes:
    text = json.dumps(doc, separators=(",", ":"), ensure_ascii=False).encode("utf-8")
    text += b" " * (-len(text) % 4)  # JSON chunk pads with spaces, BIN with zeros
    blob += b"\0" * (-len(blob) % 4)
    total = 12 + 8 + len(text) + (8 + len(blob) if blob else 0)
    out = struct.pack("<III", _GLB_MAGIC, 2, total) + struct.pack("<II", len(text), _CHUNK_JSON) + text
    if blob:
        out += struct.pack("<II", len(blob), _CHUNK_BIN) + blob
    return out


def plan_glb(
    plan: Plan,
    poses: FramedPoses,
    meshes_frame: dict[str, trimesh.Trimesh],
    component_types: dict[str, str],
) -> bytes:
    """The ``.glb`` bytes: ``meshes_frame`` (component id → mesh in the output frame), trajectory, pose nodes.

    ``component_types`` maps component id to "pipe" or "fitting" (material and extras).
    """
    b = _Builder()
    nodes: list[dict[str, Any]] = []
    meshes: list[dict[str, Any]] = []
    roots: list[int] = []
    for cid, mesh in meshes_frame.items():
        kind = component_types.get(cid, "fitting")
        pos = b.vec3(np.asarray(mesh.vertices) @ R_GLTF_ZUP.T)
        idx = b.indices(np.asarray(mesh.faces))
        meshes.append(
            {
                "name": cid,
                "primitives": [
                    {"attributes": {"POSITION": pos}, "indices": idx, "mode": _TRIANGLES, "material": _MATERIAL[kind]}
                ],
            }
        )
        roots.append(len(nodes))
        nodes.append({"name": cid, "mesh": len(meshes) - 1, "extras": {"component_id": cid, "type": kind}})

    positions_gltf = poses.positions_m @ R_GLTF_ZUP.T
    if plan.n_poses >= 2:
        line = b.vec3(positions_gltf)
        meshes.append(
            {
                "name": "trajectory",
                "primitives": [{"attributes": {"POSITION": line}, "mode": _LINE_STRIP, "material": _MATERIAL["trajectory"]}],
            }
        )
        roots.append(len(nodes))
        nodes.append({"name": "trajectory", "mesh": len(meshes) - 1, "extras": {"poses": plan.n_poses}})

    q_gltf_frame = quat_wxyz_from_matrix(R_GLTF_ZUP)
    q_xyzw = quat_xyzw_from_wxyz(quat_multiply_wxyz(q_gltf_frame, poses.wxyz)) if plan.n_poses else np.zeros((0, 4))
    kinds = {s.index: s.kind for s in plan.segments}
    first_pose = len(nodes) + 1
    roots.append(len(nodes))
    nodes.append(
        {"name": "poses", "children": list(range(first_pose, first_pose + plan.n_poses)), "extras": {"frame_id": poses.frame_id}}
    )
    for i in range(plan.n_poses):
        q = q_xyzw[i] / np.linalg.norm(q_xyzw[i])
        seg = int(plan.segment_of_pose[i])
        nodes.append(
            {
                "name": f"pose {i}",
                "translation": [float(c) for c in positions_gltf[i]],
                "rotation": [float(c) for c in q],
                "extras": {
                    "index": i,
                    "segment": seg,
                    "kind": kinds.get(seg, ""),
                    "speed_m_s": float(plan.v_m_s[i]),
                    "time_s": float(plan.t_s[i]),
                    "component_id": plan.component_of_pose[i],
                    "feature_id": plan.feature_of_pose[i],
                },
            }
        )
    if not nodes[first_pose - 1]["children"]:
        del nodes[first_pose - 1]["children"]  # glTF forbids empty arrays

    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "SniffPath glTF export"},
        "scene": 0,
        "scenes": [
            {
                "name": plan.layout_name or "SniffPath plan",
                "nodes": roots,
                "extras": {
                    "frame_id": poses.frame_id,
                    "units": "m",
                    "up": "+Y (converted from SniffPath +Z up)",
                    "R_gltf_frame": R_GLTF_ZUP.tolist(),
                    "probe_axis": "+Z of each pose node",
                },
            }
        ],
        "nodes": nodes,
    }
    if meshes:
        doc["meshes"] = meshes
        doc["materials"] = MATERIALS
        doc["accessors"] = b.accessors
        doc["bufferViews"] = b.views
        doc["buffers"] = [{"byteLength": len(b.blob) + (-len(b.blob) % 4)}]
    return _glb(doc, bytes(b.blob))

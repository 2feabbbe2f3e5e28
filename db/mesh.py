"""Uploaded body meshes (STL, OBJ, GLB): load with trimesh, refuse with the reason, normalise to metres.

A mesh is stored only if it loads, has triangles and is watertight (collision
checks and "inside the part" tests need a closed surface). Stored bytes are in the
component frame in metres, as :class:`planner.catalog.MeshBody` promises; a file in
millimetres is scaled and re-exported in its own format on upload. A GLB is glTF,
+Y up by its spec: its bytes stay as uploaded and its bounds are taken after the turn
into the +Z-up component frame (:func:`planner.meshes.in_component_frame`), as
everything that reads it does.
"""

from __future__ import annotations

import hashlib
import io
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import trimesh

from planner.catalog_file import MESH_FORMATS
from planner.errors import InputError, Problem
from planner.meshes import in_component_frame
from sniffpath.conventions import M_PER_UNIT

DEFAULT_MESH_UNITS: dict[str, str] = {"stl": "mm", "obj": "mm", "glb": "m"}
"""What a file is assumed to be in when the uploader does not say: CAD exports STL/OBJ in mm; glTF is metres by spec."""


@dataclass(frozen=True)
class MeshInfo:
    """What is known about a stored mesh without its bytes. ``bounds_m`` is ((min x, y, z), (max x, y, z))."""

    file_format: str
    size_bytes: int
    sha256: str
    bounds_m: tuple[tuple[float, float, float], tuple[float, float, float]]


def _load(data: bytes, file_format: str, path: str) -> trimesh.Trimesh:
    if file_format not in MESH_FORMATS:
        raise InputError([Problem(path, f"unsupported mesh format {file_format!r}; use one of {', '.join(MESH_FORMATS)}")])
    if not data:
        raise InputError([Problem(path, "the file is empty")])
    try:
        mesh = trimesh.load(io.BytesIO(data), file_type=file_format, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds (ValueError, KeyError, struct.error...) on bad files
        raise InputError([Problem(path, f"not a readable {file_format.upper()} file: {exc or type(exc).__name__}")]) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError([Problem(path, f"the {file_format.upper()} file holds no triangles")])
    if not mesh.is_watertight:
        raise InputError(
            [
                Problem(
                    path,
                    f"the mesh is not watertight ({len(mesh.faces)} triangles with open or non-manifold edges); close it in CAD",
                )
            ]
        )
    return mesh


@lru_cache(maxsize=32)
def _info(data: bytes, file_format: str) -> MeshInfo:
    # The bounds in the component frame, where the sealing features are checked against them (a GLB is +Y up).
    mesh = in_component_frame(_load(data, file_format, "file"), file_format)
    lo, hi = np.asarray(mesh.bounds, dtype=float)
    return MeshInfo(
        file_format=file_format,
        size_bytes=len(data),
        sha256=hashlib.sha256(data).hexdigest(),
        bounds_m=((float(lo[0]), float(lo[1]), float(lo[2])), (float(hi[0]), float(hi[1]), float(hi[2]))),
    )


def inspect_mesh(data: bytes, file_format: str, path: str = "file") -> MeshInfo:
    """Check a mesh (metres) and describe it; InputError at ``path`` if it does not load or is not watertight."""
    try:
        return _info(data, file_format)
    except InputError as exc:
        raise InputError([Problem(path, p.message) for p in exc.problems]) from None


def mesh_in_metres(data: bytes, file_format: str, units: str, path: str = "file") -> bytes:
    """The mesh bytes in metres: unchanged if ``units`` is "m", else scaled and re-exported in ``file_format``."""
    if units not in M_PER_UNIT:
        raise InputError([Problem("units", f"must be one of {', '.join(M_PER_UNIT)}, got {units!r}")])
    mesh = _load(data, file_format, path)
    if units == "m":
        return data
    mesh.apply_scale(M_PER_UNIT[units])
    exported = mesh.export(file_type=file_format)
    return exported if isinstance(exported, bytes) else str(exported).encode()

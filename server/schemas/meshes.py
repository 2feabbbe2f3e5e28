"""Mesh upload: which formats, which units, and the checks an upload passes."""

from __future__ import annotations

from pathlib import PurePath
from typing import Literal

from planner.catalog_file import MESH_FORMATS
from planner.errors import InputError, Problem

MeshFormat = Literal["stl", "obj", "glb"]
MeshUnits = Literal["mm", "m"]

MEDIA_TYPES: dict[str, str] = {"stl": "model/stl", "obj": "model/obj", "glb": "model/gltf-binary"}


def mesh_format(filename: str | None, declared: str | None) -> str:
    """The mesh format: ``declared`` if given, else the file name's extension; InputError at ``file`` otherwise."""
    if declared:
        return declared
    suffix = PurePath(filename or "").suffix.lower().lstrip(".")
    if suffix in MESH_FORMATS:
        return suffix
    raise InputError(
        [
            Problem(
                "file", f"cannot tell the mesh format from the file name {filename!r}; name it .stl, .obj or .glb or send format"
            )
        ]
    )

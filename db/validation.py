"""Invariants a stored fitting type must satisfy, checked on every write (API, import, seed).

Field-level checks (radius > 0, unit axis, known primitive kind) live with the
primitive in :mod:`planner.catalog`; here are the checks across fields: names
unique within the type, a known kind, and every sealing feature inside the body.
Paths are relative to the fitting type (``sealing_features[2].params.centre``).
"""

from __future__ import annotations

import numpy as np

from planner.catalog import FITTING_KINDS, FittingType, MeshBody, ParametricBody, Primitive
from planner.errors import InputError, Problem
from sniffpath.conventions import FloatArray

BOUNDS_TOLERANCE_M = 1e-3
"""How far a sealing feature's centre may lie outside the body's bounding box.

Seals sit on the body's surface (a nut's end face is on the bounding box), and
catalogue dimensions are approximate; 1 mm accepts both, and still catches a
feature given in the wrong unit or frame.
"""


def primitive_centre_m(primitive: Primitive) -> FloatArray:
    """The primitive's centre ``(3,)``: its own if it has one, else the middle of its bounds."""
    centre = getattr(primitive, "centre_m", None)
    if centre is not None:
        return np.asarray(centre, dtype=float)
    lo, hi = primitive.bounds_m()
    return np.asarray((lo + hi) / 2, dtype=float)


def body_bounds_m(body: ParametricBody | MeshBody | None, mesh_bounds_m: FloatArray | None) -> FloatArray | None:
    """Bounds ``(2, 3)`` of the body; a mesh's come from ``mesh_bounds_m`` (see :mod:`db.mesh`); None without a body."""
    if isinstance(body, ParametricBody):
        return body.bounds_m()
    if isinstance(body, MeshBody):
        return mesh_bounds_m
    return None


def fitting_type_problems(ft: FittingType, mesh_bounds_m: FloatArray | None = None) -> list[Problem]:
    """Everything wrong with ``ft`` as a stored fitting type; empty if it may be stored."""
    problems: list[Problem] = []
    if not ft.name.strip():
        problems.append(Problem("name", "must not be empty"))
    if ft.kind not in FITTING_KINDS:
        problems.append(Problem("kind", f"must be one of {', '.join(FITTING_KINDS)}, got {ft.kind!r}"))
    if not np.isfinite(ft.tube_od_m) or ft.tube_od_m <= 0:
        problems.append(Problem("tube_od", f"must be > 0, got {ft.tube_od_m!r}"))
    seen_ports: set[str] = set()
    for i, port in enumerate(ft.ports):
        if port.name in seen_ports:
            problems.append(Problem(f"ports[{i}].name", f"port name {port.name!r} is used twice"))
        seen_ports.add(port.name)
    seen_features: set[str] = set()
    for k, feature in enumerate(ft.sealing_features):
        if feature.id in seen_features:
            problems.append(Problem(f"sealing_features[{k}].id", f"sealing feature id {feature.id!r} is used twice"))
        seen_features.add(feature.id)
        if not 0.0 <= feature.leak_share <= 1.0:
            problems.append(Problem(f"sealing_features[{k}].leak_share", f"must be between 0 and 1, got {feature.leak_share!r}"))
    bounds = body_bounds_m(ft.body, mesh_bounds_m)
    if bounds is not None:
        lo, hi = bounds[0] - BOUNDS_TOLERANCE_M, bounds[1] + BOUNDS_TOLERANCE_M
        for k, feature in enumerate(ft.sealing_features):
            centre = primitive_centre_m(feature.primitive)
            if np.any(centre < lo) or np.any(centre > hi):
                mm = np.round(centre * 1e3, 3).tolist()
                box = f"{np.round(bounds[0] * 1e3, 3).tolist()} .. {np.round(bounds[1] * 1e3, 3).tolist()}"
                problems.append(
                    Problem(
                        f"sealing_features[{k}].params.centre",
                        f"centre {mm} mm lies outside the part's bounds {box} mm (component frame)",
                    )
                )
    return problems


def check_fitting_type(ft: FittingType, mesh_bounds_m: FloatArray | None = None) -> None:
    """Raise :class:`InputError` listing every problem of ``ft``; return if it may be stored."""
    problems = fitting_type_problems(ft, mesh_bounds_m)
    if problems:
        raise InputError(problems)

"""Solid bodies of components, as the simulator and the planner's collision checks see them.

A body is a tuple of :class:`Cylinder` s in the world frame (metres): a pipe is its
straight segments, a fitting its body sections (a hex nut as the cylinder round its
corners, which is conservative for collision and for the field's obstacle).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sniffpath.conventions import FloatArray

Body = tuple["Cylinder", ...]


@dataclass(frozen=True, eq=False)
class Cylinder:
    """A solid finite cylinder from ``start_m`` (3,) to ``end_m`` (3,) with ``radius_m``."""

    start_m: FloatArray
    end_m: FloatArray
    radius_m: float

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(np.asarray(self.end_m) - np.asarray(self.start_m)))

    @property
    def axis(self) -> FloatArray:
        """Unit direction ``(3,)`` from start to end."""
        d = np.asarray(self.end_m, dtype=np.float64) - np.asarray(self.start_m, dtype=np.float64)
        return d / np.linalg.norm(d)

    def signed_distance_m(self, points_m: FloatArray) -> FloatArray:
        """Signed distance ``(N,)`` from points ``(N, 3)`` to the surface: negative inside."""
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        n = len(pts)
        return signed_distance_rowwise(
            pts,
            np.broadcast_to(np.asarray(self.start_m, dtype=np.float64), (n, 3)),
            np.broadcast_to(np.asarray(self.end_m, dtype=np.float64), (n, 3)),
            np.full(n, self.radius_m),
        )


def signed_distance_rowwise(points_m: FloatArray, starts_m: FloatArray, ends_m: FloatArray, radii_m: FloatArray) -> FloatArray:
    """Signed distance ``(M,)`` of point i ``(M, 3)`` to solid cylinder i (``(M, 3)``, ``(M, 3)``, ``(M,)``).

    Negative inside; inside, the nearest way out is through the mantle or an end cap.
    """
    if len(points_m) == 0:
        return np.zeros(0)
    a = ends_m - starts_m
    length = np.linalg.norm(a, axis=1)
    u = a / np.where(length > 0, length, 1.0)[:, None]
    rel = points_m - starts_m
    t = np.einsum("ij,ij->i", rel, u)
    radial = np.linalg.norm(rel - t[:, None] * u, axis=1)
    dt = np.maximum(np.maximum(-t, t - length), 0.0)
    dr = radial - radii_m
    outside = np.sqrt(dt**2 + np.maximum(dr, 0.0) ** 2)
    inside = np.maximum(dr, -np.minimum(t, length - t))
    return np.where((dt == 0.0) & (dr < 0.0), inside, outside)


def stack_cylinders(cylinders: Sequence[Cylinder]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Arrays ``(C, 3)``, ``(C, 3)``, ``(C,)`` of starts, ends and radii."""
    if not cylinders:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0)
    return (
        np.array([c.start_m for c in cylinders], dtype=np.float64),
        np.array([c.end_m for c in cylinders], dtype=np.float64),
        np.array([c.radius_m for c in cylinders], dtype=np.float64),
    )

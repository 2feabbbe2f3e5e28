"""Measured static fields: a lab's own 3D map on a regular grid, interpolated cubically.

Files:
- CSV with a header naming ``x, y, z, ppm`` (metres) or ``x_mm, y_mm, z_mm, ppm``;
  one row per grid node, in any order; every node of the grid present;
- NPZ with either 1-D axes ``x, y, z`` (metres) and a 3-D ``ppm`` of shape
  ``(len(x), len(y), len(z))``, or four flat columns ``x, y, z, ppm`` as in the CSV.

Outside the grid the field is 0; inside it is cubic (as the paper reconstructs its
maps) and clipped at zero, since cubic interpolation overshoots below zero near
steep edges.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import RegularGridInterpolator

from sniffpath.conventions import FloatArray


class GridFileError(ValueError):
    """A measured-grid file that cannot be read; the message says what and where."""


class MeasuredGridField:
    """A static map on a regular grid: axes ``x_m (X,)``, ``y_m (Y,)``, ``z_m (Z,)``, values ``ppm (X, Y, Z)``."""

    def __init__(
        self,
        x_m: ArrayLike,
        y_m: ArrayLike,
        z_m: ArrayLike,
        ppm: ArrayLike,
        method: str = "cubic",
        intensity: float = 0.2,
    ) -> None:
        axes = [np.asarray(v, dtype=np.float64) for v in (x_m, y_m, z_m)]
        values = np.asarray(ppm, dtype=np.float64)
        for name, ax in zip("xyz", axes, strict=True):
            if ax.ndim != 1 or len(ax) < 2 or np.any(np.diff(ax) <= 0):
                raise GridFileError(f"{name}: needs at least 2 strictly increasing grid values")
        shape = tuple(len(a) for a in axes)
        if values.shape != shape:
            raise GridFileError(f"ppm: expected shape {shape} for the grid axes, got {values.shape}")
        if not np.all(np.isfinite(values)):
            raise GridFileError("ppm: every grid value must be finite")
        if method == "cubic" and min(shape) < 4:
            method = "linear"  # cubic needs 4 nodes per axis
        self.axes = tuple(axes)
        self.ppm = values
        self.intensity = float(intensity)
        self._interp = RegularGridInterpolator(self.axes, values, method=method, bounds_error=False, fill_value=0.0)
        # The cheap path used inside passes: trilinear on the same grid (for speed benches and large batches).
        self._linear = RegularGridInterpolator(self.axes, values, method="linear", bounds_error=False, fill_value=0.0)

    @classmethod
    def from_file(cls, path: str | Path, method: str = "cubic") -> MeasuredGridField:
        p = Path(path)
        if not p.exists():
            raise GridFileError(f"{p}: no such file")
        if p.suffix.lower() == ".npz":
            with np.load(p) as data:
                keys = set(data.files)
                if {"x", "y", "z", "ppm"} <= keys and data["ppm"].ndim == 3:
                    return cls(data["x"], data["y"], data["z"], data["ppm"], method)
                if {"x", "y", "z", "ppm"} <= keys:
                    return cls.from_columns(data["x"], data["y"], data["z"], data["ppm"], method, source=str(p))
                raise GridFileError(f"{p}: needs arrays x, y, z, ppm; found {sorted(keys)}")
        if p.suffix.lower() == ".csv":
            return cls._from_csv(p, method)
        raise GridFileError(f"{p}: expected a .csv or .npz file")

    @classmethod
    def _from_csv(cls, p: Path, method: str) -> MeasuredGridField:
        with p.open(encoding="utf-8") as fh:
            header = [h.strip().lower() for h in fh.readline().split(",")]
        scale = 1.0
        if {"x", "y", "z", "ppm"} <= set(header):
            names = ["x", "y", "z", "ppm"]
        elif {"x_mm", "y_mm", "z_mm", "ppm"} <= set(header):
            names, scale = ["x_mm", "y_mm", "z_mm", "ppm"], 1e-3
        else:
            raise GridFileError(f"{p}: header must name x, y, z, ppm (metres) or x_mm, y_mm, z_mm, ppm; got {header}")
        try:
            data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
        except ValueError as exc:
            raise GridFileError(f"{p}: not a numeric CSV ({exc})") from None
        cols = [data[:, header.index(n)] for n in names]
        return cls.from_columns(cols[0] * scale, cols[1] * scale, cols[2] * scale, cols[3], method, source=str(p))

    @classmethod
    def from_columns(
        cls, x: ArrayLike, y: ArrayLike, z: ArrayLike, ppm: ArrayLike, method: str = "cubic", source: str = "grid"
    ) -> MeasuredGridField:
        """From one row per node ``(M,)`` each; the nodes must fill a regular grid."""
        cols = [np.asarray(v, dtype=np.float64).ravel() for v in (x, y, z, ppm)]
        axes = [np.unique(np.round(c, 9)) for c in cols[:3]]
        shape = tuple(len(a) for a in axes)
        if len(cols[3]) != int(np.prod(shape)):
            raise GridFileError(f"{source}: {len(cols[3])} rows do not fill a regular {shape[0]}x{shape[1]}x{shape[2]} grid")
        idx = [np.searchsorted(a, np.round(c, 9)) for a, c in zip(axes, cols[:3], strict=True)]
        values = np.full(shape, np.nan)
        values[idx[0], idx[1], idx[2]] = cols[3]
        if np.isnan(values).any():
            raise GridFileError(f"{source}: some grid nodes are missing or repeated")
        return cls(axes[0], axes[1], axes[2], values, method)

    def concentration(self, points_world_m: np.ndarray) -> np.ndarray:
        pts = np.asarray(points_world_m, dtype=np.float64).reshape(-1, 3)
        return np.asarray(np.clip(self._interp(pts), 0.0, None), dtype=np.float64)

    def concentration_linear(self, points_world_m: ArrayLike) -> FloatArray:
        pts = np.asarray(points_world_m, dtype=np.float64).reshape(-1, 3)
        return np.asarray(np.clip(self._linear(pts), 0.0, None), dtype=np.float64)

    def concentration_and_intensity(
        self, points_world_m: ArrayLike, probe_axes_world: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """A measured map carries no fluctuation data: one configurable intensity everywhere."""
        c = self.concentration(np.asarray(points_world_m, dtype=np.float64))
        return c, np.full(len(c), self.intensity)

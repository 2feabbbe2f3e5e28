"""Concentration fields behind one interface: ``concentration(points (N, 3) world m) -> (N,) ppm``.

- :class:`AnalyticLeakField`: the calibrated near-field model of one leak
  (:mod:`simulator.plume`), evaluated for one sensor's aspiration;
- :class:`SuperposedField`: several leaks at once (concentrations add);
- :class:`MeasuredGridField`: a lab's own static map on a 3D grid (CSV or NPZ),
  interpolated cubically and clipped at zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from simulator.calibration import CALIBRATION, FieldParams
from simulator.grid import MeasuredGridField
from simulator.leaks import Leak
from simulator.plume import Puffs, build_puffs
from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray

__all__ = [
    "AnalyticLeakField",
    "ConcentrationField",
    "MeasuredGridField",
    "SuperposedField",
    "evaluate_puffs",
    "evaluate_puffs_many",
]

_CHUNK = 4096


@runtime_checkable
class ConcentrationField(Protocol):
    """Anything that gives the static (detectable) concentration at points."""

    def concentration(self, points_world_m: np.ndarray) -> np.ndarray:
        """``(N, 3)`` world metres -> ``(N,)`` ppm H2."""
        ...


def _as_points(points_world_m: ArrayLike) -> FloatArray:
    p = np.asarray(points_world_m, dtype=np.float64)
    if p.ndim == 1 and p.shape == (3,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"Expected points with shape (N, 3), got array of shape {p.shape}")
    return p


def body_signed_distance_m(points: FloatArray, starts: FloatArray, ends: FloatArray, radii: FloatArray) -> FloatArray:
    """Signed distance ``(N,)`` to a body (union of cylinders, ``(C, 3)``, ``(C, 3)``, ``(C,)``): negative inside."""
    if len(radii) == 0:
        return np.full(len(points), np.inf)
    ax = ends - starts
    length = np.linalg.norm(ax, axis=1)
    u = ax / length[:, None]
    rel = points[:, None, :] - starts[None]
    t = np.einsum("ncj,cj->nc", rel, u)
    rho = np.sqrt(np.maximum(np.einsum("ncj,ncj->nc", rel, rel) - t**2, 0.0))
    dr = rho - radii[None]
    dt = np.maximum(np.maximum(-t, t - length[None]), 0.0)
    inside = (dt == 0) & (dr < 0)
    sd = np.where(inside, np.maximum(dr, -np.minimum(t, length[None] - t)), np.hypot(dt, np.maximum(dr, 0.0)))
    return np.asarray(np.min(sd, axis=1), dtype=np.float64)


def evaluate_puffs(
    puffs: Puffs, points_world_m: FloatArray, probe_axes_world: FloatArray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Concentration ``(N,)`` ppm and its fluctuation intensity ``(N,)`` at probe tips ``(N, 3)``.

    The probe samples the capture volume ahead of its tip: the sample point is
    moved ``min(r_a, stand-off)`` along the probe axis (``probe_axes_world``
    ``(N, 3)`` unit; default: toward the local component axis, the rule-conformant
    surface-normal orientation), never into the body; a probe tilted off the
    surface normal keeps less (:func:`tilt_capture`). Points inside the body read 0.
    Distances are measured round the local cylinder (gas does not pass through the
    pipe); the sample is capped softly at the fully captured leak.
    """
    conc, inten = _evaluate_segments(
        puffs, _as_points(points_world_m), probe_axes_world, np.zeros(1, dtype=np.intp), [puffs.cap_ppm]
    )
    return conc[0], inten[0]


def evaluate_puffs_many(
    many: Sequence[Puffs], points_world_m: FloatArray, probe_axes_world: FloatArray | None = None
) -> list[tuple[FloatArray, FloatArray]]:
    """:func:`evaluate_puffs` for several leaks that share local cylinder, body and sensor, in one pass.

    Each leak's result is exactly what :func:`evaluate_puffs` gives it alone; the
    puffs are stacked so the distance work is one array operation.
    """
    first = many[0]
    sizes = np.array([len(p.amplitude_ppm) for p in many])
    starts = np.r_[0, np.cumsum(sizes)[:-1]].astype(np.intp)

    def cat(name: str) -> FloatArray:
        return np.concatenate([getattr(p, name) for p in many])

    has_layer = all(p.sigma_normal_m is not None and p.attached is not None for p in many)
    merged = replace(
        first,
        centres_world_m=cat("centres_world_m"),
        sigma_m=cat("sigma_m"),
        amplitude_ppm=cat("amplitude_ppm"),
        intensity=cat("intensity"),
        sigma_normal_m=cat("sigma_normal_m") if has_layer else None,
        sigma_azimuth_m=cat("sigma_azimuth_m") if all(p.sigma_azimuth_m is not None for p in many) else None,
        attached=cat("attached") if has_layer else None,
    )
    conc, inten = _evaluate_segments(merged, _as_points(points_world_m), probe_axes_world, starts, [p.cap_ppm for p in many])
    return [(conc[k], inten[k]) for k in range(len(many))]


def sample_points(puffs: Puffs, pts: FloatArray, probe_axes: FloatArray | None) -> tuple[FloatArray, FloatArray]:
    """Where the probe samples ``(N, 3)`` for tips ``pts`` ``(N, 3)``, and the tips' signed distance ``(N,)`` to the body.

    The sample point is ``min(offset, stand-off)`` ahead of the tip along the probe
    axis (``probe_axes`` ``(N, 3)`` unit; None: toward the local component axis).
    """
    a = puffs.local_axis
    sd = body_signed_distance_m(pts, puffs.body_starts_m, puffs.body_ends_m, puffs.body_radii_m)
    if probe_axes is None:
        rel = pts - puffs.local_point_m
        radial = rel - (rel @ a)[:, None] * a
        rho = np.linalg.norm(radial, axis=1)
        ax = -radial / np.maximum(rho, 1e-12)[:, None]
    else:
        ax = np.asarray(probe_axes, dtype=np.float64)
    reach = puffs.capture_radius_m if puffs.sample_offset_m is None else puffs.sample_offset_m
    step = np.clip(np.minimum(reach, sd), 0.0, None)
    return pts + step[:, None] * ax, sd


def puff_sums(puffs: Puffs, ps: FloatArray, starts: np.ndarray) -> tuple[FloatArray, FloatArray]:
    """Uncapped concentration ``(S, N)`` and intensity-weighted concentration ``(S, N)`` at sample points ``ps`` ``(N, 3)``.

    ``starts`` ``(S,)`` the first puff of each leak's segment. Distances are taken
    round the local cylinder (gas does not pass through the pipe).
    """
    a = puffs.local_axis
    R = puffs.local_radius_m
    c_out = np.zeros((len(starts), len(ps)))
    ci_out = np.zeros((len(starts), len(ps)))
    for lo in range(0, len(ps), _CHUNK):
        q = ps[lo : lo + _CHUNK]
        rel = q - puffs.local_point_m
        radial = rel - (rel @ a)[:, None] * a
        rho = np.maximum(np.linalg.norm(radial, axis=1), 1e-12)
        if R > 0:
            expo = 0.5 * np.maximum(_geodesic_d2(q, radial, rho, puffs, R), 0.0) / puffs.sigma_m[None] ** 2
            if puffs.attached is not None and puffs.sigma_normal_m is not None and puffs.attached.any():
                k = np.flatnonzero(puffs.attached)
                expo[:, k] = _wall_layer_exponent(q, radial, rho, puffs, k)
        else:
            d2 = (
                np.einsum("nj,nj->n", q, q)[:, None]
                - 2.0 * q @ puffs.centres_world_m.T
                + np.einsum("pj,pj->p", puffs.centres_world_m, puffs.centres_world_m)[None]
            )
            expo = 0.5 * np.maximum(d2, 0.0) / puffs.sigma_m[None] ** 2
        g = puffs.amplitude_ppm[None] * np.exp(-expo)
        c_out[:, lo : lo + _CHUNK] = np.add.reduceat(g, starts, axis=1).T
        ci_out[:, lo : lo + _CHUNK] = np.add.reduceat(g * puffs.intensity[None], starts, axis=1).T
    return c_out, ci_out


def tilt_capture(puffs: Puffs, pts: FloatArray, probe_axes: FloatArray | None) -> FloatArray | None:
    """Share ``(N,)`` of the reading a probe at tips ``pts`` ``(N, 3)`` with axes ``probe_axes`` keeps; None: all of it.

    The aspirated inlet draws from the half-space it faces (paper Sec. res:static:angle): tilted by ``a`` off the
    inward surface normal (toward the local component axis), the reading falls by
    ``k max(0, cos a0 - cos a)`` (:func:`simulator.calibration.tilt_law`). The default orientation (None) is the
    surface normal: no loss.
    """
    if probe_axes is None or puffs.tilt_slope <= 0.0:
        return None
    a = puffs.local_axis
    rel = pts - puffs.local_point_m
    radial = rel - (rel @ a)[:, None] * a
    rho = np.linalg.norm(radial, axis=1)
    cos_tilt = np.where(rho > 1e-9, -np.einsum("nj,nj->n", probe_axes, radial) / np.maximum(rho, 1e-12), 1.0)
    return np.asarray(np.clip(1.0 - puffs.tilt_slope * np.maximum(puffs.tilt_onset_cos - cos_tilt, 0.0), 0.0, 1.0))


def cap_and_intensity(c: FloatArray, ci: FloatArray, sd: FloatArray, cap: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Capped concentration and mean intensity from the sums ``(S, N)``; 0 where the tip is inside the body (``sd`` ``(N,)`` < 0)."""
    c = np.where(sd[None] < 0, 0.0, c)
    inten = np.where(c > 0, ci / np.maximum(c, 1e-300), 0.0)
    return c / (1.0 + c / cap), inten


def _evaluate_segments(
    puffs: Puffs, pts: FloatArray, probe_axes_world: FloatArray | None, starts: np.ndarray, caps: Sequence[float]
) -> tuple[FloatArray, FloatArray]:
    """Concentration and intensity ``(S, N)`` of the puff segments beginning at ``starts`` ``(S,)``, each capped by its leak."""
    ps, sd = sample_points(puffs, pts, probe_axes_world)
    c, ci = puff_sums(puffs, ps, starts)
    conc, inten = cap_and_intensity(c, ci, sd, np.asarray(caps, dtype=np.float64)[:, None])
    keep = tilt_capture(puffs, pts, probe_axes_world)
    return (conc if keep is None else conc * keep[None]), inten


def _wall_layer_exponent(ps: FloatArray, radial: FloatArray, rho: FloatArray, puffs: Puffs, k: np.ndarray) -> FloatArray:
    """Gaussian exponent ``(N, K)`` of the wall-attached puffs ``k`` in the local cylinder's coordinates.

    Along the wall (round the pipe at the mean radius, and along its axis) the puff
    has width ``sigma_m``; across it ``sigma_normal_m`` (the thin wall layer). The
    arc is taken the short way round, so the gas never passes through the pipe.
    """
    assert puffs.sigma_normal_m is not None
    a = puffs.local_axis
    relk = puffs.centres_world_m[k] - puffs.local_point_m
    zk = relk @ a
    radk = relk - zk[:, None] * a
    rhok = np.maximum(np.linalg.norm(radk, axis=1), 1e-12)
    zp = (ps - puffs.local_point_m) @ a
    cos_dphi = np.clip((radial / rho[:, None]) @ (radk / rhok[:, None]).T, -1.0, 1.0)
    arc = 0.5 * (rho[:, None] + rhok[None]) * np.arccos(cos_dphi)
    dn = rho[:, None] - rhok[None]
    sig_t, sig_n = puffs.sigma_m[k], puffs.sigma_normal_m[k]
    sig_az = sig_t if puffs.sigma_azimuth_m is None else puffs.sigma_azimuth_m[k]
    expo = 0.5 * arc**2 / sig_az[None] ** 2 + 0.5 * (zp[:, None] - zk[None]) ** 2 / sig_t[None] ** 2
    return np.asarray(expo + 0.5 * dn**2 / sig_n[None] ** 2, dtype=np.float64)


def _geodesic_d2(ps: FloatArray, radial: FloatArray, rho: FloatArray, puffs: Puffs, R: float) -> FloatArray:
    """Squared shortest distance ``(N, P)`` from sample points to puff centres round the local cylinder.

    Gas does not pass through the pipe: in the cross-section, a straight line from
    radius rho_p to rho_k clears the disc of radius R iff the angle between them is
    at most acos(R/rho_p) + acos(R/rho_k); otherwise the way round is the two
    tangents plus the arc between them. The axial offset adds in quadrature
    (the path unrolled on the cylinder).
    """
    a = puffs.local_axis
    relk = puffs.centres_world_m - puffs.local_point_m
    zk = relk @ a
    radk = relk - zk[:, None] * a
    rhok = np.maximum(np.linalg.norm(radk, axis=1), R)
    zp = (ps - puffs.local_point_m) @ a
    rho_p = np.maximum(rho, R)
    cos_dphi = np.clip((radial / rho[:, None]) @ (radk / np.maximum(np.linalg.norm(radk, axis=1), 1e-12)[:, None]).T, -1.0, 1.0)
    alpha_p = np.arccos(R / rho_p)
    alpha_k = np.arccos(R / rhok)
    dphi = np.arccos(cos_dphi)
    blocked = dphi > alpha_p[:, None] + alpha_k[None]
    chord2 = rho_p[:, None] ** 2 + rhok[None] ** 2 - 2 * rho_p[:, None] * rhok[None] * cos_dphi
    around = np.sqrt(rho_p**2 - R**2)[:, None] + np.sqrt(rhok**2 - R**2)[None] + R * (dphi - alpha_p[:, None] - alpha_k[None])
    d2_cross = np.where(blocked, around**2, chord2)
    return np.asarray(d2_cross + (zp[:, None] - zk[None]) ** 2, dtype=np.float64)


class AnalyticLeakField:
    """The calibrated near-field model of one leak as one sensor detects it.

    ``concentration(points (N, 3))`` -> ``(N,)`` ppm, for a probe held in the
    rule-conformant (surface-normal) orientation; :meth:`concentration_with_axes`
    takes the probe axes explicitly.
    """

    def __init__(self, leak: Leak, sensor: SensorProfile, params: FieldParams = CALIBRATION) -> None:
        self.leak = leak
        self.sensor = sensor
        self.params = params
        self.puffs = build_puffs(leak, sensor, params)

    @property
    def reach_m(self) -> float:
        return self.puffs.reach_m

    def concentration(self, points_world_m: np.ndarray) -> np.ndarray:
        return evaluate_puffs(self.puffs, _as_points(points_world_m))[0]

    def concentration_with_axes(self, points_world_m: ArrayLike, probe_axes_world: ArrayLike | None) -> FloatArray:
        axes = None if probe_axes_world is None else np.asarray(probe_axes_world, dtype=np.float64)
        return evaluate_puffs(self.puffs, _as_points(points_world_m), axes)[0]

    def concentration_and_intensity(
        self, points_world_m: ArrayLike, probe_axes_world: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        """Concentration ``(N,)`` ppm and the local fluctuation intensity ``(N,)`` (log-amplitude)."""
        axes = None if probe_axes_world is None else np.asarray(probe_axes_world, dtype=np.float64)
        return evaluate_puffs(self.puffs, _as_points(points_world_m), axes)


class SuperposedField:
    """Several fields at once (e.g. both sealing points of a nut): concentrations add."""

    def __init__(self, fields: Sequence[ConcentrationField]) -> None:
        self.fields = tuple(fields)

    def concentration(self, points_world_m: np.ndarray) -> np.ndarray:
        pts = _as_points(points_world_m)
        total = np.zeros(len(pts))
        for f in self.fields:
            total += f.concentration(pts)
        return total

    def concentration_and_intensity(
        self, points_world_m: ArrayLike, probe_axes_world: ArrayLike | None = None
    ) -> tuple[FloatArray, FloatArray]:
        pts = _as_points(points_world_m)
        total = np.zeros(len(pts))
        weighted = np.zeros(len(pts))
        for f in self.fields:
            if isinstance(f, (AnalyticLeakField, SuperposedField)):
                c, i = f.concentration_and_intensity(pts, probe_axes_world)
            else:
                c, i = f.concentration(pts), np.zeros(len(pts))
            total += c
            weighted += c * i
        return total, np.where(total > 0, weighted / np.maximum(total, 1e-300), 0.0)

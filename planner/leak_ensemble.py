"""The worst-case leak ensemble a plan must detect: what could leak where, in which direction.

At inspection time the leak is unknown, so the plan is checked against the least
favourable plausible combination (paper Sec. disc:unknown): the minimum specified
rate, every geometry that applies at a place, and outflow directions all round it.

- a sealing circle of a fitting: a circumferential gap of the whole minimum rate
  at that circle, its dominant outflow turned round the circumference;
- a pipe run: a 1 mm hole and a 1 x 20 mm slit at the run's middle, pointing round
  the circumference.

Angles are measured round the component axis from the direction nearest world up
(the paper's 0° = upward); for a vertical axis from world +x.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from planner.geometry import PipeRun, WorldFeature
from simulator.bodies import Cylinder
from simulator.leaks import Leak
from sniffpath.conventions import UP_WORLD, FloatArray


@dataclass(frozen=True)
class Site:
    """A place a leak may be: a sealing feature or a pipe run, with its leaks and their directions."""

    component_id: str
    feature_id: str
    centre_world_m: FloatArray
    leaks: tuple[Leak, ...]
    directions_deg: tuple[float, ...]


def reference_frame(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Two unit vectors ``(3,)`` spanning the plane normal to ``axis``: 0° (nearest up) and 90°."""
    a = axis / np.linalg.norm(axis)
    ref = UP_WORLD - np.dot(UP_WORLD, a) * a
    if np.linalg.norm(ref) < 1e-6:
        ref = np.array([1.0, 0.0, 0.0]) - a[0] * a
    u = ref / np.linalg.norm(ref)
    return u, np.cross(a, u)


def directions_round(axis: FloatArray, n: int) -> tuple[FloatArray, FloatArray]:
    """``n`` unit directions ``(n, 3)`` round ``axis`` and their angles ``(n,)`` in degrees."""
    u, w = reference_frame(axis)
    ang = np.arange(n) * 360.0 / n
    rad = np.radians(ang)
    return np.cos(rad)[:, None] * u + np.sin(rad)[:, None] * w, ang


def feature_site(feature: WorldFeature, body: tuple[Cylinder, ...], rate_mln_min: float, n_directions: int) -> Site:
    dirs, ang = directions_round(feature.axis_world, n_directions)
    leaks = tuple(
        Leak(
            position_world_m=feature.centre_world_m,
            outflow_world=d,
            geometry="gap",
            rate_mln_min=rate_mln_min,
            body=body,
            axis_world=feature.axis_world,
            radius_m=feature.radius_m,
        )
        for d in dirs
    )
    return Site(feature.component_id, feature.feature_id, feature.centre_world_m, leaks, tuple(float(a) for a in ang))


def run_site(run: PipeRun, body: tuple[Cylinder, ...], rate_mln_min: float, n_directions: int) -> Site:
    """Holes and slits at the middle of a pipe run (a bend: at its middle point)."""
    pts = run.points_world_m
    seg = np.diff(pts, axis=0)
    cum = np.r_[0.0, np.cumsum(np.linalg.norm(seg, axis=1))]
    half = cum[-1] / 2
    k = int(np.clip(np.searchsorted(cum, half) - 1, 0, len(seg) - 1))
    axis = seg[k] / np.linalg.norm(seg[k])
    centre = pts[k] + axis * (half - cum[k])
    dirs, ang = directions_round(axis, n_directions)
    leaks = []
    angles = []
    for geometry in ("hole", "slit"):
        for d, a in zip(dirs, ang, strict=True):
            leaks.append(Leak(centre + d * run.radius_m, d, geometry, rate_mln_min, body, axis))
            angles.append(float(a))
    return Site(run.pipe_id, f"run{run.index}", centre, tuple(leaks), tuple(angles))


def site_key(site: Site, relative_m: FloatArray, *extra: FloatArray | str) -> str:
    """A cache key of a local configuration: poses relative to the site, its leaks and their bodies, rounded.

    ``relative_m`` ``(N, 3)`` are world points, taken relative to the site centre
    (0.1 mm); ``extra`` arrays (times, directions) are rounded to 1e-3 of their unit,
    strings used as they are. Two sites with the same key simulate identically.
    """
    h = hashlib.sha1()
    centre = site.centre_world_m
    h.update(np.round((relative_m - centre) * 1e4).astype(np.int64).tobytes())
    for x in extra:
        h.update(x.encode() if isinstance(x, str) else np.round(np.asarray(x) * 1e3).astype(np.int64).tobytes())
    if not site.leaks:
        return h.hexdigest()
    # All leaks in one array, each distinct body tuple once (a site's leaks share their body):
    # per-leak, per-cylinder small arrays made this the slowest part of a verification.
    geom = np.array([np.concatenate([lk.position_world_m - centre, lk.outflow_world, lk.axis_world]) for lk in site.leaks])
    h.update(np.round(geom * 1e4).astype(np.int64).tobytes())
    body_no: dict[int, int] = {}
    for lk in site.leaks:
        if id(lk.body) not in body_no:
            body_no[id(lk.body)] = len(body_no)
            ends = np.array([[*c.start_m, *c.end_m, c.radius_m] for c in lk.body], dtype=np.float64).reshape(-1, 7)
            ends[:, :6] -= np.tile(centre, 2)
            h.update(b"body" + np.round(ends * 1e4).astype(np.int64).tobytes())
        h.update(f"{body_no[id(lk.body)]}|{lk.geometry}|{lk.rate_mln_min:.6g}|{lk.radius_m}".encode())
    return h.hexdigest()

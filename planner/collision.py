"""Collision of the probe body with the components and the mounting surfaces.

The probe is a rod (default 6 mm diameter, the study's probe) running from the tip
back along the handle direction (the opposite of probe +z). Components are solid
cylinders (:mod:`simulator.bodies`). The rod is sampled as spheres of its radius,
the first one touching the tip, so a probe whose tip stands off a surface it points
at is clear while one whose side grazes a nut is not.

A layout has hundreds of thousands of poses, so the index is a voxel grid: each
voxel lists the cylinders that come within ``PAD_M`` of it, found through a dense
table of 4x4x4-voxel bricks (O(1) per point; a dense table of voxels would not fit).
A sample in an empty voxel is clear without any distance computed; the rest are
measured exactly against the few cylinders their voxel lists. Yes/no questions
(:meth:`ObstacleIndex.rod_collides`) first try a sparser chain of larger spheres
that covers the exact one, and measure exactly only the poses it cannot clear.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from planner.compiled import not_built
from planner.model import MountingPlane
from simulator.bodies import Cylinder
from sniffpath.conventions import FloatArray

try:
    from planner import _clearance
except ImportError as exc:
    raise not_built("_clearance", exc) from exc


@dataclass(frozen=True)
class ProbeBody:
    """The sniffer probe as a rod: ``radius_m`` and ``length_m`` from the tip back along the handle."""

    radius_m: float = 0.003
    length_m: float = 0.12
    clearance_m: float = 0.0005
    """Extra gap the rod must keep from every solid."""

    fine_length_m: float = 0.03
    """Near the tip the rod is sampled densely (the probe works close to the surface there)."""

    def sample_offsets_m(self) -> FloatArray:
        """Distances ``(S,)`` from the tip of the rod's sphere centres along the handle direction.

        Spheres one radius apart near the tip; beyond ``fine_length_m`` two radii
        apart, with :meth:`sample_radii_m` grown so the spheres still cover the rod.
        """
        fine = np.arange(self.radius_m, min(self.fine_length_m, self.length_m) + 1e-12, self.radius_m)
        start = fine[-1] + 2 * self.radius_m if len(fine) else self.radius_m
        coarse = np.arange(start, self.length_m + 1e-12, 2 * self.radius_m)
        return np.r_[fine, coarse]

    def sample_radii_m(self) -> FloatArray:
        """Radius ``(S,)`` each sample sphere must keep clear: the rod's, or more where the spheres are sparse."""
        offsets = self.sample_offsets_m()
        step = np.diff(np.r_[0.0, offsets])
        # A sphere chain of step h covers a cylinder of radius r with spheres of radius sqrt(r^2 + (h/2)^2).
        return np.sqrt(self.radius_m**2 + np.where(offsets > self.fine_length_m + 1e-12, (step / 2) ** 2, 0.0))

    def broad_chain_m(self) -> tuple[FloatArray, FloatArray]:
        """Offsets ``(B,)`` and radii ``(B,)`` of a sparser sphere chain that covers everything the exact check tests.

        Near the tip, spheres of radius ``r·sqrt(2)`` two radii apart cover the dense
        spheres and the rim of the end face (a rim point lies exactly ``r·sqrt(2)``
        from the first centre). Beyond ``fine_length_m`` every other exact sphere's
        centre is kept, with the radius grown until the dropped spheres are covered
        too. So a pose that clears the broad chain clears the exact one.
        """
        offsets = self.sample_offsets_m()
        radii = self.sample_radii_m()
        coarse = offsets > self.fine_length_m + 1e-12
        fine = offsets[~coarse]
        r = self.radius_m
        last = fine[-1] if len(fine) else 0.0
        near = np.arange(r, last + 2 * r - 1e-12, 2 * r) if len(fine) else np.array([r])
        far_exact, far_radii = offsets[coarse], radii[coarse]
        far = np.unique(np.r_[far_exact[::2], far_exact[-1:]])
        far_radius = float(far_radii.max(initial=0.0))
        for o, rho in zip(far_exact, far_radii, strict=True):
            lo, hi = far[far <= o + 1e-12].max(), far[far >= o - 1e-12].min()
            if hi - lo < 1e-12:
                continue  # a kept centre: covered by its own sphere's radius
            # A point of the dropped sphere at axial offset t from its centre is
            # a^2 + 2ta + rho^2 (squared) from a kept centre a below it, likewise above;
            # the nearer of the two is farthest where they are equal (t clipped to the sphere).
            a1, a2 = o - lo, hi - o
            t = min(max((a2 - a1) / 2, -rho), rho)
            worst = min(a1**2 + 2 * t * a1 + rho**2, a2**2 - 2 * t * a2 + rho**2)
            far_radius = max(far_radius, float(np.sqrt(worst)))
        return np.r_[near, far], np.r_[np.full(len(near), r * np.sqrt(2.0)), np.full(len(far), far_radius)]

    RIM_POINTS = 8
    """Points on the rim of the flat end face checked by the exact test (:func:`tip_rim_points`)."""

    def broad_overlaps(self) -> np.ndarray:
        """Boolean ``(B, S + RIM_POINTS)``: broad sphere j, grown by the clearance, meets exact point i's, grown likewise.

        Columns are the exact spheres of :meth:`sample_offsets_m`, then the rim points.
        Exact point i's grown ball lies in the union of the grown broad balls (the chain
        covers it), hence in the union of those it meets: when all of them are clear, i
        is too and need not be measured.
        """
        b_off, b_rad = self.broad_chain_m()
        e_off = np.r_[self.sample_offsets_m(), np.zeros(self.RIM_POINTS)]
        e_rad = np.r_[self.sample_radii_m(), np.zeros(self.RIM_POINTS)]
        radial = np.r_[np.zeros(len(e_off) - self.RIM_POINTS), np.full(self.RIM_POINTS, self.radius_m)]
        dist = np.hypot(b_off[:, None] - e_off[None, :], radial[None, :])
        return np.asarray(dist < b_rad[:, None] + e_rad[None, :] + 2 * self.clearance_m + 1e-9)


def rod_samples(tips_m: FloatArray, handle_dirs: FloatArray, probe: ProbeBody) -> FloatArray:
    """Sphere centres ``(P, S, 3)`` of the rod at P poses."""
    offsets = probe.sample_offsets_m()
    tips = np.asarray(tips_m, dtype=np.float64).reshape(-1, 3)
    dirs = np.asarray(handle_dirs, dtype=np.float64).reshape(-1, 3)
    return tips[:, None, :] + offsets[None, :, None] * dirs[:, None, :]


def tip_rim_points(tips_m: FloatArray, handle_dirs: FloatArray, probe: ProbeBody, n: int = 8) -> FloatArray:
    """Points ``(P, n, 3)`` on the rim of the probe's flat end face at P poses."""
    tips = np.asarray(tips_m, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(handle_dirs, dtype=np.float64).reshape(-1, 3)
    helper = np.where(np.abs(d[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    u = np.cross(d, helper)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    w = np.cross(d, u)
    ang = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    ring = np.cos(ang)[None, :, None] * u[:, None, :] + np.sin(ang)[None, :, None] * w[:, None, :]
    return tips[:, None, :] + probe.radius_m * ring


class ObstacleIndex:
    """All component bodies of a layout (``component id -> cylinders``) and mounting planes, for clearance queries."""

    CHUNK_M = 0.02
    VOXEL_M = 0.008
    PAD_M = 0.008
    """Distances are exact up to this far from a solid; beyond it a query reports its cap.

    It must exceed the broad chain's largest sphere plus the clearance (7.35 + 0.5 mm
    for the default probe); :meth:`rod_collides` falls back to the exact check if not.
    """

    def __init__(
        self,
        bodies: Mapping[str, Iterable[Cylinder]],
        planes: Iterable[MountingPlane] = (),
        core_busy: Callable[[], bool] | None = None,
    ) -> None:
        cylinders = [c for cyls in bodies.values() for c in cyls]
        self.starts = np.array([c.start_m for c in cylinders], dtype=np.float64).reshape(-1, 3)
        self.ends = np.array([c.end_m for c in cylinders], dtype=np.float64).reshape(-1, 3)
        self.radii = np.array([c.radius_m for c in cylinders], dtype=np.float64)
        axis = self.ends - self.starts
        self.lengths = np.linalg.norm(axis, axis=1)
        self.axes = axis / np.where(self.lengths > 0, self.lengths, 1.0)[:, None]
        self.planes = tuple(planes)
        self._core_busy = core_busy
        """True while another process holds one of the two cores (the pipeline's order worker, searching)."""
        self._build_voxels()

    @property
    def threads(self) -> int:
        """Threads a large query runs on: one while the other core is busy, else two."""
        return 1 if self._core_busy is not None and self._core_busy() else 2

    def _build_voxels(self) -> None:
        """Voxel -> cylinders within PAD_M; oblique cylinders are cut into short chunks so each gets a tight box.

        Distances are always measured to the whole cylinder (a chunk's cut faces are
        not surfaces).
        """
        self.origin = np.zeros(3)
        self.dims = np.ones(3, dtype=np.int64)
        self.keys: np.ndarray = np.zeros(0, dtype=np.int64)
        self.offsets = np.zeros(1, dtype=np.int64)
        self.cyl_ids = np.zeros(0, dtype=np.int64)
        if len(self.radii) == 0:
            self._build_tables()
            return
        length = np.linalg.norm(self.ends - self.starts, axis=1)
        # An axis-aligned cylinder's box is tight whatever its length; only oblique ones are cut into chunks.
        axis_share = np.abs(self.ends - self.starts).max(axis=1) / np.where(length > 0, length, 1.0)
        n_chunks = np.where(axis_share > 1 - 1e-9, 1, np.maximum(1, np.ceil(length / self.CHUNK_M).astype(np.int64)))
        parent = np.repeat(np.arange(len(self.radii)), n_chunks)
        k = np.arange(int(n_chunks.sum())) - np.repeat(np.cumsum(n_chunks) - n_chunks, n_chunks)
        f0 = (k / n_chunks[parent])[:, None]
        f1 = ((k + 1) / n_chunks[parent])[:, None]
        c0 = self.starts[parent] + f0 * (self.ends[parent] - self.starts[parent])
        c1 = self.starts[parent] + f1 * (self.ends[parent] - self.starts[parent])
        grow = (self.radii[parent] + self.PAD_M)[:, None]
        lo = np.minimum(c0, c1) - grow
        hi = np.maximum(c0, c1) + grow
        self.origin = lo.min(axis=0) - self.VOXEL_M
        i_lo = np.floor((lo - self.origin) / self.VOXEL_M).astype(np.int64)
        i_hi = np.floor((hi - self.origin) / self.VOXEL_M).astype(np.int64)
        self.dims = i_hi.max(axis=0) + 2
        spans = i_hi - i_lo + 1
        counts = spans.prod(axis=1)
        n_cyl = len(self.radii)
        # Each chunk's voxel box enumerated without a Python loop over chunks, in batches of
        # about BUILD_BATCH voxels so the temporaries are reused rather than mapped fresh.
        pairs = np.empty(int(counts.sum()), dtype=np.int64)  # voxel key * n_cyl + cylinder
        stops = np.cumsum(counts)
        cuts = np.unique(np.r_[0, np.searchsorted(stops, np.arange(self.BUILD_BATCH, stops[-1], self.BUILD_BATCH)), len(counts)])
        for c0, c1 in zip(cuts[:-1].tolist(), cuts[1:].tolist(), strict=True):
            cnt = counts[c0:c1]
            chunk = np.repeat(np.arange(c0, c1), cnt)
            local = np.arange(len(chunk)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            sy, sz = spans[chunk, 1], spans[chunk, 2]
            ix = i_lo[chunk, 0] + local // (sy * sz)
            iy = i_lo[chunk, 1] + (local // sz) % sy
            iz = i_lo[chunk, 2] + local % sz
            first_pair = int(stops[c0] - counts[c0])
            pairs[first_pair : first_pair + len(chunk)] = ((ix * self.dims[1] + iy) * self.dims[2] + iz) * n_cyl + parent[chunk]
        pairs.sort()  # one 1-D sort instead of a 2-D unique
        fresh = np.empty(len(pairs), dtype=bool)
        fresh[0] = True
        np.not_equal(pairs[1:], pairs[:-1], out=fresh[1:])
        pairs = pairs[fresh]
        # ufuncs with an int32 output work in small buffers: no int64 temporary the size of pairs.
        self.cyl_ids = np.empty(len(pairs), dtype=np.int32)
        np.remainder(pairs, n_cyl, out=self.cyl_ids, casting="unsafe")
        key_type = np.int32 if int(self.dims.prod()) < 2**31 else np.int64
        voxel = np.empty(len(pairs), dtype=key_type)
        np.floor_divide(pairs, n_cyl, out=voxel, casting="unsafe")
        del pairs
        first = np.flatnonzero(np.r_[True, voxel[1:] != voxel[:-1]])
        self.keys = voxel[first]
        self.offsets = np.r_[first, len(voxel)].astype(np.int64)
        self._build_tables()

    BUILD_BATCH = 262_144
    """Voxels enumerated per batch while the index is built (see ``_build_voxels``)."""

    BRICK = 4
    """Voxels per brick edge: a dense table of bricks, and a dense 4x4x4 table in each occupied brick.

    The compiled lookup (``planner/_clearance.c``) splits voxel indices with shifts, so this is fixed at 4.
    """

    def _build_tables(self) -> None:
        """Two-level lookup from voxel to its slot in ``keys``: O(1) per point instead of a binary search.

        A dense table over the whole grid would not fit (10^8 voxels for a large
        plant); a dense table of bricks fits, and only occupied bricks get their own
        table of 64 voxels.
        """
        b = self.BRICK
        self.brick_dims = (self.dims + b - 1) // b

        def split(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """Brick number and voxel-in-brick number ``(K,)`` of voxel keys ``(K,)``."""
            k = keys.astype(np.int64)
            ix, iy, iz = k // (self.dims[1] * self.dims[2]), (k // self.dims[2]) % self.dims[1], k % self.dims[2]
            brick = ((ix // b) * self.brick_dims[1] + iy // b) * self.brick_dims[2] + iz // b
            return brick, ((ix % b) * b + iy % b) * b + iz % b

        # Two passes over the keys in batches: mark the occupied bricks and number them in
        # grid order (a cumulative sum, not a sort), then fill each one's table.
        batches = range(0, len(self.keys), self.BUILD_BATCH)
        occupied = np.zeros(int(self.brick_dims.prod()), dtype=bool)
        for i in batches:
            occupied[split(self.keys[i : i + self.BUILD_BATCH])[0]] = True
        self.brick_table = np.cumsum(occupied, dtype=np.int32) - 1
        self.brick_table[~occupied] = -1
        self.voxel_table = np.full((int(occupied.sum()), b**3), -1, dtype=np.int32)
        for i in batches:
            brick, local = split(self.keys[i : i + self.BUILD_BATCH])
            self.voxel_table[self.brick_table[brick], local] = np.arange(i, i + len(brick), dtype=np.int32)
        # The compiled lookup holds these arrays (and checked them): they are not changed after this.
        self._voxels = _clearance.VoxelIndex(
            np.ascontiguousarray(self.origin, dtype=np.float64),
            self.VOXEL_M,
            np.ascontiguousarray(self.dims, dtype=np.int64),
            np.ascontiguousarray(self.brick_dims, dtype=np.int64),
            self.brick_table,
            self.voxel_table,
            np.ascontiguousarray(self.offsets, dtype=np.int64),
            np.ascontiguousarray(self.cyl_ids, dtype=np.int32),
            np.ascontiguousarray(self.starts, dtype=np.float64),
            np.ascontiguousarray(self.axes, dtype=np.float64),
            np.ascontiguousarray(self.lengths, dtype=np.float64),
            np.ascontiguousarray(self.radii, dtype=np.float64),
        )

    BLOCK = 32_768
    """Points per block: big arrays are cut so temporaries stay small, and blocks run on two threads.

    Small enough that a block's temporaries (a few MB) are reused from the heap: arrays
    of tens of MB are mapped fresh from the kernel on every call, and the page faults
    cost more than the distances (measured: 262,144 points per block took 1.4x the time).
    """

    def clearance_m(self, points_m: FloatArray, limit_m: float | None = None) -> FloatArray:
        """Distance ``(N,)`` from each point to the nearest solid or mounting plane, capped at ``limit_m`` (<= PAD_M).

        Negative inside a solid or behind a plane.
        """
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        return _in_blocks(len(pts), self.BLOCK, lambda i: self._clearance_block(pts[i : i + self.BLOCK], limit_m), self.threads)

    def _clearance_block(self, pts: FloatArray, limit_m: float | None) -> FloatArray:
        """:meth:`clearance_m` of one block: the cap and the planes here, the cylinders in the compiled loop
        (``planner/_clearance.c``: each point's voxel, then its signed distance to every cylinder the voxel
        lists, negative inside; the radial distance from |rel|^2 - t^2, below 1e-7 m off for metre-long pipes)."""
        limit = self.PAD_M if limit_m is None else min(limit_m, self.PAD_M)
        out = np.full(len(pts), limit)
        for plane in self.planes:
            out = np.minimum(out, plane.signed_distance_m(pts))
        if len(self.keys) == 0 or len(pts) == 0:
            return out
        self._voxels.clearance(np.ascontiguousarray(pts, dtype=np.float64), out)
        return out

    POSE_BLOCK = 2_048
    """Poses per block in rod queries: each block's sphere centres are built and measured while they are in cache (see BLOCK)."""

    def _sphere_gaps_m(self, t: FloatArray, d: FloatArray, offsets: FloatArray, radii: FloatArray) -> FloatArray:
        """Gap ``(P, S)`` of each sphere of a chain (``offsets``/``radii`` ``(S,)``) along one block of P poses."""
        centres = t[:, None, :] + offsets[None, :, None] * d[:, None, :]
        return self._clearance_block(centres.reshape(-1, 3), None).reshape(len(t), -1) - radii[None, :]

    def rod_clearance_m(self, tips_m: FloatArray, handle_dirs: FloatArray, probe: ProbeBody) -> FloatArray:
        """Smallest gap ``(P,)`` between the probe rod and any solid or plane, for P poses.

        ``tips_m`` ``(P, 3)``; ``handle_dirs`` ``(P, 3)`` unit vectors from the tip toward
        the handle (the opposite of where the probe points). Capped at ``PAD_M - radius``.
        The first sphere only touches the tip's centre, so the rim of the flat end face is
        checked as points (a surface beside the tip would otherwise go unseen by 0.4 radii).
        """
        tips = np.asarray(tips_m, dtype=np.float64).reshape(-1, 3)
        dirs = np.asarray(handle_dirs, dtype=np.float64).reshape(-1, 3)
        offsets, radii = probe.sample_offsets_m(), probe.sample_radii_m()

        def block(i: int) -> FloatArray:
            t, d = tips[i : i + self.POSE_BLOCK], dirs[i : i + self.POSE_BLOCK]
            gap = self._sphere_gaps_m(t, d, offsets, radii).min(axis=1, initial=np.inf)
            rim = tip_rim_points(t, d, probe, probe.RIM_POINTS)
            return np.minimum(gap, self._clearance_block(rim.reshape(-1, 3), None).reshape(len(t), -1).min(axis=1))

        return _in_blocks(len(tips), self.POSE_BLOCK, block, self.threads)

    def rod_collides(self, tips_m: FloatArray, handle_dirs: FloatArray, probe: ProbeBody) -> np.ndarray:
        """Boolean ``(P,)``: the rod at these poses comes closer than ``probe.clearance_m`` to a solid or plane.

        The same answer as ``rod_clearance_m(...) < probe.clearance_m``, found in two
        phases: the sparser covering chain of :meth:`ProbeBody.broad_chain_m` (14 spheres
        against the exact 33 and 8 rim points for the default probe) clears most poses
        (transits, or the handle far from everything) and most of the rod of the rest;
        the exact points are measured only where a broad sphere that meets them is not
        clear (:meth:`ProbeBody.broad_overlaps`), usually the few near the tip.
        """
        tips = np.asarray(tips_m, dtype=np.float64).reshape(-1, 3)
        dirs = np.asarray(handle_dirs, dtype=np.float64).reshape(-1, 3)
        offsets, radii = probe.broad_chain_m()
        if radii.max(initial=0.0) + probe.clearance_m > self.PAD_M:
            return self.rod_clearance_m(tips, dirs, probe) < probe.clearance_m  # broad spheres beyond exact range
        overlaps = probe.broad_overlaps()
        e_off, e_rad = probe.sample_offsets_m(), probe.sample_radii_m()
        n_sph = len(e_off)

        def block(i: int) -> np.ndarray:
            t, d = tips[i : i + self.POSE_BLOCK], dirs[i : i + self.POSE_BLOCK]
            unsure_sphere = self._sphere_gaps_m(t, d, offsets, radii) < probe.clearance_m
            hit = np.zeros(len(t), dtype=bool)
            unsure = np.flatnonzero(unsure_sphere.any(axis=1))
            if len(unsure) == 0:
                return hit
            rows, cols = np.nonzero(unsure_sphere[unsure] @ overlaps)  # boolean matmul: any overlap; sorted by pose
            tu, du = t[unsure], d[unsure]
            on_rod = cols < n_sph
            pts = np.empty((len(rows), 3))
            pts[on_rod] = tu[rows[on_rod]] + e_off[cols[on_rod], None] * du[rows[on_rod]]
            if not on_rod.all():
                pts[~on_rod] = tip_rim_points(tu, du, probe, probe.RIM_POINTS)[rows[~on_rod], cols[~on_rod] - n_sph]
            gap_exact = self._clearance_block(pts, None) - np.where(on_rod, e_rad[np.minimum(cols, n_sph - 1)], 0.0)
            hit[unsure[rows[gap_exact < probe.clearance_m]]] = True
            return hit

        return _in_blocks(len(tips), self.POSE_BLOCK, block, self.threads).astype(bool)


def _in_blocks(n: int, size: int, block: Callable[[int], FloatArray], threads: int = 2) -> FloatArray:
    """``block(i)`` for the blocks starting at ``0, size, 2*size, ... < n``, concatenated; on ``threads`` threads if more than one.

    numpy releases the GIL in the heavy kernels, so two threads use both cores.
    """
    starts = range(0, n, size)
    if len(starts) <= 1:
        return block(0) if n else np.zeros(0)
    if threads <= 1:
        return np.concatenate([block(i) for i in starts])
    with ThreadPoolExecutor(max_workers=threads) as pool:
        return np.concatenate(list(pool.map(block, starts)))

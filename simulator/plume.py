"""Near-field plume of one leak as a chain of Gaussian puffs (an engineering model, calibrated).

The regime is laminar (Re ≈ 1–134, DESIGN §4), outside turbulent-jet correlations,
so the model is kinematic and calibrated rather than derived:

1. The orifice is split into sub-sources (hole: 1; slit: 3 along its length;
   gap: 6 round the sealing circle, with the uneven share ``1 + e cos ψ`` round
   the dominant direction).
2. Each sub-source's plume centre leaves along its outflow direction and bends
   toward world up over the momentum length ``L_j = c_j d Fr`` (real densities).
   Across gravity it is pulled toward a nearby surface (wall attachment: the gas
   clings to and rises along a vertical pipe and wraps round a horizontal one).
   The component body is an obstacle: the centre is pushed out of every body
   cylinder and slides round it; a plume blocked from below (a downward leak
   under a horizontal pipe) splits into two halves that pass on either side.
3. Along the path, puffs are laid ~1.6 widths apart; each carries the H2 volume
   ``q Δs / w`` it holds (flux q, transport speed w: the jet's decaying exit speed
   plus the buoyant rise speed), so the chain of puffs is a plume of flux q.
4. The probe's aspiration widens each puff by the capture radius
   ``r_a = sqrt(Q / (4 π u_c))`` in quadrature (mass conserved: wider and lower,
   the detectable field of a high-flow probe), and caps the sample at the
   fully captured leak, ``q / Q``.
5. Source widths: a momentum-free (wall) branch starts in the source cloud, whose
   thickness across the wall grows with its flux (the lazy source cloud); a jet
   branch starts there only while it is slow, and at the nozzle's width once it
   is a directed jet (``jet_pool_froude``). Only slow gas wraps round a vertical
   pipe: the wrap is weighted by the momentum share a puff has lost.
6. The inlet draws from the half-space it faces: a probe whose axis is tilted
   more than ``a0`` (≈ 64°) off the inward surface normal reads less, by
   ``k (cos a0 - cos a)`` (paper Sec. res:static:angle: ≈ 10 % at 75°, 25 % at 90°).

Everything here is per leak and done once; evaluating the field is in :mod:`simulator.fields`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import erf as _erf

from rules.froude import froude_number_from_velocity
from simulator.bodies import Cylinder, stack_cylinders
from simulator.calibration import FieldParams, tilt_law
from simulator.leaks import Leak, orifice_area_m2, orifice_length_m
from simulator.sensor import SensorProfile
from sniffpath.conventions import UP_WORLD, FloatArray, any_perpendicular, m3_s_from_mln_min

PUFF_SPACING_SIGMAS = 1.6
"""Puffs this many widths apart sum to a smooth tube (ripple < 0.1 %)."""
SUBSTEPS_PER_PUFF = 4
GAP_SUBSOURCES = 6
SLIT_SUBSOURCES = 3
COANDA_EXPONENT = 4
"""Steepness of the wall-attached share's fall with the Froude number (buoyancy-dominated -> directed jet)."""


@dataclass(frozen=True)
class Puffs:
    """A leak's plume as seen by one sensor: ``P`` Gaussian puffs in the world frame.

    ``centres_world_m`` (P, 3); ``sigma_m`` (P,) widths including the aspiration;
    ``amplitude_ppm`` (P,) the peak concentration of each puff; ``intensity`` (P,)
    the fluctuation log-amplitude of each puff; ``cap_ppm`` the sample cap (q/Q);
    ``local_*`` the cylinder that shadows the field (the body part at the leak);
    ``capture_radius_m`` the aspiration radius (also how far ahead of the tip the probe samples).
    """

    centres_world_m: FloatArray
    sigma_m: FloatArray
    amplitude_ppm: FloatArray
    intensity: FloatArray
    cap_ppm: float
    local_point_m: FloatArray
    local_axis: FloatArray
    local_radius_m: float
    capture_radius_m: float
    origin_world_m: FloatArray
    body_starts_m: FloatArray
    body_ends_m: FloatArray
    body_radii_m: FloatArray
    sigma_normal_m: FloatArray | None = None
    """(P,) width across the wall of wall-attached puffs (incl. aspiration); None: isotropic."""
    attached: np.ndarray | None = None
    """(P,) bool: the puff lies in the wall layer (anisotropic, measured in the local cylinder's coordinates)."""
    sample_offset_m: float | None = None
    """How far ahead of the tip, along the probe axis, the probe samples; None: ``capture_radius_m``."""
    sigma_azimuth_m: FloatArray | None = None
    """(P,) width round the local cylinder (arc) of wall-attached puffs, incl. aspiration; None: ``sigma_m``."""
    tilt_onset_cos: float = 1.0
    """Tilt capture (:func:`simulator.calibration.tilt_law`): cos of the tilt angle beyond which the reading falls."""
    tilt_slope: float = 0.0
    """Tilt capture: loss per unit of ``cos a0 - cos a``; 0: the probe's orientation does not change the capture."""

    @property
    def reach_m(self) -> float:
        """Distance from the leak beyond which every puff is below 1e-3 of its peak (3.7 sigma)."""
        return float(np.max(np.linalg.norm(self.centres_world_m - self.origin_world_m, axis=1) + 3.7 * self.sigma_m))


def erf_array(x: FloatArray) -> FloatArray:
    """Elementwise error function ``(N,)`` (scipy), typed."""
    return np.asarray(_erf(x), dtype=np.float64)


def capture_radius_m(sensor: SensorProfile, params: FieldParams) -> float:
    """Radius at which a point sink of the aspirated flow draws air at the capture velocity."""
    q_m3_s = float(m3_s_from_mln_min(sensor.aspirated_flow_sccm))
    return math.sqrt(q_m3_s / (4 * math.pi * params.capture_velocity_m_s)) if q_m3_s > 0 else 0.0


def _subsources(leak: Leak, params: FieldParams) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Start points (S, 3), directions (S, 3), H2 flux shares (S,), initial widths (S,)."""
    a = leak.axis_world
    n = leak.radial_outflow_world
    if leak.geometry == "hole":
        return leak.position_world_m[None], leak.outflow_world[None], np.ones(1), np.full(1, params.sigma0_m)
    if leak.geometry == "slit":
        k = SLIT_SUBSOURCES
        offs = (np.arange(k) - (k - 1) / 2) * (leak.slit_length_m / k)
        pts = leak.position_world_m + offs[:, None] * a
        sig = max(params.sigma0_m, leak.slit_length_m / (2 * k))
        return pts, np.tile(leak.outflow_world, (k, 1)), np.full(k, 1 / k), np.full(k, sig)
    assert leak.radius_m is not None
    k = GAP_SUBSOURCES
    if abs(float(np.dot(n, a))) > 0.99:
        n = any_perpendicular(a)
    t = np.cross(a, n)
    psi = 2 * math.pi * np.arange(k) / k
    radial = np.cos(psi)[:, None] * n + np.sin(psi)[:, None] * t
    share = 1.0 + params.gap_unevenness * np.cos(psi)
    share = np.maximum(share, 0.0)
    share /= share.sum()
    pts = leak.position_world_m + leak.radius_m * radial
    return pts, radial, share, np.full(k, params.sigma0_m)


def _nearest_surface(
    x: FloatArray, starts: FloatArray, ends: FloatArray, radii: FloatArray, up: FloatArray = UP_WORLD
) -> tuple[FloatArray, FloatArray]:
    """Signed distance (B,) to the body (min over cylinders) and the outward unit normal (B, 3) there."""
    b = len(x)
    if len(radii) == 0:
        return np.full(b, np.inf), np.tile(up, (b, 1))
    ax = ends - starts
    length = np.linalg.norm(ax, axis=1)
    u = ax / length[:, None]
    rel = x[:, None, :] - starts[None]  # (B, C, 3)
    t = np.einsum("bcj,cj->bc", rel, u)
    radial_vec = rel - t[..., None] * u[None]
    rho = np.linalg.norm(radial_vec, axis=2)
    dr = rho - radii[None]
    dt = np.maximum(np.maximum(-t, t - length[None]), 0.0)
    inside = (dt == 0) & (dr < 0)
    sd = np.where(inside, np.maximum(dr, -np.minimum(t, length[None] - t)), np.hypot(dt, np.maximum(dr, 0.0)))
    j = np.argmin(sd, axis=1)
    rows = np.arange(b)
    sd_min = sd[rows, j]
    rv = radial_vec[rows, j]
    rn = rho[rows, j]
    normal = np.where(rn[:, None] > 1e-9, rv / np.maximum(rn, 1e-12)[:, None], any_perpendicular(u[j[0]])[None])
    # Past an end cap (or nearer to it inside), the way out is along the axis.
    tt, ll = t[rows, j], length[j]
    cap_out = np.where(tt < 0.5 * ll, -1.0, 1.0)[:, None] * u[j]
    use_cap = (dt[rows, j] > 0) & (dr[rows, j] < 0) | (inside[rows, j] & (np.minimum(tt, ll - tt) < -dr[rows, j]))
    normal = np.where(use_cap[:, None], cap_out, normal)
    return sd_min, normal


def _local_cylinder(leak: Leak, ref_point: FloatArray) -> tuple[FloatArray, FloatArray, float]:
    """The body cylinder that shadows the field: the largest one within 1 mm of the orifice."""
    if not leak.body:
        return leak.position_world_m - 1e-3 * leak.radial_outflow_world, leak.axis_world, 0.0
    best: Cylinder | None = None
    best_key = (math.inf, 0.0)
    starts, ends, radii = stack_cylinders(leak.body)
    for i, cyl in enumerate(leak.body):
        sd, _ = _nearest_surface(ref_point[None], starts[i : i + 1], ends[i : i + 1], radii[i : i + 1])
        key = (0.0 if abs(sd[0]) < 1e-3 else abs(float(sd[0])), -cyl.radius_m)
        if key < best_key:
            best, best_key = cyl, key
    assert best is not None
    return np.asarray(best.start_m, dtype=np.float64), best.axis, float(best.radius_m)


def build_puffs(leak: Leak, sensor: SensorProfile, params: FieldParams, up_world: FloatArray = UP_WORLD) -> Puffs:
    """Trace the leak's plume and lay its puffs (see the module docstring); ``up_world`` (3,) is against gravity."""
    q_h2_m3_s = float(m3_s_from_mln_min(leak.rate_mln_min)) * 0.05
    starts, dirs, share, sig_init = _subsources(leak, params)
    u_exit = float(m3_s_from_mln_min(leak.rate_mln_min)) / orifice_area_m2(leak)
    d_noz = orifice_length_m(leak)
    fr = froude_number_from_velocity(u_exit, d_noz) if u_exit > 0 else 0.0
    l_jet = max(params.jet_length_coeff * d_noz * fr, 1e-4)
    body_s, body_e, body_r = stack_cylinders(leak.body)

    # Branches: a sub-source whose rise is blocked head-on from below splits in two halves. With wall
    # attachment (coanda_froude > 0) each branch also sends a share along the surface without jet momentum.
    up = np.asarray(up_world, dtype=np.float64)
    wall_share = 1.0 / (1.0 + (fr / params.coanda_froude) ** COANDA_EXPONENT) if params.coanda_froude > 0 else 0.0
    br_start, br_dir, br_share, br_sig, br_bias, br_wall = [], [], [], [], [], []

    def add(start: FloatArray, d: FloatArray, sh: float, sg: float, b: FloatArray, tangent: FloatArray) -> None:
        for wall, frac, direction in ((False, 1.0 - wall_share, d), (True, wall_share, tangent)):
            if frac > 0.0:
                br_start.append(start)
                br_dir.append(direction)
                br_share.append(sh * frac)
                br_sig.append(sg)
                br_bias.append(b)
                br_wall.append(wall)

    for i in range(len(starts)):
        side = np.cross(leak.axis_world, dirs[i])
        side_norm = float(np.linalg.norm(side))
        side = side / side_norm if side_norm > 1e-9 else any_perpendicular(dirs[i])
        up_tan = up - float(np.dot(up, dirs[i])) * dirs[i]
        up_tan_norm = float(np.linalg.norm(up_tan))
        tangent = up_tan / up_tan_norm if up_tan_norm > 0.1 else dirs[i]
        blocked_below = float(np.dot(dirs[i], up)) < -0.5 and abs(float(np.dot(up_tan, side))) < 0.1
        if blocked_below:
            for sgn in (1.0, -1.0):
                add(starts[i], dirs[i], 0.5 * share[i], sig_init[i], sgn * side, sgn * side)
        else:
            b = np.sign(float(np.dot(up_tan, side)) or 1.0) * side
            add(starts[i], dirs[i], share[i], sig_init[i], b, tangent)
    x = np.array(br_start, dtype=np.float64)
    d0 = np.array(br_dir, dtype=np.float64)
    shares = np.array(br_share, dtype=np.float64)
    sig_start = np.array(br_sig, dtype=np.float64)
    bias = np.array(br_bias, dtype=np.float64)
    if params.jet_pool_froude > 0:
        # A directed jet has left the orifice before it stalls and pools: it starts at the nozzle's width.
        pool = 1.0 / (1.0 + (fr / params.jet_pool_froude) ** COANDA_EXPONENT)
        sig_start = np.where(np.array(br_wall), sig_start, 0.5 * d_noz + (sig_start - 0.5 * d_noz) * pool)
    # The lazy source cloud: the momentum-free (wall) outflow, diluted by the air it entrains at the orifice, leaves
    # through a cloud rising at w, so the cloud is thicker across the wall the larger its flux.
    q_branch = float(m3_s_from_mln_min(leak.rate_mln_min)) * shares
    lazy2 = np.where(np.array(br_wall), params.lazy_cloud * q_branch / (2 * math.pi * params.rise_speed_m_s), 0.0)
    l_b = np.where(np.array(br_wall), 1e-4, l_jet)  # wall branches carry no jet momentum
    u_b = np.where(np.array(br_wall), 0.0, u_exit)
    nb = len(x)

    # Start just outside the body.
    sd, normal = _nearest_surface(x, body_s, body_e, body_r)
    x = x + np.maximum(params.clearance_factor * sig_start - sd, 0.0)[:, None] * normal

    def normal_width(s: FloatArray) -> FloatArray:
        # Wall layer: the source cloud collapses over wall_layer_length_m to a layer of
        # constant thickness (a buoyant wall plume thins as it accelerates), while it
        # keeps spreading along the wall (sigma_t), round the pipe and up it. Across the wall the source cloud
        # of a wall branch is thickened by its own (diluted) volume flux: the lazy source cloud.
        sig_t = sig_start + params.spread * s
        lay = np.minimum(params.wall_layer_m + params.wall_layer_spread * s, sig_t)  # the layer entrains and thickens
        cloud = np.sqrt(sig_t**2 + lazy2)
        return np.asarray(lay + (cloud - lay) * np.exp(-s / params.wall_layer_length_m), dtype=np.float64)

    centres, sigmas, sigmas_n, volumes, attached, path_s = [], [], [], [], [], []
    momentum: list[np.ndarray] = []
    is_wall = np.array(br_wall)
    s = np.zeros(nb)
    d_prev = d0.copy()
    while True:
        sigma = sig_start + params.spread * s
        sigma_n = normal_width(s)
        if np.all(s >= params.max_path_m):
            break
        ds_puff = PUFF_SPACING_SIGMAS * sigma
        m = np.exp(-s / l_b)
        speed = params.rise_speed_m_s + u_b * m * d_noz / (d_noz + s)
        sd, normal = _nearest_surface(x, body_s, body_e, body_r)
        centres.append(x.copy())
        sigmas.append(sigma.copy())
        sigmas_n.append(sigma_n.copy())
        volumes.append(q_h2_m3_s * shares * ds_puff / speed)
        attached.append(sd < (params.clearance_factor + 1.0) * sigma_n + 1e-4)
        path_s.append(s.copy())
        momentum.append(np.where(is_wall, 0.0, m))
        # Advance one puff spacing in substeps, bending, clinging and sliding round the body.
        ds = ds_puff / SUBSTEPS_PER_PUFF
        for _ in range(SUBSTEPS_PER_PUFF):
            m = np.exp(-s / l_b)
            sd, normal = _nearest_surface(x, body_s, body_e, body_r)
            toward = -normal - np.einsum("bj,j->b", -normal, up)[:, None] * up  # across gravity only
            pull = params.cling_strength * (1 - m) * np.exp(-np.maximum(sd, 0.0) / params.cling_length_m)
            d = m[:, None] * d0 + (1 - m)[:, None] * up + pull[:, None] * toward
            clear = params.clearance_factor * normal_width(s)
            # Approach a surface no closer than the clearance; slide along it from there.
            inward = np.maximum(-np.einsum("bj,bj->b", d, normal) * ds, 0.0)
            excess = np.maximum(inward - np.maximum(sd - clear, 0.0), 0.0) / ds
            d = d + excess[:, None] * normal
            dn = np.linalg.norm(d, axis=1)
            stuck = dn < 0.3 * np.maximum(np.linalg.norm(d_prev, axis=1), 1e-9)
            d = np.where(stuck[:, None], d + 0.6 * bias, d)
            d = d / np.maximum(np.linalg.norm(d, axis=1), 1e-12)[:, None]
            d_prev = d
            x = x + ds[:, None] * d
            sd, normal = _nearest_surface(x, body_s, body_e, body_r)
            x = x + np.maximum(clear - sd, 0.0)[:, None] * normal
            s = s + ds
    c = np.concatenate(centres)
    sig = np.concatenate(sigmas)
    sig_n = np.concatenate(sigmas_n)
    vol = np.concatenate(volumes)
    att = np.concatenate(attached)
    s_puff = np.concatenate(path_s)
    jet_share = np.concatenate(momentum)  # share of its exit momentum a puff still carries

    r_a = capture_radius_m(sensor, params)
    ref = leak.position_world_m + (leak.radius_m or 0.0) * leak.radial_outflow_world
    lp, la, lr = _local_cylinder(leak, ref)
    att = att & (lr > 0)
    sig_eff = np.sqrt(sig**2 + r_a**2)
    sig_n_eff = np.where(att, np.sqrt(sig_n**2 + r_a**2), sig_eff)
    # The wrap: near the orifice the slow, wall-attached gas spreads round the pipe (wider in azimuth than along
    # it) before the rising layer narrows to its own spread; it decays over wrap_length_m of plume path. Only
    # round a vertical axis is the way round level: round a horizontal pipe it would run down against buoyancy
    # (there the attached gas rises round the pipe as the plume path already traces), so it scales with |axis . up|.
    level = abs(float(np.dot(la, up)))
    # Only slow gas wraps: a jet that passes near the wall is carried on, not spread round it, until its momentum
    # has decayed (the wall branch has none).
    wrap = params.wrap_m * level * np.exp(-s_puff / max(params.wrap_length_m, 1e-6)) * (1.0 - jet_share)
    sig_az_eff = np.where(att, np.sqrt(sig**2 + wrap**2 + r_a**2), sig_eff)
    amp_ppm = 1e6 * vol / ((2 * math.pi) ** 1.5 * sig_eff * sig_az_eff * sig_n_eff)
    if att.any():
        # Mass conserved round the pipe: the azimuthal Gaussian lives on a circle (arc ±pi rho), not a line.
        rel = c[att] - lp
        rho_k = np.linalg.norm(rel - np.outer(rel @ la, la), axis=1)
        amp_ppm[att] /= erf_array(math.pi * rho_k / (math.sqrt(2.0) * sig_az_eff[att]))
    inten = np.where(att, params.intensity_attached, params.intensity_free)
    q_sample = float(m3_s_from_mln_min(sensor.aspirated_flow_sccm))
    cap = 1e6 * q_h2_m3_s / q_sample if q_sample > 0 else math.inf
    tilt_cos, tilt_k = tilt_law(params.tilt_loss_75deg, params.tilt_loss_90deg)
    return Puffs(
        c, sig_eff, amp_ppm, inten, cap, lp, la, lr, r_a, leak.position_world_m.copy(), body_s, body_e, body_r,
        sig_n_eff, att, params.sample_offset_fraction * r_a, sig_az_eff, tilt_cos, tilt_k,
    )  # fmt: skip

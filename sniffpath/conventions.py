"""The one place where SniffPath's units, frames, quaternion order and tolerances live.

Units
    SI inside the code, as ROS REP 103: metres, seconds, radians, m/s. Files that
    people write (layouts, catalogues) declare ``units`` ("mm" by default, "m"
    allowed) and are converted once, at load time, by :func:`m_from_length`.
    Concentrations are ppm H2 by volume. Leak rates are mln/min of forming gas
    (5 vol% H2 in N2); the H2 flow is :data:`H2_FRACTION_FORMING_GAS` of it.

World frame
    Right-handed, +z up, gravity along -z (:data:`UP_WORLD`, :data:`GRAVITY_WORLD_M_S2`).

Probe frame
    Origin at the sniffer tip; +z is the direction the probe points, from handle to
    tip, i.e. toward the surface it samples (:data:`PROBE_AXIS_PROBE`). A pose maps
    ``p_world = R_world_probe @ p_probe + t_world_probe``.

Component frame
    A fitting's main (tube) axis is its local +x; at roll 0 its local +z is as close
    to world up as the axis allows (:func:`R_world_component_from_axis_roll`).

Quaternions
    ``wxyz`` (scalar first, viser's order) everywhere inside. Exports that need
    ``xyzw`` (ROS, glTF) convert with :func:`quat_xyzw_from_wxyz` and say so.
    Consecutive quaternions of a pose list are kept in one hemisphere
    (:func:`quats_in_one_hemisphere`).

Names carry frames (``T_world_component``, ``R_world_probe``) and converters are
named ``<target>_from_<source>``. Array shapes are given in docstrings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

# --- units -----------------------------------------------------------------------

M_PER_UNIT: Final[dict[str, float]] = {"mm": 1e-3, "m": 1.0}
"""Metres per length unit accepted in files."""

DEFAULT_FILE_UNITS: Final = "mm"

H2_FRACTION_FORMING_GAS: Final = 0.05
"""Volume fraction of H2 in forming gas (5 vol% H2 in N2)."""

PPM_PER_FRACTION: Final = 1e6

GRAVITY_M_S2: Final = 9.80665
UP_WORLD: Final = np.array([0.0, 0.0, 1.0])
GRAVITY_WORLD_M_S2: Final = -GRAVITY_M_S2 * UP_WORLD
PROBE_AXIS_PROBE: Final = np.array([0.0, 0.0, 1.0])
"""The direction the probe points, in its own frame."""


def m_from_length(value: ArrayLike, units: str) -> FloatArray:
    """Convert a length (any shape) given in ``units`` ("mm" or "m") to metres."""
    try:
        scale = M_PER_UNIT[units]
    except KeyError:
        known = ", ".join(sorted(M_PER_UNIT))
        raise ValueError(f"unknown length unit {units!r}; known: {known}") from None
    return np.asarray(value, dtype=np.float64) * scale


def length_from_m(value_m: ArrayLike, units: str) -> FloatArray:
    """Convert metres (any shape) to ``units`` ("mm" or "m"); inverse of :func:`m_from_length`."""
    if units not in M_PER_UNIT:
        known = ", ".join(sorted(M_PER_UNIT))
        raise ValueError(f"unknown length unit {units!r}; known: {known}")
    return np.asarray(value_m, dtype=np.float64) / M_PER_UNIT[units]


def m_s_from_mm_s(speed_mm_s: ArrayLike) -> FloatArray:
    return np.asarray(speed_mm_s, dtype=np.float64) * 1e-3


def mm_s_from_m_s(speed_m_s: ArrayLike) -> FloatArray:
    return np.asarray(speed_m_s, dtype=np.float64) * 1e3


def rad_from_deg(angle_deg: ArrayLike) -> FloatArray:
    return np.deg2rad(np.asarray(angle_deg, dtype=np.float64))


def deg_from_rad(angle_rad: ArrayLike) -> FloatArray:
    return np.rad2deg(np.asarray(angle_rad, dtype=np.float64))


def h2_mln_min_from_forming_gas_mln_min(rate_mln_min: ArrayLike) -> FloatArray:
    """H2 flow contained in a forming-gas flow (both mln/min)."""
    return np.asarray(rate_mln_min, dtype=np.float64) * H2_FRACTION_FORMING_GAS


def m3_s_from_mln_min(rate_mln_min: ArrayLike) -> FloatArray:
    """Standard volume flow: mln/min (= sccm) to m^3/s."""
    return np.asarray(rate_mln_min, dtype=np.float64) * 1e-6 / 60.0


def mln_min_from_m3_s(rate_m3_s: ArrayLike) -> FloatArray:
    return np.asarray(rate_m3_s, dtype=np.float64) * 60.0 / 1e-6


# --- tolerances --------------------------------------------------------------------


@dataclass(frozen=True)
class Tolerances:
    """Every numerical tolerance of the product, in one place.

    ``unit_norm_input`` is how far from 1 the norm of a direction or quaternion
    written in a file may be before it is refused (four-digit values like 0.7071
    must pass); accepted values are then normalised exactly.
    """

    length_m: float = 1e-9
    """Lengths below this are zero (coincident points, zero-length segments)."""
    unit_norm_input: float = 1e-3
    unit_norm_internal: float = 1e-9
    horizontal_deg: float = 5.0
    """A segment or axis within this angle of the horizontal plane is horizontal."""
    vertical_deg: float = 5.0
    """A segment or axis within this angle of world up is vertical."""
    doubled_back_deg: float = 179.0
    """Consecutive polyline segments turning by more than this double back."""
    pose_position_m: float = 1e-6
    """Exports read back must agree with the plan within this distance."""
    pose_angle_rad: float = 1e-6


TOL: Final = Tolerances()


# --- checks ----------------------------------------------------------------------


def check_vector3(v: ArrayLike, name: str = "vector") -> FloatArray:
    """Return ``v`` as a finite ``(3,) float64`` array or raise ValueError saying what came."""
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (3,):
        raise ValueError(f"Expected {name} with shape (3,), got array of shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Expected finite {name}, got {a.tolist()}")
    return a


def check_unit_vector(v: ArrayLike, name: str = "direction", tol: float | None = None) -> FloatArray:
    """Return the exactly normalised ``(3,)`` vector; refuse zero or non-unit input."""
    a = check_vector3(v, name)
    tol = TOL.unit_norm_input if tol is None else tol
    norm = float(np.linalg.norm(a))
    if norm < TOL.length_m:
        raise ValueError(f"Expected a unit {name}, got the zero vector")
    if abs(norm - 1.0) > tol:
        raise ValueError(f"Expected a unit {name} (norm 1 ± {tol:g}), got norm {norm:.4g}")
    # Leave a vector that is unit to rounding as it is, so normalising is idempotent
    # (values stored and read back must compare equal).
    return a if abs(norm - 1.0) <= 4 * np.finfo(np.float64).eps else a / norm


def check_quaternion_wxyz(q: ArrayLike, tol: float | None = None) -> FloatArray:
    """Return the exactly normalised ``(4,)`` wxyz quaternion; refuse wrong shape or norm."""
    a = np.asarray(q, dtype=np.float64)
    if a.shape != (4,):
        raise ValueError(f"Expected quaternion with shape (4,), got array of shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Expected finite quaternion, got {a.tolist()}")
    tol = TOL.unit_norm_input if tol is None else tol
    norm = float(np.linalg.norm(a))
    if abs(norm - 1.0) > tol:
        raise ValueError(f"Expected unit quaternion (norm 1 ± {tol:g}), got norm {norm:.4g}")
    return a if abs(norm - 1.0) <= 4 * np.finfo(np.float64).eps else a / norm


# --- quaternions and rotations --------------------------------------------------------


def quat_xyzw_from_wxyz(q_wxyz: ArrayLike) -> FloatArray:
    """``(..., 4)`` wxyz to ``(..., 4)`` xyzw (ROS, glTF order)."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def quat_wxyz_from_xyzw(q_xyzw: ArrayLike) -> FloatArray:
    """``(..., 4)`` xyzw to ``(..., 4)`` wxyz."""
    q = np.asarray(q_xyzw, dtype=np.float64)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def matrix_from_quat_wxyz(q_wxyz: ArrayLike) -> FloatArray:
    """Rotation matrices ``(..., 3, 3)`` from unit quaternions ``(..., 4)`` wxyz."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty((*q.shape[:-1], 3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - z * w)
    m[..., 0, 2] = 2 * (x * z + y * w)
    m[..., 1, 0] = 2 * (x * y + z * w)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - x * w)
    m[..., 2, 0] = 2 * (x * z - y * w)
    m[..., 2, 1] = 2 * (y * z + x * w)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def quat_wxyz_from_matrix(R: ArrayLike) -> FloatArray:
    """Unit quaternions ``(..., 4)`` wxyz with w >= 0 from rotation matrices ``(..., 3, 3)``.

    Uses the largest-diagonal branch (Shepperd's method) so it is stable near 180°.
    """
    m = np.asarray(R, dtype=np.float64)
    batch = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    tr = m00 + m11 + m22
    # Each branch is accurate where its pivot is largest; pick per matrix.
    cand = np.stack(
        [
            np.stack([1 + tr, m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], axis=1),
            np.stack([m[:, 2, 1] - m[:, 1, 2], 1 + m00 - m11 - m22, m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0]], axis=1),
            np.stack([m[:, 0, 2] - m[:, 2, 0], m[:, 0, 1] + m[:, 1, 0], 1 + m11 - m00 - m22, m[:, 1, 2] + m[:, 2, 1]], axis=1),
            np.stack([m[:, 1, 0] - m[:, 0, 1], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1], 1 + m22 - m00 - m11], axis=1),
        ],
        axis=1,
    )
    choice = np.argmax(np.stack([tr, m00, m11, m22], axis=1), axis=1)
    out = cand[np.arange(m.shape[0]), choice]
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out[out[:, 0] < 0] *= -1.0
    return out.reshape((*batch, 4))


def quat_wxyz_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """Unit quaternions ``(..., 4)`` wxyz from axis-angle rotation vectors ``(..., 3)`` (radians)."""
    v = np.asarray(rotvec, dtype=np.float64)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(a/2)/a -> 1/2 as a -> 0; the series keeps tiny rotations exact.
    small = angle < 1e-8
    scale = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / np.where(small, 1.0, angle))
    return np.concatenate([np.cos(half), v * scale], axis=-1)


def rotvec_from_quat_wxyz(q_wxyz: ArrayLike) -> FloatArray:
    """Axis-angle rotation vectors ``(..., 3)`` (radians, angle in [0, pi]) from quaternions ``(..., 4)``."""
    q = np.asarray(q_wxyz, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    w = np.clip(q[..., :1], -1.0, 1.0)
    xyz = q[..., 1:]
    s = np.linalg.norm(xyz, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, w)
    # angle / s -> 2 / w as s -> 0 (w -> 1 there, since w >= 0 after the flip).
    scale = np.divide(angle, s, out=np.full_like(s, 2.0), where=s >= 1e-12)
    return xyz * scale


def quat_multiply_wxyz(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a ⊗ b`` of ``(..., 4)`` wxyz quaternions (rotation b, then a)."""
    p = np.asarray(a, dtype=np.float64)
    q = np.asarray(b, dtype=np.float64)
    w1, x1, y1, z1 = np.moveaxis(p, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def quats_in_one_hemisphere(q_wxyz: ArrayLike) -> FloatArray:
    """Flip signs along an ``(N, 4)`` list so each quaternion has a non-negative dot with its predecessor.

    q and -q are the same rotation; interpolators and robot controllers take the
    long way round when consecutive signs jump.
    """
    q = np.array(q_wxyz, dtype=np.float64, copy=True)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"Expected quaternions with shape (N, 4), got array of shape {q.shape}")
    if len(q) < 2:
        return q
    # Quaternion i is flipped iff an odd number of the original neighbour dots up to it are negative.
    step = np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0, -1.0, 1.0)
    q[1:] *= np.cumprod(step)[:, None]
    return q


def T_from_R_t(R: ArrayLike, t: ArrayLike) -> FloatArray:
    """Homogeneous transform ``(4, 4)`` from a rotation ``(3, 3)`` and a translation ``(3,)``."""
    T = np.eye(4)
    T[:3, :3] = np.asarray(R, dtype=np.float64)
    T[:3, 3] = np.asarray(t, dtype=np.float64)
    return T


def transform_points(T_a_b: ArrayLike, points_b: ArrayLike) -> FloatArray:
    """Map points ``(N, 3)`` (or ``(3,)``) from frame b to frame a."""
    T = np.asarray(T_a_b, dtype=np.float64)
    p = np.asarray(points_b, dtype=np.float64)
    return p @ T[:3, :3].T + T[:3, 3]


def rotate_vectors(R_a_b: ArrayLike, vectors_b: ArrayLike) -> FloatArray:
    """Rotate direction vectors ``(N, 3)`` (or ``(3,)``) from frame b to frame a."""
    return np.asarray(vectors_b, dtype=np.float64) @ np.asarray(R_a_b, dtype=np.float64).T


def any_perpendicular(v: ArrayLike) -> FloatArray:
    """A unit vector ``(3,)`` perpendicular to the unit vector ``v``; deterministic."""
    a = np.asarray(v, dtype=np.float64)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = np.cross(a, helper)
    return p / np.linalg.norm(p)


def R_world_component_from_axis_roll(axis_world: ArrayLike, roll_rad: float) -> FloatArray:
    """Rotation ``(3, 3)`` of a component whose local +x is ``axis_world``, rolled about it.

    At roll 0 the local +z is world up projected onto the plane normal to the axis;
    for a vertical axis (world up has no such projection) it is world +x projected
    instead. A positive roll turns local +z toward local -y (right hand about +x).
    """
    x = check_unit_vector(axis_world, "axis", tol=TOL.unit_norm_input)
    ref = UP_WORLD if abs(float(np.dot(x, UP_WORLD))) < 1.0 - 1e-9 else np.array([1.0, 0.0, 0.0])
    z0 = ref - np.dot(ref, x) * x
    z0 /= np.linalg.norm(z0)
    y0 = np.cross(z0, x)
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    y = c * y0 + s * z0
    z = -s * y0 + c * z0
    return np.stack([x, y, z], axis=1)


def R_world_probe_from_direction(direction_world: ArrayLike, up_hint_world: ArrayLike | None = None) -> FloatArray:
    """Rotation ``(3, 3)`` of a probe pointing along ``direction_world`` (probe +z).

    The probe's roll about its own axis does not matter for a sniffer; it is fixed
    so that probe +x lies as close to ``up_hint_world`` (default world up, or world
    +x when the probe points vertically) as possible, which keeps consecutive poses
    from spinning.
    """
    z = check_unit_vector(direction_world, "probe direction", tol=1e-6)
    hint = UP_WORLD if up_hint_world is None else np.asarray(up_hint_world, dtype=np.float64)
    x = hint - np.dot(hint, z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0]) - z[0] * z
        if np.linalg.norm(x) < 1e-6:
            x = np.array([0.0, 1.0, 0.0]) - z[1] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def R_world_probe_from_directions(directions_world: ArrayLike) -> FloatArray:
    """Vectorised :func:`R_world_probe_from_direction` for unit directions ``(N, 3)``: rotations ``(N, 3, 3)``."""
    z = np.asarray(directions_world, dtype=np.float64).reshape(-1, 3)
    z = z / np.linalg.norm(z, axis=1, keepdims=True)
    x = UP_WORLD[None, :] - (z @ UP_WORLD)[:, None] * z
    weak = np.linalg.norm(x, axis=1) < 1e-6
    alt = np.array([1.0, 0.0, 0.0])[None, :] - z[:, :1] * z
    x = np.where(weak[:, None], alt, x)
    weak2 = np.linalg.norm(x, axis=1) < 1e-6
    alt2 = np.array([0.0, 1.0, 0.0])[None, :] - z[:, 1:2] * z
    x = np.where(weak2[:, None], alt2, x)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)

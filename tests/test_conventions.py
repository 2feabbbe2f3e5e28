"""Property tests for every conversion of sniffpath.conventions."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial.transform import Rotation

from sniffpath import conventions as cv

finite = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False, allow_infinity=False)
vec3 = arrays(np.float64, 3, elements=finite)


@st.composite
def unit_quaternions(draw: st.DrawFn) -> np.ndarray:
    q = draw(arrays(np.float64, 4, elements=st.floats(-1, 1, allow_nan=False)))
    n = np.linalg.norm(q)
    if n < 1e-3:
        q = np.array([1.0, 0.0, 0.0, 0.0])
        n = 1.0
    return q / n


@st.composite
def unit_vectors(draw: st.DrawFn) -> np.ndarray:
    v = draw(arrays(np.float64, 3, elements=st.floats(-1, 1, allow_nan=False)))
    n = np.linalg.norm(v)
    if n < 1e-3:
        return np.array([0.0, 0.0, 1.0])
    return v / n


def same_rotation(q1: np.ndarray, q2: np.ndarray, atol: float = 1e-9) -> bool:
    return bool(min(np.abs(q1 - q2).max(), np.abs(q1 + q2).max()) < atol)


@given(vec3, st.sampled_from(["mm", "m"]))
def test_length_round_trip(v: np.ndarray, units: str) -> None:
    np.testing.assert_allclose(cv.length_from_m(cv.m_from_length(v, units), units), v, rtol=1e-12, atol=1e-12)


def test_mm_is_a_thousandth_of_a_metre() -> None:
    assert cv.m_from_length(6.35, "mm") == pytest.approx(0.00635)
    assert cv.m_s_from_mm_s(20.0) == pytest.approx(0.02)
    assert cv.mm_s_from_m_s(0.03) == pytest.approx(30.0)


def test_unknown_unit_is_named() -> None:
    with pytest.raises(ValueError, match=r"unknown length unit 'inch'; known: m, mm"):
        cv.m_from_length(1.0, "inch")


@given(st.floats(min_value=0, max_value=1e5, allow_nan=False))
def test_leak_rate_conversions(rate: float) -> None:
    assert cv.h2_mln_min_from_forming_gas_mln_min(rate) == pytest.approx(0.05 * rate)
    assert cv.mln_min_from_m3_s(cv.m3_s_from_mln_min(rate)) == pytest.approx(rate)
    # 60 mln/min is one standard millilitre per second.
    assert cv.m3_s_from_mln_min(60.0) == pytest.approx(1e-6)


@given(st.floats(min_value=-720, max_value=720, allow_nan=False))
def test_angle_round_trip(a: float) -> None:
    assert cv.deg_from_rad(cv.rad_from_deg(a)) == pytest.approx(a)


@given(unit_quaternions())
def test_xyzw_round_trip_and_order(q: np.ndarray) -> None:
    xyzw = cv.quat_xyzw_from_wxyz(q)
    assert xyzw[3] == q[0] and np.all(xyzw[:3] == q[1:])
    np.testing.assert_array_equal(cv.quat_wxyz_from_xyzw(xyzw), q)


@given(unit_quaternions())
def test_matrix_round_trip_matches_scipy(q: np.ndarray) -> None:
    R = cv.matrix_from_quat_wxyz(q)
    np.testing.assert_allclose(R, Rotation.from_quat(cv.quat_xyzw_from_wxyz(q)).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    back = cv.quat_wxyz_from_matrix(R)
    assert back[0] >= 0
    assert same_rotation(back, q)


@given(unit_quaternions())
def test_rotvec_round_trip_matches_scipy(q: np.ndarray) -> None:
    rv = cv.rotvec_from_quat_wxyz(q)
    assert np.linalg.norm(rv) <= np.pi + 1e-9
    expected = Rotation.from_quat(cv.quat_xyzw_from_wxyz(q)).as_rotvec()
    if np.linalg.norm(rv) < np.pi - 1e-6:  # at exactly pi, rv and -rv are the same rotation
        np.testing.assert_allclose(rv, expected, atol=1e-9)
    assert same_rotation(cv.quat_wxyz_from_rotvec(rv), q, atol=1e-9)


@given(unit_quaternions(), unit_quaternions(), vec3)
def test_quaternion_product_composes_rotations(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> None:
    ab = cv.quat_multiply_wxyz(a, b)
    np.testing.assert_allclose(
        cv.matrix_from_quat_wxyz(ab) @ p, cv.matrix_from_quat_wxyz(a) @ (cv.matrix_from_quat_wxyz(b) @ p), atol=1e-6
    )


@given(st.lists(unit_quaternions(), min_size=1, max_size=30), st.lists(st.booleans(), min_size=30, max_size=30))
def test_hemisphere_keeps_rotations_and_makes_neighbours_agree(qs: list[np.ndarray], flips: list[bool]) -> None:
    q = np.array([qi * (-1 if f else 1) for qi, f in zip(qs, flips, strict=False)])
    out = cv.quats_in_one_hemisphere(q)
    for a, b in zip(q, out, strict=True):
        assert same_rotation(a, b)
    assert np.all(np.einsum("ij,ij->i", out[1:], out[:-1]) >= 0)


def test_hemisphere_refuses_wrong_shape() -> None:
    with pytest.raises(ValueError, match=r"Expected quaternions with shape \(N, 4\), got array of shape \(3,\)"):
        cv.quats_in_one_hemisphere(np.zeros(3))


@given(vec3, unit_quaternions(), arrays(np.float64, (5, 3), elements=finite))
def test_transform_points_is_R_p_plus_t(t: np.ndarray, q: np.ndarray, pts: np.ndarray) -> None:
    R = cv.matrix_from_quat_wxyz(q)
    T = cv.T_from_R_t(R, t)
    np.testing.assert_allclose(cv.transform_points(T, pts), pts @ R.T + t, atol=1e-6)
    np.testing.assert_allclose(cv.rotate_vectors(R, pts), (R @ pts.T).T, atol=1e-6)


@given(unit_vectors(), st.floats(-np.pi, np.pi))
def test_axis_roll_puts_local_x_on_the_axis(axis: np.ndarray, roll: float) -> None:
    R = cv.R_world_component_from_axis_roll(axis, roll)
    np.testing.assert_allclose(R[:, 0], axis, atol=1e-9)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_axis_roll_zero_keeps_local_z_up_for_a_horizontal_axis() -> None:
    R = cv.R_world_component_from_axis_roll([0.0, 1.0, 0.0], 0.0)
    np.testing.assert_allclose(R[:, 2], [0, 0, 1], atol=1e-12)
    R90 = cv.R_world_component_from_axis_roll([1.0, 0.0, 0.0], np.pi / 2)
    # Right hand about +x: local +z turns from world up to world -y.
    np.testing.assert_allclose(R90[:, 2], [0, -1, 0], atol=1e-12)


@given(unit_vectors())
def test_probe_rotation_points_probe_z_along_direction(d: np.ndarray) -> None:
    R = cv.R_world_probe_from_direction(d)
    np.testing.assert_allclose(R @ cv.PROBE_AXIS_PROBE, d, atol=1e-9)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)


@settings(max_examples=50)
@given(unit_vectors())
def test_any_perpendicular(v: np.ndarray) -> None:
    p = cv.any_perpendicular(v)
    assert abs(float(np.dot(p, v))) < 1e-9
    assert np.linalg.norm(p) == pytest.approx(1.0)


def test_checks_say_what_they_got() -> None:
    with pytest.raises(ValueError, match=r"Expected quaternion with shape \(4,\), got array of shape \(3,\)"):
        cv.check_quaternion_wxyz([1, 0, 0])
    with pytest.raises(ValueError, match=r"got norm 2"):
        cv.check_quaternion_wxyz([2, 0, 0, 0])
    with pytest.raises(ValueError, match="zero vector"):
        cv.check_unit_vector([0, 0, 0])
    with pytest.raises(ValueError, match=r"Expected finite vector"):
        cv.check_vector3([0, float("nan"), 0])
    np.testing.assert_allclose(cv.check_unit_vector([0, 0.7071, 0.7071]), [0, 2**-0.5, 2**-0.5])

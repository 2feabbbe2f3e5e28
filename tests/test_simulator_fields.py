"""Analytic near-field model and measured grids: physical sanity, obstacles, interface."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from simulator.bodies import Cylinder
from simulator.fields import AnalyticLeakField, ConcentrationField, MeasuredGridField, SuperposedField
from simulator.grid import GridFileError
from simulator.leaks import Leak
from simulator.paper_cases import TUBE_RADIUS_M, X, Y, Z, pipe_body, union_body
from simulator.sensor import ASM_310, XXS_H2

R = TUBE_RADIUS_M


def hole(angle_deg: float, rate: float = 20.0, axis: np.ndarray = X) -> Leak:
    th = math.radians(angle_deg)
    n = np.array([0.0, math.sin(th), math.cos(th)]) if axis is X else np.array([math.cos(th), math.sin(th), 0.0])
    return Leak(R * n, n, "hole", rate, pipe_body(axis), axis)


def test_fields_follow_the_protocol() -> None:
    f = AnalyticLeakField(hole(0), XXS_H2)
    assert isinstance(f, ConcentrationField)
    c = f.concentration(np.array([[0.0, 0.0, R + 0.005], [0.0, 0.0, 0.0]]))
    assert c.shape == (2,)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        f.concentration(np.zeros((4, 2)))


def test_nothing_inside_the_body() -> None:
    f = AnalyticLeakField(hole(0), XXS_H2)
    rng = np.random.default_rng(0)
    inside = np.c_[rng.uniform(-0.05, 0.05, 500), rng.uniform(-0.7, 0.7, (500, 2)) * R]
    assert np.all(f.concentration(inside) == 0.0)


def test_gas_does_not_pass_through_the_pipe() -> None:
    """On a vertical pipe the far side reads less than the side the hole blows to, yet gas wraps round (paper: at
    20 mln/min measurable areas even on the far side)."""
    f = AnalyticLeakField(hole(0, axis=Z), XXS_H2)
    z = np.linspace(0.0, 0.08, 41)
    near = f.concentration(np.c_[np.full_like(z, R + 0.003), np.zeros_like(z), z])
    far = f.concentration(np.c_[np.full_like(z, -R - 0.003), np.zeros_like(z), z])
    assert near.max() > far.max()
    assert far.max() > XXS_H2.threshold_ppm  # "large measurable areas even on the far side"


def test_buoyant_rise_above_a_horizontal_pipe() -> None:
    f = AnalyticLeakField(hole(0), XXS_H2)
    above = f.concentration(np.array([[0, 0, R + 0.01]]))[0]
    below = f.concentration(np.array([[0, 0, -R - 0.01]]))[0]
    assert above > 10 * max(below, 1e-9)


@pytest.mark.parametrize("angle", [0.0, 90.0, 180.0])
def test_zenith_detects_every_outflow_direction(angle: float) -> None:
    """Paper Sec. res:static: the top zenith meets a detectable concentration for all directions."""
    f = AnalyticLeakField(hole(angle), XXS_H2)
    pts = np.array([[x, 0.0, R + h] for x in np.linspace(-0.06, 0.06, 61) for h in np.linspace(0.001, 0.03, 30)])
    assert f.concentration(pts).max() >= XXS_H2.threshold_ppm


def test_sanity_bound_molecular_diffusion() -> None:
    """Hemispherical mean at 1 and 5 cm does not exceed still-air diffusion from a wall point source (DESIGN §4)."""
    for rate in (20.0, 100.0):
        f = AnalyticLeakField(hole(0, rate), ASM_310)
        q_h2_mln = rate * 0.05
        rng = np.random.default_rng(1)
        d = rng.standard_normal((4000, 3))
        d /= np.linalg.norm(d, axis=1)[:, None]
        d[:, 2] = np.abs(d[:, 2])
        for r_m, bound_ppm in ((0.01, 3500.0), (0.05, 700.0)):
            mean = f.concentration(np.array([0, 0, R]) + r_m * d).mean()
            assert mean <= bound_ppm * q_h2_mln * 1.1, (rate, r_m, mean)


def test_aspiration_widens_the_detectable_field() -> None:
    """The high-flow probe's capture radius is larger; it reads where the low-flow probe's field is narrower."""
    xxs = AnalyticLeakField(hole(90), XXS_H2)
    ms = AnalyticLeakField(hole(90), ASM_310)
    assert xxs.puffs.capture_radius_m > 2 * ms.puffs.capture_radius_m
    assert np.all(xxs.puffs.sigma_m > ms.puffs.sigma_m)


def test_a_tilted_probe_keeps_less_of_the_reading() -> None:
    """Tilt capture (paper Sec. res:static:angle): none up to ~60°, ~10 % less at 75°, ~25 % at 90°, more beyond."""
    f = AnalyticLeakField(Leak(TUBE_RADIUS_M * Z, Z, "hole", 20.0, pipe_body(X), X), XXS_H2)
    tip = np.array([[0.0, 0.0, TUBE_RADIUS_M + 0.005]])

    def ratio(deg: float) -> float:
        th = math.radians(deg)
        axes = np.array([[0.0, math.sin(th), -math.cos(th)]])
        return float(f.concentration_with_axes(tip, axes)[0] / f.concentration_with_axes(tip, -Z[None])[0])

    assert ratio(45.0) == pytest.approx(1.0, abs=0.02)
    assert ratio(75.0) == pytest.approx(0.90, abs=0.03)
    assert ratio(90.0) == pytest.approx(0.75, abs=0.03)
    assert ratio(150.0) < ratio(90.0)
    # The default orientation is the surface normal: no loss.
    assert f.concentration(tip)[0] == pytest.approx(f.concentration_with_axes(tip, -Z[None])[0], rel=0.02)


def test_gap_leak_of_a_fitting_and_superposition() -> None:
    body = union_body(X)
    a = Leak(-22.6e-3 * X, -Z, "gap", 14.0, body, X, radius_m=3.4e-3)
    b = Leak(-6.5e-3 * X, -Z, "gap", 6.0, body, X, radius_m=5.6e-3)
    fa, fb = AnalyticLeakField(a, XXS_H2), AnalyticLeakField(b, XXS_H2)
    both = SuperposedField([fa, fb])
    pts = np.array([[-0.02, 0.0, 0.012], [-0.005, 0.0, 0.012]])
    assert np.allclose(both.concentration(pts), fa.concentration(pts) + fb.concentration(pts))
    with pytest.raises(ValueError, match="radius_m"):
        Leak(np.zeros(3), Z, "gap", 1.0, body, X)


def test_leak_validation() -> None:
    with pytest.raises(ValueError, match="geometry"):
        Leak(np.zeros(3), Z, "crack", 1.0, (), X)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="outflow_world"):
        Leak(np.zeros(3), np.zeros(3), "hole", 1.0, (), X)
    with pytest.raises(ValueError, match="rate_mln_min"):
        Leak(np.zeros(3), Z, "hole", -1.0, (), X)


def _grid() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    x = np.linspace(-0.02, 0.02, 5)
    y = np.linspace(-0.01, 0.01, 4)
    z = np.linspace(0.0, 0.03, 6)
    X_, Y_, Z_ = np.meshgrid(x, y, z, indexing="ij")
    ppm = 1000.0 * np.exp(-(X_**2 + Y_**2 + (Z_ - 0.01) ** 2) / 2e-4)
    return x, y, z, ppm


def test_measured_grid_from_npz_and_csv(tmp_path: Path) -> None:
    x, y, z, ppm = _grid()
    np.savez(tmp_path / "g.npz", x=x, y=y, z=z, ppm=ppm)
    g = MeasuredGridField.from_file(tmp_path / "g.npz")
    nodes = np.array([[x[2], y[1], z[2]], [x[4], y[3], z[5]]])
    assert np.allclose(g.concentration(nodes), [ppm[2, 1, 2], ppm[4, 3, 5]], rtol=1e-4)
    assert g.concentration(np.array([[1.0, 1.0, 1.0]]))[0] == 0.0
    assert np.all(g.concentration(np.random.default_rng(0).uniform(-0.02, 0.02, (200, 3))) >= 0.0)
    X_, Y_, Z_ = np.meshgrid(x, y, z, indexing="ij")
    rows = np.c_[X_.ravel() * 1e3, Y_.ravel() * 1e3, Z_.ravel() * 1e3, ppm.ravel()]
    np.random.default_rng(2).shuffle(rows)
    (tmp_path / "g.csv").write_text("x_mm,y_mm,z_mm,ppm\n" + "\n".join(",".join(f"{v:.9g}" for v in r) for r in rows))
    g2 = MeasuredGridField.from_file(tmp_path / "g.csv")
    assert np.allclose(g2.concentration(nodes), g.concentration(nodes))


def test_measured_grid_errors(tmp_path: Path) -> None:
    (tmp_path / "bad.csv").write_text("a,b,c\n1,2,3\n")
    with pytest.raises(GridFileError, match="header must name"):
        MeasuredGridField.from_file(tmp_path / "bad.csv")
    with pytest.raises(GridFileError, match="no such file"):
        MeasuredGridField.from_file(tmp_path / "none.npz")
    (tmp_path / "holes.csv").write_text("x,y,z,ppm\n0,0,0,1\n1,0,0,1\n0,1,0,1\n")
    with pytest.raises(GridFileError, match="regular"):
        MeasuredGridField.from_file(tmp_path / "holes.csv")


def test_cylinder_body_is_the_planner_shape() -> None:
    c = Cylinder(np.zeros(3), np.array([0.1, 0, 0]), 0.003)
    assert c.length_m == pytest.approx(0.1)
    assert np.allclose(c.axis, X)
    assert Y is not None

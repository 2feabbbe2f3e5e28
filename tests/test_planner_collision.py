"""The probe-collision index: exact where it matters, and its fast paths give the exact answers."""

from __future__ import annotations

import numpy as np
import pytest

from planner.collision import ObstacleIndex, ProbeBody, tip_rim_points
from planner.linking import TransitOptions, plan_transits, straight_moves_clear
from planner.model import MountingPlane
from simulator.bodies import Cylinder, signed_distance_rowwise


def _scene(seed: int) -> tuple[ObstacleIndex, list[Cylinder], MountingPlane]:
    """A cluttered box of random pipes and nuts over a floor, like a dense plant corner."""
    rng = np.random.default_rng(seed)
    cylinders = []
    for _ in range(60):
        start = rng.uniform(-0.2, 0.2, 3)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        cylinders.append(Cylinder(start, start + axis * rng.uniform(0.01, 0.4), float(rng.uniform(0.003, 0.02))))
    for k in range(30):  # axis-aligned ones too, as plants mostly are (indexed whole, not in chunks)
        start = rng.uniform(-0.2, 0.2, 3)
        cylinders.append(Cylinder(start, start + np.eye(3)[k % 3] * rng.uniform(0.01, 0.4), float(rng.uniform(0.003, 0.02))))
    floor = MountingPlane("floor", np.array([0.0, 0.0, -0.25]), np.array([0.0, 0.0, 1.0]))
    return ObstacleIndex({"c": cylinders}, [floor]), cylinders, floor


def _brute_clearance(points: np.ndarray, cylinders: list[Cylinder], floor: MountingPlane) -> np.ndarray:
    d = np.stack(
        [
            signed_distance_rowwise(
                points,
                np.broadcast_to(c.start_m, points.shape),
                np.broadcast_to(c.end_m, points.shape),
                np.full(len(points), c.radius_m),
            )
            for c in cylinders
        ]
    )
    return np.minimum(np.minimum(d.min(axis=0), floor.signed_distance_m(points)), ObstacleIndex.PAD_M)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_clearance_matches_brute_force_up_to_the_pad(seed: int) -> None:
    index, cylinders, floor = _scene(seed)
    rng = np.random.default_rng(100 + seed)
    # Points on and near the surfaces (where the lookup must list the right solids) and anywhere.
    near = np.concatenate([c.start_m + rng.uniform(0, 1, (200, 1)) * (c.end_m - c.start_m) for c in cylinders])
    near += rng.normal(scale=0.008, size=near.shape)
    points = np.concatenate([near, rng.uniform(-0.35, 0.35, (20_000, 3))])
    np.testing.assert_allclose(index.clearance_m(points), _brute_clearance(points, cylinders, floor), atol=1e-12)


def test_clearance_beyond_the_grid_is_the_cap_or_the_plane() -> None:
    index, _, floor = _scene(4)
    far = np.array([[5.0, 5.0, 5.0], [-5.0, 0.0, 0.0], [0.0, 0.0, -0.3]])
    np.testing.assert_allclose(index.clearance_m(far), np.minimum(floor.signed_distance_m(far), ObstacleIndex.PAD_M))


def test_the_broad_chain_covers_every_exact_sphere_and_the_end_face_rim() -> None:
    probe = ProbeBody()
    offsets, radii = probe.broad_chain_m()
    assert radii.max() + probe.clearance_m <= ObstacleIndex.PAD_M
    rng = np.random.default_rng(7)
    # Points filling each exact sphere, and the rim, on a rod along +z from the origin.
    exact_points = []
    for off, rad in zip(probe.sample_offsets_m(), probe.sample_radii_m(), strict=True):
        v = rng.normal(size=(400, 3))
        v *= (rad * rng.uniform(0, 1, (400, 1)) ** (1 / 3)) / np.linalg.norm(v, axis=1, keepdims=True)
        exact_points.append(v + np.array([0.0, 0.0, off]))
    exact_points.append(tip_rim_points(np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), probe, n=64)[0])
    pts = np.concatenate(exact_points)
    centres = np.c_[np.zeros((len(offsets), 2)), offsets]
    inside_some = (np.linalg.norm(pts[:, None, :] - centres[None], axis=2) <= radii[None] + 1e-12).any(axis=1)
    assert inside_some.all(), f"{(~inside_some).sum()} exact points outside the broad chain"


@pytest.mark.parametrize("seed", [1, 2])
def test_rod_collides_gives_the_exact_answer(seed: int) -> None:
    """The two-phase check must agree with the exact sphere chain pose by pose, not just usually."""
    index, cylinders, _ = _scene(seed)
    probe = ProbeBody()
    rng = np.random.default_rng(seed)
    # Tips just off the surfaces, pointing roughly at them, and random poses in the clutter.
    c = cylinders[0]
    tips = rng.uniform(-0.25, 0.25, (20_000, 3))
    dirs = rng.normal(size=(20_000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    near = c.start_m + rng.uniform(0, 1, (5_000, 1)) * (c.end_m - c.start_m) + rng.normal(scale=0.01, size=(5_000, 3))
    tips = np.concatenate([tips, near])
    dirs = np.concatenate([dirs, dirs[:5_000]])
    exact = index.rod_clearance_m(tips, dirs, probe) < probe.clearance_m
    both = index.rod_collides(tips, dirs, probe)
    assert 0.05 < exact.mean() < 0.95, "the scene should have both colliding and clear poses"
    np.testing.assert_array_equal(both, exact)


def test_a_transit_past_a_tube_beside_the_handle_lifts_over_it() -> None:
    """A pipe rack: the probe lies along the middle tube, and must cross it to the other side.

    Straight, backed-off and via moves all cut a tube (the vias the ones above and
    below it); lifting the probe vertically by 2 cm, crossing and lowering it is clear.
    """
    tubes = [Cylinder(np.array([-0.3, 0.0, z]), np.array([0.3, 0.0, z]), 0.0032) for z in (-0.045, 0.0, 0.045)]
    index = ObstacleIndex({"rack": tubes})
    probe = ProbeBody()
    a, b = np.array([[0.0, 0.010, 0.0]]), np.array([[0.0, -0.010, 0.0]])
    pointing = np.array([[-1.0, 0.0, 0.0]])  # handle along +x, beside the middle tube
    assert not index.rod_collides(np.r_[a, b], -np.r_[pointing, pointing], probe).any()

    no_lift = plan_transits(a, pointing, b, pointing, index, probe, TransitOptions(lift_backs_m=()))
    assert not no_lift[0].clear
    (move,) = plan_transits(a, pointing, b, pointing, index, probe, TransitOptions())
    assert move.clear
    legs = np.diff(move.positions_m, axis=0)
    assert any(abs(leg[2]) > 0.009 and np.linalg.norm(leg[:2]) < 1e-9 for leg in legs), "expected a vertical lift"
    # Clear along the whole move, checked independently at a finer step.
    for k in range(len(legs)):
        ok = straight_moves_clear(
            move.positions_m[k : k + 1],
            move.pointing[k : k + 1],
            move.positions_m[k + 1 : k + 2],
            move.pointing[k + 1 : k + 2],
            index,
            probe,
            0.0005,
        )
        assert ok.all(), f"leg {k} of the lift collides"


def test_straight_moves_clear_matches_checking_every_sample_and_fails_routes_as_a_whole() -> None:
    """The coarse-to-fine sample order of straight_moves_clear changes nothing but the work done.

    Reference: every sample of every move checked on its own. A group (a route's legs)
    is clear only if all its legs are.
    """
    rng = np.random.default_rng(7)
    tubes = [Cylinder(rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.2, 0.2, 3), float(rng.uniform(0.004, 0.015))) for _ in range(25)]
    index = ObstacleIndex({"clutter": tubes})
    probe = ProbeBody()
    m, step = 400, 0.005
    a, b = rng.uniform(-0.25, 0.25, (m, 3)), rng.uniform(-0.25, 0.25, (m, 3))
    da = rng.normal(size=(m, 3))
    da /= np.linalg.norm(da, axis=1, keepdims=True)
    db = rng.normal(size=(m, 3))
    db /= np.linalg.norm(db, axis=1, keepdims=True)
    expected = np.empty(m, dtype=bool)
    for i in range(m):
        n = max(2, int(np.ceil(np.linalg.norm(b[i] - a[i]) / step)) + 1)
        s = np.linspace(0.0, 1.0, n)[:, None]
        d = (1 - s) * da[i] + s * db[i]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        expected[i] = not index.rod_collides(a[i] + s * (b[i] - a[i]), -d, probe).any()
    assert 0.2 < expected.mean() < 0.8  # the scene blocks some moves and not others
    assert np.array_equal(straight_moves_clear(a, da, b, db, index, probe, step), expected)
    route = np.arange(m) // 2  # pairs of moves as two-leg routes
    by_route = straight_moves_clear(a, da, b, db, index, probe, step, group=route)
    assert np.array_equal(by_route, np.repeat(expected.reshape(-1, 2).all(axis=1), 2))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("cyl_ids", "cyl_ids holds a cylinder outside 0..C-1"),
        ("offsets", "offsets must not decrease"),
        ("voxel_table", "voxel_table points past offsets"),
        ("brick_dims", "brick_dims ceil"),
        ("radii", "lengths and radii float64"),
    ],
)
def test_the_compiled_lookup_refuses_tables_that_point_outside_each_other(change: str, message: str) -> None:
    """The index's tables are checked once when the compiled lookup takes them, so a query cannot read out of bounds."""
    from planner import _clearance

    index, _, _ = _scene(0)
    tables = {
        "origin": index.origin,
        "voxel_m": index.VOXEL_M,
        "dims": index.dims.astype(np.int64),
        "brick_dims": index.brick_dims.astype(np.int64),
        "brick_table": index.brick_table,
        "voxel_table": index.voxel_table,
        "offsets": index.offsets.astype(np.int64),
        "cyl_ids": index.cyl_ids,
        "starts": index.starts,
        "axes": index.axes,
        "lengths": index.lengths,
        "radii": index.radii,
    }
    _clearance.VoxelIndex(*tables.values())  # as built: accepted
    if change == "cyl_ids":
        tables["cyl_ids"] = tables["cyl_ids"].copy()
        tables["cyl_ids"][-1] = len(index.radii)
    elif change == "offsets":
        tables["offsets"] = tables["offsets"].copy()
        tables["offsets"][1] = tables["offsets"][2] + 1
    elif change == "voxel_table":
        tables["voxel_table"] = tables["voxel_table"].copy()
        tables["voxel_table"][0, 0] = len(index.offsets)
    elif change == "brick_dims":
        tables["brick_dims"] = tables["brick_dims"] + 1
    elif change == "radii":
        tables["radii"] = tables["radii"][:-1]
    with pytest.raises(ValueError, match=message):
        _clearance.VoxelIndex(*tables.values())

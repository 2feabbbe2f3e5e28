"""Cutting a path at its unreachable poses: what survives is exactly the reachable runs, in path order."""

from __future__ import annotations

import numpy as np
import pytest

from planner.generation import PathSegment, split_reachable


def _segment(n: int, closed: bool) -> PathSegment:
    pos = np.c_[np.arange(n, dtype=np.float64), np.zeros((n, 2))]
    return PathSegment(
        "c1", "f1", "vertical_fitting", "loop", pos, np.tile([0.0, 0.0, -1.0], (n, 1)), [f"p{i}" for i in range(n)], closed
    )


def _runs(ok: list[bool], closed: bool) -> list[list[int]]:
    """Reference: walk the poses (a loop from its first gap on), collect runs of two or more reachable poses."""
    n = len(ok)
    start = ok.index(False) if closed and not all(ok) else 0
    runs: list[list[int]] = [[]]
    for i in [(start + k) % n for k in range(n)]:
        if ok[i]:
            runs[-1].append(i)
        elif runs[-1]:
            runs.append([])
    return [r for r in runs if len(r) >= 2]


@pytest.mark.parametrize("closed", [False, True])
def test_split_reachable_keeps_exactly_the_reachable_runs(closed: bool) -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        n = int(rng.integers(2, 20))
        ok = rng.random(n) < rng.uniform(0.2, 0.95)
        seg = _segment(n, closed)
        parts = split_reachable(seg, ok)
        if ok.all():
            assert parts == [seg]
            continue
        expected = _runs(ok.tolist(), closed)
        assert [p.positions_m[:, 0].astype(int).tolist() for p in parts] == expected
        assert [p.feature_of_pose for p in parts] == [[f"p{i}" for i in r] for r in expected]
        assert all(not p.closed and len(p.pointing) == len(p.positions_m) for p in parts)


def test_a_loop_broken_once_becomes_one_arc_starting_after_the_gap() -> None:
    ok = np.array([True, True, False, True, True, True])
    (arc,) = split_reachable(_segment(6, closed=True), ok)
    assert arc.positions_m[:, 0].tolist() == [3, 4, 5, 0, 1]
    assert arc.feature_of_pose == ["p3", "p4", "p5", "p0", "p1"]

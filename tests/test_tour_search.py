"""The compiled order search (planner/_tour_search.c through planner.tour_search): moves that keep every node once
with its forced edge, length bookkeeping that matches the path, local optima that no reversal or block move
improves, seeded kicks, and clear errors for malformed arrays instead of a crash."""

from __future__ import annotations

import numpy as np
import pytest

from planner import tour_search


def _problem(rng: np.random.Generator, n: int, pipe_share: float = 0.4) -> tuple[np.ndarray, np.ndarray]:
    """Endpoints ``(2n, 3)`` (a pipe's two ends apart, a fitting's equal) and a start."""
    a = rng.random((n, 3))
    b = a.copy()
    pipes = rng.random(n) < pipe_share
    b[pipes] += rng.normal(scale=0.1, size=(int(pipes.sum()), 3))
    return np.concatenate([a, b]), rng.random(3)


def _length(pts: np.ndarray, start: np.ndarray, order: np.ndarray, rev: np.ndarray) -> float:
    n = len(order)
    entry = np.where(rev[:, None] == 1, pts[order + n], pts[order])
    exit_ = np.where(rev[:, None] == 1, pts[order], pts[order + n])
    return float(np.linalg.norm(entry[0] - start) + np.linalg.norm(entry[1:] - exit_[:-1], axis=1).sum())


def _every_endpoint(n: int) -> tour_search.Candidates:
    """Each endpoint's candidates: every endpoint of every other node (the search then sees every move)."""
    near = [[c for c in range(2 * n) if c % n != e % n] for e in range(2 * n)]
    return tour_search.Candidates.from_lists(near, list(range(2 * n)))


def _reversed(order: np.ndarray, rev: np.ndarray, i: int, j: int) -> tuple[np.ndarray, np.ndarray]:
    o, r = order.copy(), rev.copy()
    o[i : j + 1] = o[i : j + 1][::-1]
    r[i : j + 1] = 1 - r[i : j + 1][::-1]
    return o, r


def test_local_search_keeps_a_permutation_and_reports_the_length_change_it_made() -> None:
    rng = np.random.default_rng(1)
    n = 60
    pts, start = _problem(rng, n)
    order, rev = rng.permutation(n).astype(np.int32), (rng.random(n) < 0.5).astype(np.uint8)
    before = _length(pts, start, order, rev)
    moved, change_m = tour_search.local_search(pts, start, order, rev, _every_endpoint(n), np.arange(n, dtype=np.int32), 10.0)
    after = _length(pts, start, order, rev)
    assert moved and after < 0.6 * before
    assert sorted(order.tolist()) == list(range(n)) and set(rev.tolist()) <= {0, 1}
    assert change_m == pytest.approx(after - before, abs=1e-9)


@pytest.mark.parametrize("or3", [True, False])
@pytest.mark.parametrize("seed", range(3))
def test_no_reversal_or_short_block_move_improves_the_local_optimum(seed: int, or3: bool) -> None:
    """With every endpoint a candidate, the result is 2-opt optimal (every reversal, a single node's flip
    included) and Or-opt optimal (every block of up to three nodes moved anywhere, either way round), with or
    without Or-3opt (the kicks' local search runs without it)."""
    rng = np.random.default_rng(10 + seed)
    n = 25
    pts, start = _problem(rng, n)
    order, rev = rng.permutation(n).astype(np.int32), np.zeros(n, dtype=np.uint8)
    tour_search.local_search(pts, start, order, rev, _every_endpoint(n), np.arange(n, dtype=np.int32), 10.0, or3)
    best = _length(pts, start, order, rev)
    for i in range(n):
        for j in range(i, n):
            assert _length(pts, start, *_reversed(order, rev, i, j)) > best - 1e-9, f"reversing {i}..{j} helps"
    for i in range(n):
        for size in range(1, 4):
            if i + size > n:
                break
            block_o, block_r = order[i : i + size], rev[i : i + size]
            rest_o, rest_r = np.delete(order, range(i, i + size)), np.delete(rev, range(i, i + size))
            for g in range(len(rest_o) + 1):
                for flip in (False, True):
                    bo, br = (block_o[::-1], 1 - block_r[::-1]) if flip else (block_o, block_r)
                    o = np.concatenate([rest_o[:g], bo, rest_o[g:]])
                    r = np.concatenate([rest_r[:g], br, rest_r[g:]])
                    assert _length(pts, start, o, r) > best - 1e-9, f"moving {i}..{i + size - 1} to {g} helps"


def test_kicks_shorten_a_converged_path_and_the_same_seed_gives_the_same_path() -> None:
    rng = np.random.default_rng(2)
    n = 400
    pts, start = _problem(rng, n)
    from scipy.spatial import cKDTree

    _, idx = cKDTree(pts).query(pts, k=11)
    near = [[int(c) for c in row if c % n != e % n] for e, row in enumerate(idx)]
    _, sidx = cKDTree(pts).query(start, k=11)
    cands = tour_search.Candidates.from_lists(near, [int(c) for c in sidx])
    order, rev = rng.permutation(n).astype(np.int32), np.zeros(n, dtype=np.uint8)
    tour_search.local_search(pts, start, order, rev, cands, np.arange(n, dtype=np.int32), 10.0)
    converged = _length(pts, start, order, rev)
    runs = []
    for _ in range(2):
        o, r = order.copy(), rev.copy()
        done, kept = tour_search.kick_search(pts, start, o, r, cands, 4000, 7, 0.01, 30, 10.0)
        assert done == 4000 and 0 < kept <= done
        assert sorted(o.tolist()) == list(range(n))
        runs.append((o, r))
    assert _length(pts, start, *runs[0]) < 0.97 * converged
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    other = order.copy(), rev.copy()
    tour_search.kick_search(pts, start, *other, cands, 4000, 8, 0.01, 30, 10.0)
    assert not np.array_equal(other[0], runs[0][0])  # another seed, other kicks


def test_an_exhausted_budget_stops_the_kicks_early_with_a_valid_path() -> None:
    rng = np.random.default_rng(4)
    n = 200
    pts, start = _problem(rng, n)
    order, rev = np.arange(n, dtype=np.int32), np.zeros(n, dtype=np.uint8)
    done, _ = tour_search.kick_search(pts, start, order, rev, _every_endpoint(n), 10**9, 0, 0.0, 30, 0.0)
    assert done <= 64  # the clock is read every 64 kicks
    assert sorted(order.tolist()) == list(range(n))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("order_dtype", "order must be a writable, contiguous int32 array"),
        ("rev_readonly", "rev must be a writable, contiguous uint8 array"),
        ("not_permutation", "order must be a permutation of 0..n-1"),
        ("near_out_of_range", "near_idx holds an endpoint id outside 0..2n-1"),
        ("start_near_out_of_range", "start_near holds an endpoint id outside 0..2n-1"),
        ("pts_shape", "expected pts float64 (2n, 3)"),
        ("seed_out_of_range", "seeds must be int32 node indices"),
    ],
)
def test_malformed_arrays_are_refused_with_a_message_and_left_unchanged(change: str, message: str) -> None:
    rng = np.random.default_rng(5)
    n = 12
    pts, start = _problem(rng, n)
    order, rev = np.arange(n, dtype=np.int32), np.zeros(n, dtype=np.uint8)
    cands = _every_endpoint(n)
    seeds = np.arange(n, dtype=np.int32)
    if change == "order_dtype":
        order = order.astype(np.int64)
    elif change == "rev_readonly":
        rev.flags.writeable = False
    elif change == "not_permutation":
        order[3] = order[4]
    elif change == "near_out_of_range":
        idx = cands.idx.copy()
        idx[5] = 2 * n
        cands = tour_search.Candidates(cands.ptr, idx, cands.start)
    elif change == "start_near_out_of_range":
        cands = tour_search.Candidates(cands.ptr, cands.idx, np.array([-1], dtype=np.int32))
    elif change == "pts_shape":
        pts = pts[:-1]
    elif change == "seed_out_of_range":
        seeds[0] = n
    before = order.copy()
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        tour_search.local_search(pts, start, order, rev, cands, seeds, 1.0)
    assert np.array_equal(order, before)


@pytest.mark.parametrize(("extension", "module"), [("_tour_search", "planner.tour_search"), ("_clearance", "planner.collision")])
def test_an_unbuilt_extension_says_how_to_build_it(extension: str, module: str) -> None:
    import subprocess
    import sys

    code = f"import sys; sys.modules['planner.{extension}'] = None; import {module}"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 1
    assert f"planner.{extension} is not built: run `make install`" in result.stderr

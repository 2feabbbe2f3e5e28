"""The order's local search on a tour's arrays, run by the compiled ``planner._tour_search``.

The moves (2-opt, Or-opt, Or-3opt on candidate neighbour lists, with don't-look
queues) and the iterated local search (local double-bridge kicks) are in C: in
Python they held the order to about one kick per node in the time a 5,000-fitting
plan has, and the order's quality grows with the kicks. The search releases the
GIL while it runs.

Arrays (n nodes): ``pts`` ``(2n, 3)`` float64, row k node k's end a and row k + n
its end b, metres, world frame; ``order`` ``(n,)`` int32, the node at each tour
position; ``rev`` ``(n,)`` uint8, 1 where the node is entered at end b. ``order``
and ``rev`` are changed in place.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from planner.compiled import not_built
from sniffpath.conventions import FloatArray

try:
    from planner import _tour_search
except ImportError as exc:
    raise not_built("_tour_search", exc) from exc


@dataclass(frozen=True)
class Candidates:
    """Each endpoint's candidate neighbours as compressed rows: endpoint e's are ``idx[ptr[e]:ptr[e + 1]]``."""

    ptr: np.ndarray
    """``(2n + 1,)`` int32."""
    idx: np.ndarray
    """int32 endpoint ids."""
    start: np.ndarray
    """int32 endpoint ids near the path's start."""

    @classmethod
    def from_lists(cls, near: Sequence[Sequence[int]], start_near: Sequence[int]) -> Candidates:
        counts = np.fromiter((len(row) for row in near), dtype=np.int32, count=len(near))
        ptr = np.zeros(len(near) + 1, dtype=np.int32)
        np.cumsum(counts, out=ptr[1:])
        idx = np.fromiter(itertools.chain.from_iterable(near), dtype=np.int32, count=int(ptr[-1]))
        return cls(ptr, idx, np.asarray(start_near, dtype=np.int32).reshape(-1))


def local_search(
    pts: FloatArray,
    start_m: FloatArray,
    order: np.ndarray,
    rev: np.ndarray,
    candidates: Candidates,
    seeds: np.ndarray,
    budget_s: float,
    or3: bool = True,
) -> tuple[bool, float]:
    """The moves from the nodes ``seeds`` (int32) until none helps or ``budget_s`` runs out.

    Returns whether any move was made and the path's length change in metres (<= 0).
    """
    moved, change_m = _tour_search.local_search(
        *_views(pts, start_m, order, rev, candidates), np.ascontiguousarray(seeds, dtype=np.int32), budget_s, or3
    )
    return moved, change_m


def kick_search(
    pts: FloatArray,
    start_m: FloatArray,
    order: np.ndarray,
    rev: np.ndarray,
    candidates: Candidates,
    kicks: int,
    seed: int,
    tolerance_m: float,
    span: int,
    budget_s: float,
) -> tuple[int, int]:
    """``kicks`` local double bridges from a seeded generator, each followed by a local search from its cut
    points and kept if the path is longer by less than ``tolerance_m``; the tour ends on the shortest path seen.

    Blocks of up to ``span`` nodes are swapped. Returns the kicks made (fewer if ``budget_s`` ran out) and kept.
    """
    done, kept = _tour_search.kick_search(*_views(pts, start_m, order, rev, candidates), kicks, seed, tolerance_m, span, budget_s)
    return done, kept


def _views(
    pts: FloatArray, start_m: FloatArray, order: np.ndarray, rev: np.ndarray, candidates: Candidates
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    for name, arr, dtype in (("order", order, np.int32), ("rev", rev, np.uint8)):
        if arr.dtype != dtype or not arr.flags.c_contiguous or not arr.flags.writeable:
            raise ValueError(f"{name} must be a writable, contiguous {np.dtype(dtype).name} array (it is changed in place)")
    return (
        np.ascontiguousarray(pts, dtype=np.float64),
        np.ascontiguousarray(start_m, dtype=np.float64).reshape(3),
        order,
        rev,
        candidates.ptr,
        candidates.idx,
        candidates.start,
    )

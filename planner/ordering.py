"""Stage 2 of the pipeline: the visiting order of the components.

The problem is an open travelling-salesman path (DESIGN.md §5): a fitting is one
node; a pipe is a node with two entry points, and entering at one end fixes the
exit at the other — a forced edge that local search never cuts (a reversal only
flips the pipe's direction of travel). The path starts at the layout's ``start``
or at the lowest point of the layout.

Strategies:
- ``nearest``: greedy edges on a KD-tree, then 2-opt, Or-opt and Or-3opt moves on
  candidate neighbour lists with don't-look bits, then an iterated local search
  (a fixed, seeded number of local double-bridge kicks, each kept only if the path
  got shorter, or only a little longer) that takes the order from 6-8 % to 1.3-2.2 % above
  LKH-3's; the moves and kicks run compiled (:mod:`planner.tour_search`);
- ``bottom_up``: thick height layers, each solved like ``nearest`` as a path that
  starts where the previous layer ended;
- ``manual``: the layout's order, or its ``order_hint`` s where given (each pipe
  entered at the end nearer the previous exit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from planner import tour_search
from planner.chains import Link, chains
from sniffpath.conventions import FloatArray


@dataclass(frozen=True)
class Node:
    """A component for ordering: its two entry points (equal for a fitting), world frame, metres."""

    component_id: str
    end_a_m: FloatArray
    end_b_m: FloatArray
    order_hint: int | None = None
    index: int = 0


@dataclass(frozen=True)
class Visit:
    component_id: str
    reversed: bool
    """True when the component is entered at ``end_b_m``."""
    entry_m: FloatArray
    exit_m: FloatArray


class _Tour:
    """An open path over nodes with per-position orientation.

    Endpoint ids: ``k`` is node k's end a, ``k + n`` its end b (equal points for a
    fitting). ``entry(p)`` / ``exit(p)`` give the points at tour position p
    (p = -1 is the start). Transit edge ``e_i`` joins ``exit(i - 1)`` and ``entry(i)``.
    The moves run on the tour's arrays in :mod:`planner.tour_search`.
    """

    def __init__(self, start_m: FloatArray, order: list[int], rev: list[bool], nodes: Sequence[Node]) -> None:
        self.n = len(nodes)
        self.start = tuple(float(x) for x in start_m)
        self.start_m = np.array(self.start, dtype=np.float64)
        self.order = list(order)
        self.rev = list(rev)
        self.pts_m = np.array([nd.end_a_m for nd in nodes] + [nd.end_b_m for nd in nodes], dtype=np.float64).reshape(-1, 3)
        """``(2n, 3)``: row k node k's end a, row k + n its end b."""
        self.pts = [tuple(p) for p in self.pts_m.tolist()]
        self.pos = [0] * self.n
        self.refresh(0, self.n - 1)

    def refresh(self, lo: int, hi: int) -> None:
        for p in range(max(lo, 0), min(hi, self.n - 1) + 1):
            self.pos[self.order[p]] = p

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the order ``(n,)`` int32 and the directions ``(n,)`` uint8, for the compiled search."""
        return np.array(self.order, dtype=np.int32), np.array(self.rev, dtype=np.uint8)

    def set_arrays(self, order: np.ndarray, rev: np.ndarray) -> None:
        self.order = order.tolist()
        self.rev = rev.astype(bool).tolist()
        self.refresh(0, self.n - 1)

    def entry(self, p: int) -> tuple[float, ...]:
        if p < 0:
            return self.start
        k = self.order[p]
        return self.pts[k + self.n] if self.rev[p] else self.pts[k]

    def exit(self, p: int) -> tuple[float, ...]:
        if p < 0:
            return self.start
        k = self.order[p]
        return self.pts[k] if self.rev[p] else self.pts[k + self.n]

    def edge(self, i: int) -> float:
        """Length of transit edge e_i (0 past the end)."""
        return math.dist(self.exit(i - 1), self.entry(i)) if i < self.n else 0.0

    def length(self) -> float:
        return sum(self.edge(i) for i in range(self.n))


def _nearest_neighbour(start_m: FloatArray, nodes: Sequence[Node]) -> tuple[list[int], list[bool]]:
    n = len(nodes)
    pts = np.concatenate([np.array([nd.end_a_m for nd in nodes]), np.array([nd.end_b_m for nd in nodes])])
    tree = cKDTree(pts)
    visited = np.zeros(n, dtype=bool)
    order: list[int] = []
    rev: list[bool] = []
    here = np.asarray(start_m, dtype=np.float64)
    while len(order) < n:
        found = -1
        k = 8
        while found < 0:
            kk = min(k, 2 * n)
            _, idx = tree.query(here, k=kk)
            for j in np.atleast_1d(idx):
                if j < 2 * n and not visited[j % n]:
                    found = int(j)
                    break
            if found < 0:
                if kk == 2 * n:
                    raise AssertionError("nearest neighbour found no unvisited node")
                k *= 4
        node = found % n
        entered_at_b = found >= n
        visited[node] = True
        order.append(node)
        rev.append(entered_at_b)
        here = nodes[node].end_a_m if entered_at_b else nodes[node].end_b_m
    return order, rev


def _single_point(nodes: Sequence[Node]) -> list[bool]:
    """Per node, whether its two ends coincide (a fitting), as ``np.allclose`` would say, for all nodes at once."""
    if not nodes:
        return []
    a = np.array([nd.end_a_m for nd in nodes], dtype=np.float64).reshape(-1, 3)
    b = np.array([nd.end_b_m for nd in nodes], dtype=np.float64).reshape(-1, 3)
    same = np.asarray(np.isclose(a, b).all(axis=1))
    return [bool(x) for x in same]


def _greedy_edges(start_m: FloatArray, nodes: Sequence[Node], neighbours: int = 10) -> tuple[list[int], list[bool]]:
    """Greedy-edge construction: shortest candidate edges first, no endpoint over capacity, no cycle.

    Each node's own a-b edge is forced (for a fitting the two ends coincide). The start
    takes one edge. Fragments left over are joined nearest-end-first from the start.
    On piping layouts this links the zero-length joints first and then pairs riser
    tops with their neighbours, the zigzag a good tour uses.
    """
    n = len(nodes)
    pts = np.concatenate(
        [np.array([nd.end_a_m for nd in nodes]), np.array([nd.end_b_m for nd in nodes]), np.asarray(start_m)[None, :]]
    )
    S = 2 * n
    tree = cKDTree(pts)
    k = min(neighbours + 1, len(pts))
    dist, idx = tree.query(pts, k=k)
    cand_i = np.repeat(np.arange(len(pts)), k)
    cand_j = idx.reshape(-1)
    cand_d = dist.reshape(-1)
    keep = (cand_i < cand_j) & (cand_i % n != cand_j % n) | ((cand_i == S) ^ (cand_j == S)) & (cand_i < cand_j)
    keep &= cand_j < len(pts)
    order_e = np.argsort(cand_d[keep], kind="stable")
    ei, ej = cand_i[keep][order_e], cand_j[keep][order_e]
    # A fitting's single point may take two edges, but they attach to its "a" and "b" ids.
    is_fit = _single_point(nodes)
    partner: list[int] = [-1] * (2 * n + 1)
    parent = list(range(n + 1))  # fragments by node; the start is node n

    def node_of(e: int) -> int:
        return n if e == S else e % n

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    def free_end(e: int) -> int:
        """The id to attach at this point, or -1 when it is full."""
        if e == S:
            return S if partner[S] < 0 else -1
        k0 = e % n
        if is_fit[k0]:
            for cand in (k0, k0 + n):
                if partner[cand] < 0:
                    return cand
            return -1
        return e if partner[e] < 0 else -1

    for a, b in zip(ei.tolist(), ej.tolist(), strict=True):
        fa, fb = free_end(a), free_end(b)
        if fa < 0 or fb < 0:
            continue
        ra, rb = find(node_of(a)), find(node_of(b))
        if ra == rb:
            continue
        partner[fa], partner[fb] = fb, fa
        parent[ra] = rb
    # Walk from the start along the fragments; at a fragment's end jump to the
    # nearest free fragment end of an unvisited node.
    visited = [False] * n
    order: list[int] = []
    rev: list[bool] = []
    current = S
    while len(order) < n:
        e = partner[current]
        if e < 0 or visited[e % n]:
            e = _nearest_unvisited(tree, pts[current], visited, partner, n)
        node = e % n
        visited[node] = True
        order.append(node)
        rev.append(e >= n)
        current = e - n if e >= n else e + n
    return order, rev


def _nearest_unvisited(tree: cKDTree, here: FloatArray, visited: list[bool], partner: list[int], n: int) -> int:
    """The nearest endpoint id of an unvisited node, preferring free fragment ends."""
    k = 16
    total = tree.n
    while True:
        _, cand = tree.query(here, k=min(k, total))
        cand = [int(c) for c in np.atleast_1d(cand) if c < 2 * n and not visited[int(c) % n]]
        free = [c for c in cand if partner[c] < 0]
        if free:
            return free[0]
        if cand and k >= 64:
            return cand[0]
        if k >= total:
            return next(j for j in range(n) if not visited[j])
        k *= 4


def _best_split(t: _Tour) -> bool:
    """Try every split of the path into P + Q and re-join it as Q + P with either part reversed.

    Neighbour-list moves never see this: an open path that starts in the wrong
    cluster must move a whole prefix, which no short block move can.
    """
    n = t.n
    if n < 3:
        return False
    ent = np.array([t.entry(p) for p in range(n)])
    ext = np.array([t.exit(p) for p in range(n)])
    s = np.array(t.start)
    j = np.arange(n - 1)  # P = 0..j, Q = j+1..n-1

    def d(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.linalg.norm(x - y, axis=-1)

    now = d(s, ent[0]) + d(ext[j], ent[j + 1])
    options = np.stack(
        [
            d(s, ent[j + 1]) + d(ext[n - 1], ent[0]),  # Q, P
            d(s, ext[n - 1]) + d(ent[j + 1], ent[0]),  # rev Q, P
            d(s, ent[j + 1]) + d(ext[n - 1], ext[j]),  # Q, rev P
            d(s, ext[n - 1]) + d(ent[j + 1], ext[j]),  # rev Q, rev P
        ]
    )
    delta = options - now[None, :]
    kind, split = np.unravel_index(int(np.argmin(delta)), delta.shape)
    if delta[kind, split] >= -1e-9:
        return False
    cut = int(split) + 1
    p_order, p_rev = t.order[:cut], t.rev[:cut]
    q_order, q_rev = t.order[cut:], t.rev[cut:]
    if kind in (1, 3):
        q_order, q_rev = q_order[::-1], [not r for r in q_rev[::-1]]
    if kind in (2, 3):
        p_order, p_rev = p_order[::-1], [not r for r in p_rev[::-1]]
    t.order = q_order + p_order
    t.rev = q_rev + p_rev
    t.refresh(0, n - 1)
    return True


def _add_long_range_neighbours(
    tour: _Tour, near: list[list[int]], start_near: list[int], share: float = 0.03, k: int = 6
) -> None:
    """Give the ends of the tour's longest jumps each other as extra candidates.

    Nearest-neighbour lists stay inside a cluster (a rack); the moves that reorder
    whole clusters need candidates across the gaps, and the ends of the long jumps
    are exactly where clusters are entered and left.
    """
    n = tour.n
    lengths = np.array([tour.edge(i) for i in range(n)])
    m = max(10, int(share * n))
    longest = np.argsort(lengths)[-m:]
    ends: list[int] = []
    for i in longest.tolist():
        if i > 0:
            ends.append(tour.order[i - 1] + (0 if tour.rev[i - 1] else n))  # exit id of i-1
        ends.append(tour.order[i] + (n if tour.rev[i] else 0))  # entry id of i
    ends = list(dict.fromkeys(ends))
    if len(ends) < 2:
        return
    pts = np.array([tour.pts[e] for e in ends])
    sub = cKDTree(pts)
    kk = min(k + 1, len(ends))
    _, idx = sub.query(pts, k=kk)
    for e, row in zip(ends, np.atleast_2d(idx), strict=True):
        near[e] = near[e] + [ends[j] for j in row if ends[j] % n != e % n and ends[j] not in near[e]]
    _, sidx = sub.query(np.array(tour.start), k=kk)
    start_near += [ends[j] for j in np.atleast_1d(sidx) if ends[j] not in start_near]


def _neighbour_lists(tour: _Tour, neighbours: int = 10) -> tuple[list[list[int]], list[int]]:
    """Each endpoint's nearest endpoints of other nodes, and the start's: they depend on the points only."""
    n = tour.n
    pts = tour.pts_m
    tree = cKDTree(pts)
    k = min(neighbours + 1, len(pts))
    _, idx = tree.query(pts, k=k)
    near = [[c for c in row if c % n != e % n] for e, row in enumerate(np.atleast_2d(idx).tolist())]
    _, sidx = tree.query(np.array(tour.start), k=k)
    return near, np.atleast_1d(sidx).tolist()


def _search_candidates(tour: _Tour, lists: tuple[list[list[int]], list[int]]) -> tour_search.Candidates:
    """The neighbour lists plus the long-range candidates of the tour as it is now, for the compiled search.

    Each call adds its own long-range candidates (the lists' entries are replaced, not extended in place).
    """
    near, start_near = list(lists[0]), list(lists[1])
    _add_long_range_neighbours(tour, near, start_near)
    return tour_search.Candidates.from_lists(near, start_near)


def _improve(
    tour: _Tour, neighbours: int = 10, time_budget_s: float = 5.0, lists: tuple[list[list[int]], list[int]] | None = None
) -> bool:
    """2-opt, Or-opt and Or-3opt on neighbour lists with don't-look bits; True if any move was made.

    ``lists``: :func:`_neighbour_lists` computed beforehand (rounds of one solve share them).
    """
    n = tour.n
    if n < 2:
        return False
    candidates = _search_candidates(tour, lists or _neighbour_lists(tour, neighbours))
    order, rev = tour.arrays()
    moved, _ = tour_search.local_search(
        tour.pts_m, tour.start_m, order, rev, candidates, np.arange(n, dtype=np.int32), time_budget_s
    )
    tour.set_arrays(order, rev)
    return moved


KICKS_PER_NODE = 5
"""Perturbations tried per node after the local search has converged (:func:`_kick_and_search`): at 5,000
fittings 1.7-2.2 % above LKH-3 at its default strength over five seeds, in about 0.7 s (docs/planning.md)."""
KICKS_MIN = 2500
"""Small layouts get at least this many kicks: a few milliseconds there."""


def _kick_count(n: int) -> int:
    return max(KICKS_PER_NODE * n, KICKS_MIN)


KICK_SPAN = 30
"""Longest block a perturbation moves, in nodes."""
ACCEPT_WORSE_SHARE = 0.5
"""A kick that lengthens the path by less than this share of its median transit edge is kept too (the best path
seen is returned): a walk over near-equal paths leaves local optima that strict acceptance stays in. At 5,000
fittings 454.5 -> 452.4 m; over three seeds 0.65 % shorter on average than strict acceptance."""


def _kick_and_search(tour: _Tour, lists: tuple[list[list[int]], list[int]], kicks: int, deadline: float, seed: int = 0) -> int:
    """Iterated local search: move a random block ahead of its predecessor (a local double bridge), search locally
    from the cut points, keep the result if the path got shorter or only a little longer
    (:data:`ACCEPT_WORSE_SHARE`), and end on the shortest path seen; returns the kicks kept.

    The local moves alone stop in a local optimum that a double bridge cannot be
    reached from by any improving step; a fixed number of kicks from a seeded
    generator (not a time limit) keeps the order the same on every machine. The
    deadline only stops a very slow machine early.
    """
    import statistics
    import time

    n = tour.n
    if n < 8:
        return 0
    candidates = _search_candidates(tour, lists)
    tolerance_m = ACCEPT_WORSE_SHARE * statistics.median(tour.edge(i) for i in range(n))
    order, rev = tour.arrays()
    _, kept = tour_search.kick_search(
        tour.pts_m,
        tour.start_m,
        order,
        rev,
        candidates,
        kicks,
        seed,
        tolerance_m,
        KICK_SPAN,
        max(deadline - time.perf_counter(), 0.0),
    )
    tour.set_arrays(order, rev)
    return kept


def lowest_point(nodes: Sequence[Node]) -> FloatArray:
    pts = np.concatenate([np.array([n.end_a_m for n in nodes]), np.array([n.end_b_m for n in nodes])])
    k = int(np.lexsort((pts[:, 1], pts[:, 0], pts[:, 2]))[0])
    return pts[k]


EXACT_MAX_NODES = 9
"""Up to this many nodes the order is solved exactly (Held-Karp over nodes and directions)."""


def _exact(start_m: FloatArray, nodes: Sequence[Node]) -> tuple[list[int], list[bool]]:
    """The optimal open path over a few nodes: dynamic programming over (visited set, last node, its direction)."""
    n = len(nodes)
    ends = [(nd.end_a_m, nd.end_b_m) for nd in nodes]

    def entry(k: int, r: bool) -> FloatArray:
        return ends[k][1] if r else ends[k][0]

    def exit_(k: int, r: bool) -> FloatArray:
        return ends[k][0] if r else ends[k][1]

    start = np.asarray(start_m, dtype=np.float64)
    best: dict[tuple[int, int, bool], tuple[float, tuple[int, int, bool] | None]] = {}
    for k in range(n):
        for r in (False, True):
            best[(1 << k, k, r)] = (float(np.linalg.norm(entry(k, r) - start)), None)
    for mask in range(1, 1 << n):
        for k in range(n):
            for r in (False, True):
                here = best.get((mask, k, r))
                if here is None:
                    continue
                out = exit_(k, r)
                for j in range(n):
                    if mask & (1 << j):
                        continue
                    for rj in (False, True):
                        cost = here[0] + float(np.linalg.norm(entry(j, rj) - out))
                        key = (mask | (1 << j), j, rj)
                        if key not in best or cost < best[key][0] - 1e-15:
                            best[key] = (cost, (mask, k, r))
    full = (1 << n) - 1
    last = min(((full, k, r) for k in range(n) for r in (False, True)), key=lambda key: best[key][0])
    order: list[int] = []
    rev: list[bool] = []
    cur: tuple[int, int, bool] | None = last
    while cur is not None:
        order.append(cur[1])
        rev.append(cur[2])
        cur = best[cur][1]
    return order[::-1], rev[::-1]


def _solve(start_m: FloatArray, nodes: Sequence[Node], time_budget_s: float = 120.0) -> _Tour:
    """Nearest neighbour, then local search alternating with whole-path re-splits while they help."""
    import time

    if len(nodes) <= EXACT_MAX_NODES:
        order, rev = _exact(start_m, nodes)
        return _Tour(start_m, order, rev, nodes)
    order, rev = _greedy_edges(start_m, nodes)
    tour = _Tour(start_m, order, rev, nodes)
    deadline = time.perf_counter() + time_budget_s
    lists = _neighbour_lists(tour) if tour.n >= 2 else None
    # Each round rebuilds the long-range candidates from the current long jumps.
    for _ in range(30):
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            break
        moved = _improve(tour, time_budget_s=remaining, lists=lists)
        split = _best_split(tour)
        if not moved and not split:
            break
    if lists is not None:
        _kick_and_search(tour, lists, _kick_count(tour.n), deadline)
    return tour


def _visits(tour: _Tour, nodes: Sequence[Node]) -> list[Visit]:
    out = []
    for p, k in enumerate(tour.order):
        nd = nodes[k]
        r = tour.rev[p]
        out.append(Visit(nd.component_id, r, nd.end_b_m if r else nd.end_a_m, nd.end_a_m if r else nd.end_b_m))
    return out


def _solve_with_chains(
    start_m: FloatArray, nodes: Sequence[Node], links: Sequence[Link], time_budget_s: float = 120.0
) -> list[Visit]:
    """Solve over chains of joined components (each a node with two ends), then expand the chains."""
    groups = chains(_single_point(nodes), links)

    def ends(k: int, at_b: bool) -> tuple[FloatArray, FloatArray]:
        nd = nodes[k]
        return (nd.end_b_m, nd.end_a_m) if at_b else (nd.end_a_m, nd.end_b_m)

    supers = [Node(f"chain{g}", ends(*grp[0])[0], ends(*grp[-1])[1], index=g) for g, grp in enumerate(groups)]
    visits = []
    for v in _visits(_solve(start_m, supers, time_budget_s), supers):
        grp = groups[int(v.component_id[5:])]
        for k, at_b in grp[::-1] if v.reversed else grp:
            r = at_b != v.reversed
            entry, exit_ = ends(k, r)
            visits.append(Visit(nodes[k].component_id, r, entry, exit_))
    return visits


def order_nearest(
    nodes: Sequence[Node], start_m: FloatArray | None = None, links: Sequence[Link] = (), time_budget_s: float = 120.0
) -> list[Visit]:
    """Greedy edges and local search over chains; ``time_budget_s`` bounds the search (a safety net: on the
    generated plants it ends well before, so the same nodes give the same order on every machine)."""
    if not nodes:
        return []
    start = lowest_point(nodes) if start_m is None else np.asarray(start_m, dtype=np.float64)
    return _solve_with_chains(start, nodes, links, time_budget_s)


def order_bottom_up(
    nodes: Sequence[Node],
    start_m: FloatArray | None = None,
    links: Sequence[Link] = (),
    time_budget_s: float = 120.0,
    layer_m: float = 0.25,
) -> list[Visit]:
    """Thick height layers (by each node's lower end), bottom first, each a path from where the last ended.

    Chains are kept together only within a layer: a link that crosses layers is cut.
    """
    if not nodes:
        return []
    here = lowest_point(nodes) if start_m is None else np.asarray(start_m, dtype=np.float64)
    z = np.array([min(n.end_a_m[2], n.end_b_m[2]) for n in nodes])
    layer = np.floor((z - z.min()) / layer_m).astype(int)
    out: list[Visit] = []
    for lv in np.unique(layer):
        members = np.nonzero(layer == lv)[0]
        local = {int(g): i for i, g in enumerate(members)}
        sub = [nodes[int(i)] for i in members]
        sub_links = [Link(local[lk.i], lk.end_i, local[lk.j], lk.end_j) for lk in links if lk.i in local and lk.j in local]
        visits = _solve_with_chains(here, sub, sub_links, time_budget_s / max(1, len(np.unique(layer))))
        out += visits
        here = visits[-1].exit_m
    return out


def order_manual(
    nodes: Sequence[Node], start_m: FloatArray | None = None, links: Sequence[Link] = (), time_budget_s: float = 0.0
) -> list[Visit]:
    """The layout's order, or ascending ``order_hint`` (unhinted components after, in layout order); no search."""
    if not nodes:
        return []
    ranked = sorted(nodes, key=lambda n: (n.order_hint is None, n.order_hint if n.order_hint is not None else 0, n.index))
    here = lowest_point(nodes) if start_m is None else np.asarray(start_m, dtype=np.float64)
    out = []
    for nd in ranked:
        r = bool(np.linalg.norm(nd.end_b_m - here) < np.linalg.norm(nd.end_a_m - here))
        entry, exit_ = (nd.end_b_m, nd.end_a_m) if r else (nd.end_a_m, nd.end_b_m)
        out.append(Visit(nd.component_id, r, entry, exit_))
        here = exit_
    return out


def transit_length_m(visits: Sequence[Visit], start_m: FloatArray | None = None) -> float:
    """Sum of straight distances between consecutive visits (from ``start_m`` if given)."""
    total = 0.0
    here = None if start_m is None else np.asarray(start_m)
    for v in visits:
        if here is not None:
            total += float(np.linalg.norm(v.entry_m - here))
        here = v.exit_m
    return total


STRATEGIES = {"nearest": order_nearest, "bottom_up": order_bottom_up, "manual": order_manual}

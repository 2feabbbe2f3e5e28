"""Chains of components joined end to end, which the order keeps together.

In a piping system a pipe ends in a fitting port and the next pipe starts at the
fitting's other port: following such a chain costs no transit at all. A chain runs
through pipes and through fittings with exactly two joined ports (unions, elbows)
and stops at a branch (a tee, a cross) or a free end. The ordering treats each chain
as one node with two ends — a forced edge like a pipe's — so local search moves and
flips whole chains, which greedy search over single parts cannot find.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Link:
    """Component ``i`` meets component ``j``; for a pipe ``end_*`` is "a" (first point) or "b" (last)."""

    i: int
    end_i: str
    j: int
    end_j: str


def chains(is_fitting: Sequence[bool], links: Sequence[Link]) -> list[list[tuple[int, bool]]]:
    """Partition components ``0..n-1`` into chains ``[(component, entered_at_b), ...]`` in walking order.

    Every component appears in exactly one chain; a branch fitting is a chain of one.
    """
    n = len(is_fitting)
    attach: list[list[tuple[str, int, str]]] = [[] for _ in range(n)]  # (my end, other, other's end)
    for lk in links:
        attach[lk.i].append((lk.end_i, lk.j, lk.end_j))
        attach[lk.j].append((lk.end_j, lk.i, lk.end_i))
    chainable = [
        len(attach[k]) == 2 if is_fitting[k] else all(sum(1 for e, _, _ in attach[k] if e == end) <= 1 for end in "ab")
        for k in range(n)
    ]
    # Two slots per chainable component: a pipe's ends a and b, a fitting's two joined ports.
    slots: list[list[tuple[int, int] | None]] = [[None, None] for _ in range(n)]

    def slot_of(k: int, end: str, other: int) -> int:
        if not is_fitting[k]:
            return 0 if end == "a" else 1
        return next(s for s, (_, o, _) in enumerate(attach[k]) if o == other)

    for k in range(n):
        if not chainable[k]:
            continue
        for end, j, end_j in attach[k]:
            if chainable[j]:
                slots[k][slot_of(k, end, j)] = (j, slot_of(j, end_j, k))
    seen = [False] * n
    out: list[list[tuple[int, bool]]] = []

    def walk(k: int, entry_slot: int) -> list[tuple[int, bool]]:
        chain: list[tuple[int, bool]] = []
        while True:
            seen[k] = True
            chain.append((k, (not is_fitting[k]) and entry_slot == 1))
            nxt = slots[k][1 - entry_slot]
            if nxt is None or seen[nxt[0]]:
                return chain
            k, entry_slot = nxt

    for k in range(n):  # open chains start at a free slot
        if chainable[k] and not seen[k] and (slots[k][0] is None or slots[k][1] is None):
            out.append(walk(k, 0 if slots[k][0] is None else 1))
    for k in range(n):  # branches on their own; closed rings broken anywhere
        if not seen[k]:
            out.append(walk(k, 0) if chainable[k] else [(k, False)])
            seen[k] = True
    return out


def links_from_ports(
    pipe_ends_m: Sequence[tuple[int, np.ndarray, np.ndarray]],
    fitting_ports_m: Sequence[tuple[int, np.ndarray]],
    tol_m: float = 1e-4,
) -> list[Link]:
    """Links where a pipe end meets a fitting port (``(pipe, end_a, end_b)``, ``(fitting, ports (P, 3))``) or another pipe end."""
    from scipy.spatial import cKDTree

    pts: list[np.ndarray] = []
    owner: list[tuple[int, str]] = []
    for k, a, b in pipe_ends_m:
        pts += [a, b]
        owner += [(k, "a"), (k, "b")]
    for k, ports in fitting_ports_m:
        for p in ports:
            pts.append(p)
            owner.append((k, "a"))
    if not pts:
        return []
    tree = cKDTree(np.array(pts))
    links = []
    for u, v in sorted(tree.query_pairs(tol_m)):
        (i, ei), (j, ej) = owner[u], owner[v]
        if i != j:
            links.append(Link(i, ei, j, ej))
    return links

"""Stage 2: the visiting order — forced pipe edges, strategies, and quality against exact optima."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.chains import Link, chains
from planner.ordering import Node, Visit, lowest_point, order_bottom_up, order_manual, order_nearest, transit_length_m


def random_nodes(rng: np.random.Generator, n: int, pipe_share: float = 0.5) -> list[Node]:
    nodes = []
    for i in range(n):
        a = rng.random(3) * [1.0, 1.0, 0.5]
        b = a + (rng.normal(size=3) * 0.1 if rng.random() < pipe_share else 0.0)
        nodes.append(Node(f"c{i}", a, np.asarray(b, dtype=np.float64), index=i))
    return nodes


def brute_force_length(nodes: list[Node], start: np.ndarray) -> float:
    best = np.inf
    for perm in itertools.permutations(range(len(nodes))):
        for flips in itertools.product([False, True], repeat=len(nodes)):
            here = start
            total = 0.0
            for k, r in zip(perm, flips, strict=True):
                a, b = (nodes[k].end_b_m, nodes[k].end_a_m) if r else (nodes[k].end_a_m, nodes[k].end_b_m)
                total += float(np.linalg.norm(a - here))
                here = b
            best = min(best, total)
    return best


@pytest.mark.parametrize("seed", range(12))
def test_small_instances_reach_the_exact_optimum(seed: int) -> None:
    rng = np.random.default_rng(seed)
    nodes = random_nodes(rng, 5)
    start = rng.random(3)
    visits = order_nearest(nodes, start)
    assert transit_length_m(visits, start) == pytest.approx(brute_force_length(nodes, start), rel=1e-9, abs=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 60), st.integers(0, 10_000), st.sampled_from(["nearest", "bottom_up", "manual"]))
def test_every_node_once_and_pipes_keep_their_forced_edge(n: int, seed: int, strategy: str) -> None:
    nodes = random_nodes(np.random.default_rng(seed), n)
    fn = {"nearest": order_nearest, "bottom_up": order_bottom_up, "manual": order_manual}[strategy]
    visits = fn(nodes, None)
    assert sorted(v.component_id for v in visits) == sorted(nd.component_id for nd in nodes)
    by_id = {nd.component_id: nd for nd in nodes}
    for v in visits:
        nd = by_id[v.component_id]
        ends = {tuple(nd.end_a_m), tuple(nd.end_b_m)}
        # Entering at one end means leaving at the other.
        assert {tuple(v.entry_m), tuple(v.exit_m)} == ends


def test_local_search_on_a_grid_gets_near_the_known_optimum() -> None:
    # A k x k lattice of unit spacing has an optimal open path of k*k - 1 from a corner.
    k = 12
    rng = np.random.default_rng(0)
    pts = [np.array([i, j, 0.0]) for i in range(k) for j in range(k)]
    order = rng.permutation(len(pts))
    nodes = [Node(f"c{m}", pts[m], pts[m], index=m) for m in order]
    length = transit_length_m(order_nearest(nodes, np.zeros(3)), np.zeros(3))
    assert length <= 1.03 * (k * k - 1)


def test_local_search_improves_on_nearest_neighbour() -> None:
    from planner.ordering import _nearest_neighbour, _Tour

    rng = np.random.default_rng(0)
    nodes = random_nodes(rng, 400, pipe_share=0.3)
    start = lowest_point(nodes)
    order, rev = _nearest_neighbour(start, nodes)
    nn = _Tour(start, order, rev, nodes).length()
    assert transit_length_m(order_nearest(nodes, start), start) < 0.95 * nn


def test_the_kicks_shorten_a_converged_path_and_leave_a_consistent_tour() -> None:
    """The iterated local search after convergence: kept kicks shorten the path (the rejected ones are undone
    exactly), every node stays once with its forced edge, and positions match the order after the undos."""
    from planner.ordering import _best_split, _greedy_edges, _improve, _kick_and_search, _neighbour_lists, _Tour

    rng = np.random.default_rng(3)
    nodes = random_nodes(rng, 300, pipe_share=0.4)
    start = lowest_point(nodes)
    tour = _Tour(start, *_greedy_edges(start, nodes), nodes)
    lists = _neighbour_lists(tour)
    while _improve(tour, lists=lists) or _best_split(tour):
        pass
    converged = tour.length()
    kept = _kick_and_search(tour, lists, 600, deadline=float("inf"), seed=5)
    assert kept > 0
    assert tour.length() < 0.99 * converged
    assert sorted(tour.order) == list(range(len(nodes)))
    assert all(tour.pos[k] == p for p, k in enumerate(tour.order))
    again = _Tour(start, *_greedy_edges(start, nodes), nodes)
    while _improve(again, lists=lists) or _best_split(again):
        pass
    _kick_and_search(again, lists, 600, deadline=float("inf"), seed=5)
    assert (again.order, again.rev) == (tour.order, tour.rev)  # seeded: the same kicks, the same path


@pytest.mark.parametrize("seed", range(3))
def test_local_search_is_close_to_exact_on_nine_nodes(seed: int) -> None:
    from planner.ordering import _exact, _greedy_edges, _improve, _Tour

    rng = np.random.default_rng(100 + seed)
    nodes = random_nodes(rng, 9)
    start = rng.random(3)
    order, rev = _greedy_edges(start, nodes)
    tour = _Tour(start, order, rev, nodes)
    _improve(tour)
    exact = _Tour(start, *_exact(start, nodes), nodes).length()
    assert exact <= tour.length() + 1e-12
    assert tour.length() <= 1.1 * exact


def test_path_starts_at_the_given_start_or_the_lowest_point() -> None:
    rng = np.random.default_rng(3)
    nodes = random_nodes(rng, 30)
    start = np.array([0.5, 0.5, 2.0])
    first = order_nearest(nodes, start)[0]
    here = transit_length_m([first], start)
    assert here <= min(min(np.linalg.norm(nd.end_a_m - start), np.linalg.norm(nd.end_b_m - start)) for nd in nodes) + 0.5
    low = lowest_point(nodes)
    assert low[2] == min(min(nd.end_a_m[2], nd.end_b_m[2]) for nd in nodes)


def test_bottom_up_visits_layers_in_order() -> None:
    rng = np.random.default_rng(5)
    nodes = random_nodes(rng, 80, pipe_share=0.0)
    visits = order_bottom_up(nodes, None, layer_m=0.1)
    z = np.array([v.entry_m[2] for v in visits])
    layers = np.floor((z - z.min()) / 0.1)
    assert np.all(np.diff(layers) >= 0)


def test_manual_follows_order_hints_then_layout_order() -> None:
    nodes = [
        Node("a", np.zeros(3), np.zeros(3), None, 0),
        Node("b", np.ones(3), np.ones(3) * 2, 2, 1),
        Node("c", np.ones(3) * 3, np.ones(3) * 3, 1, 2),
        Node("d", np.ones(3) * 4, np.ones(3) * 4, None, 3),
    ]
    visits = order_manual(nodes, np.array([10.0, 10.0, 10.0]))
    assert [v.component_id for v in visits] == ["c", "b", "a", "d"]
    # b is entered at the end nearer to c's exit.
    assert tuple(visits[1].entry_m) == (2.0, 2.0, 2.0)


def test_chains_follow_pipes_through_unions_and_stop_at_tees() -> None:
    # pipe0 - union1 - pipe2 - tee3 (with pipe4 and pipe5 on its other ports)
    is_fitting = [False, True, False, True, False, False]
    links = [Link(0, "b", 1, "a"), Link(1, "a", 2, "a"), Link(2, "b", 3, "a"), Link(3, "a", 4, "a"), Link(3, "a", 5, "a")]
    groups = chains(is_fitting, links)
    flat = sorted(k for g in groups for k, _ in g)
    assert flat == list(range(6))
    as_sets = sorted(sorted(k for k, _ in g) for g in groups)
    assert [0, 1, 2] in as_sets and [3] in as_sets and [4] in as_sets and [5] in as_sets
    chain = next(g for g in groups if len(g) == 3)
    # Walking 0 -> 1 -> 2 enters pipe 2 at its "a" end; walking backwards enters at "b".
    assert chain in ([(0, False), (1, False), (2, False)], [(2, True), (1, False), (0, True)])


def _same_visits(a: list[Visit], b: list[Visit]) -> bool:
    return [(v.component_id, v.reversed) for v in a] == [(v.component_id, v.reversed) for v in b] and all(
        np.array_equal(x.entry_m, y.entry_m) and np.array_equal(x.exit_m, y.exit_m) for x, y in zip(a, b, strict=True)
    )


@pytest.fixture(autouse=True)
def _fresh_orders() -> None:
    """Each test sees the search happen: no order remembered from another test's job."""
    from planner.order_worker import forget_orders

    forget_orders()


def test_the_same_job_again_gets_the_remembered_order_without_a_second_search(monkeypatch: pytest.MonkeyPatch) -> None:
    """A re-plan of a layout, or the verification's straight-only baseline of the plan it checks, asks for the
    order of the same nodes: it is answered from memory (no worker is started); other nodes are searched."""
    from planner import order_worker

    monkeypatch.setattr(order_worker, "WORKER_MIN_NODES", 1)
    nodes, start = _worker_job(30)
    pending = order_worker.start_order("nearest", nodes, start, [], 10.0)
    assert pending.searching  # generation leaves the worker a core meanwhile
    first, in_worker = pending()
    assert in_worker
    assert not pending.searching  # and has both cores again once the answer is in

    def no_worker() -> None:
        raise AssertionError("a second search was started")

    monkeypatch.setattr(order_worker.Worker, "start", staticmethod(no_worker))
    pending = order_worker.start_order("nearest", nodes, start, [], 10.0)
    assert not pending.searching
    again, in_worker = pending()
    assert not in_worker and _same_visits(again, first)
    moved = [Node(nd.component_id, nd.end_a_m + 0.01, nd.end_b_m, index=nd.index) if k == 0 else nd for k, nd in enumerate(nodes)]
    with pytest.raises(AssertionError, match="second search"):
        order_worker.start_order("nearest", moved, start, [], 10.0)()


def _worker_job(n: int) -> tuple[list[Node], np.ndarray]:
    rng = np.random.default_rng(5)
    return random_nodes(rng, n), np.zeros(3)


def test_a_large_layout_is_ordered_by_a_worker_process_with_the_same_result(monkeypatch: pytest.MonkeyPatch) -> None:
    from planner import order_worker

    nodes, start = _worker_job(8)  # exact solver: the same order wherever it runs
    monkeypatch.setattr(order_worker, "WORKER_MIN_NODES", 1)
    visits, in_worker = order_worker.start_order("nearest", nodes, start, [], 1.0)()
    assert in_worker
    assert _same_visits(visits, order_nearest(nodes, start))


def test_a_failing_worker_falls_back_to_ordering_in_process(monkeypatch: pytest.MonkeyPatch) -> None:
    from planner import order_worker

    nodes, start = _worker_job(8)
    monkeypatch.setattr(order_worker, "WORKER_MIN_NODES", 1)
    monkeypatch.setattr(order_worker.sys, "executable", "/bin/false")  # starts, then exits 1 with no answer
    visits, in_worker = order_worker.start_order("nearest", nodes, start, [], 1.0)()
    assert not in_worker
    assert _same_visits(visits, order_nearest(nodes, start))


def test_a_worker_started_ahead_orders_the_job_and_an_unused_one_is_killed(monkeypatch: pytest.MonkeyPatch) -> None:
    from planner import order_worker

    nodes, start = _worker_job(8)
    monkeypatch.setattr(order_worker, "WORKER_MIN_NODES", 1)
    ahead = order_worker.Worker.start()
    assert ahead is not None
    visits, in_worker = order_worker.start_order("nearest", nodes, start, [], 1.0, ahead)()
    assert in_worker and ahead.process.returncode == 0
    assert _same_visits(visits, order_nearest(nodes, start))
    unused = order_worker.Worker.start()
    assert unused is not None
    unused.close()  # e.g. the layout failed validation before any order was asked for
    assert unused.process.returncode is not None  # gone, not left waiting for a job


def test_small_layouts_and_manual_orders_stay_in_process() -> None:
    from planner import order_worker

    nodes, start = _worker_job(20)
    assert order_worker.start_order("nearest", nodes, start, [], 1.0)()[1] is False
    assert order_worker.start_order("manual", nodes, start, [], 1.0)()[1] is False


def test_the_local_search_converges_before_its_time_budget_so_the_order_is_reproducible() -> None:
    """The default budget is a safety net, not the stopping rule: on the 5,000-fitting plant
    (about 3.5 s of search, more than the old 2 s budget) the same nodes give the same order."""
    from planner.catalog_file import builtin_catalog
    from planner.examples import electrolyzer
    from planner.layout_io import layout_from_data
    from planner.pipeline import PlanOptions, ordering_nodes, prepare

    layout, world = prepare(layout_from_data(electrolyzer(5000, seed=1)), builtin_catalog())
    nodes, links = ordering_nodes(world)
    default = order_nearest(nodes, layout.start_world_m, links, time_budget_s=PlanOptions().order_time_budget_s)
    unbounded = order_nearest(nodes, layout.start_world_m, links, time_budget_s=1e6)
    assert _same_visits(default, unbounded)


def test_a_hung_worker_is_killed_and_the_order_computed_in_process(monkeypatch: pytest.MonkeyPatch, tmp_path: Any) -> None:
    from planner import order_worker

    hang = tmp_path / "hang.sh"
    hang.write_text("#!/bin/sh\nexec sleep 600\n")
    hang.chmod(0o755)
    nodes, start = _worker_job(8)
    monkeypatch.setattr(order_worker, "WORKER_MIN_NODES", 1)
    monkeypatch.setattr(order_worker, "WORKER_GRACE_S", 0.5)
    monkeypatch.setattr(order_worker.sys, "executable", str(hang))
    visits, in_worker = order_worker.start_order("nearest", nodes, start, [], 0.1)()
    assert not in_worker
    assert _same_visits(visits, order_nearest(nodes, start))

"""Stage 2 in a worker process, so that ordering and stage 3 run at the same time.

The order's construction, candidate lists and re-splits are Python and numpy (its
moves and kicks are compiled, :mod:`planner.tour_search`), about a second on a large
plant, while generation and the collision checks need only the world frame. So on
a large layout the order is computed by a fresh interpreter (``python -m
planner.order_worker``, fed and answered by pickles over its pipes) and collected
when linking needs it. Not ``multiprocessing``: a fork would copy the locks of the
server's threads, and spawn would run the caller's unguarded script again.
Small layouts order in-process, where a worker's start-up would cost more than it
saves; if the worker cannot start or fails, the order is computed in-process.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import subprocess
import sys
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from planner.chains import Link
from planner.ordering import STRATEGIES, Node, Visit
from sniffpath.conventions import FloatArray

WORKER_MIN_NODES = 2_000
"""Order in a worker process from this many components on."""

WORKER_GRACE_S = 60.0
"""How long past its search budget a worker may take (start-up, pickles) before it is killed."""

Job = tuple[str, Sequence[Node], FloatArray | None, Sequence[Link], float]
"""(strategy, nodes, start, links, time budget in s): what is ordered."""

Wire = tuple[
    str, list[str], FloatArray, FloatArray, list[int | None], list[int], FloatArray | None, list[tuple[int, str, int, str]], float
]
"""A job as the worker is sent it: the nodes as columns (ids, ends a and b ``(N, 3)``, hints,
indices) and the links as tuples. Pickling 10,000 small objects with arrays inside took
longer than the order's start-up."""

Answer = tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]
"""The visits as columns: node positions ``(N,)``, reversed ``(N,)``, entries and exits ``(N, 3)``."""


def _order(job: Job) -> list[Visit]:
    strategy, nodes, start_m, links, budget_s = job
    return STRATEGIES[strategy](nodes, start_m, links, time_budget_s=budget_s)


def to_wire(job: Job) -> Wire:
    strategy, nodes, start_m, links, budget_s = job
    ends_a = np.array([nd.end_a_m for nd in nodes], dtype=np.float64).reshape(-1, 3)
    ends_b = np.array([nd.end_b_m for nd in nodes], dtype=np.float64).reshape(-1, 3)
    return (
        strategy,
        [nd.component_id for nd in nodes],
        ends_a,
        ends_b,
        [nd.order_hint for nd in nodes],
        [nd.index for nd in nodes],
        start_m,
        [(lk.i, lk.end_i, lk.j, lk.end_j) for lk in links],
        budget_s,
    )


def from_wire(wire: Wire) -> Job:
    strategy, ids, ends_a, ends_b, hints, indices, start_m, links, budget_s = wire
    nodes = [Node(c, ends_a[k], ends_b[k], hints[k], indices[k]) for k, c in enumerate(ids)]
    return strategy, nodes, start_m, [Link(*lk) for lk in links], budget_s


def to_answer(visits: Sequence[Visit], nodes: Sequence[Node]) -> Answer:
    position = {nd.component_id: k for k, nd in enumerate(nodes)}
    return (
        np.array([position[v.component_id] for v in visits], dtype=np.int64),
        np.array([v.reversed for v in visits], dtype=bool),
        np.array([v.entry_m for v in visits], dtype=np.float64).reshape(-1, 3),
        np.array([v.exit_m for v in visits], dtype=np.float64).reshape(-1, 3),
    )


def from_answer(answer: Answer, nodes: Sequence[Node]) -> list[Visit]:
    at, rev, entries, exits = answer
    return [
        Visit(nodes[k].component_id, r, entries[i].copy(), exits[i].copy())
        for i, (k, r) in enumerate(zip(at.tolist(), rev.tolist(), strict=True))
    ]


ANSWERS_KEPT = 4
"""Recent orders kept per process: the same job (a re-plan of a layout, the verification's straight-only
baseline of the plan it checks) gets the same answer without a second search."""
_answers: OrderedDict[bytes, Answer] = OrderedDict()
_answers_lock = threading.Lock()


def _job_key(job: Job) -> bytes:
    """A digest of everything the order depends on (the search is deterministic: fixed kicks, seeded)."""
    return hashlib.blake2b(pickle.dumps(to_wire(job), protocol=pickle.HIGHEST_PROTOCOL), digest_size=20).digest()


def _remembered(key: bytes) -> Answer | None:
    with _answers_lock:
        answer = _answers.get(key)
        if answer is not None:
            _answers.move_to_end(key)
        return answer


def _remember(key: bytes, visits: Sequence[Visit], nodes: Sequence[Node]) -> None:
    answer = to_answer(visits, nodes)
    with _answers_lock:
        _answers[key] = answer
        while len(_answers) > ANSWERS_KEPT:
            _answers.popitem(last=False)


def forget_orders() -> None:
    """Drop the remembered orders (tests that must see a search happen)."""
    with _answers_lock:
        _answers.clear()


def uses_worker(strategy: str, n_components: int) -> bool:
    """Whether a layout this size is ordered in a worker (the manual strategy only reads the layout)."""
    return strategy != "manual" and n_components >= WORKER_MIN_NODES


class Worker:
    """A worker interpreter started ahead of its job.

    Its start-up (importing numpy, scipy and the ordering code, about 0.4 s) then
    overlaps the caller's own work on the layout's frames. Close it when done: an
    unused or unfinished worker is killed.
    """

    def __init__(self, process: subprocess.Popen[bytes]) -> None:
        self.process = process

    @classmethod
    def start(cls) -> Worker | None:
        """A started worker, or None where this process may not start one (then order in-process)."""
        root = str(Path(__file__).resolve().parents[1])
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
        try:
            return cls(
                subprocess.Popen(
                    [sys.executable, "-m", "planner.order_worker"],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    env=env,
                )
            )
        except OSError:
            return None

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


class PendingOrder:
    """Stage 2 under way: calling it waits for the visits and says whether a worker computed them."""

    def __init__(self, collect: Callable[[], tuple[list[Visit], bool]], searching: Callable[[], bool] = lambda: False) -> None:
        self._collect = collect
        self._searching = searching

    @property
    def searching(self) -> bool:
        """A worker process is searching now (the caller may leave it a core until it is done)."""
        return self._searching()

    def __call__(self) -> tuple[list[Visit], bool]:
        return self._collect()


def _ready(visits: list[Visit]) -> PendingOrder:
    return PendingOrder(lambda: (visits, False))


def start_order(
    strategy: str,
    nodes: Sequence[Node],
    start_m: FloatArray | None,
    links: Sequence[Link],
    budget_s: float,
    worker: Worker | None = None,
) -> PendingOrder:
    """Start ordering; the returned call waits for the visits and says whether a worker computed them.

    ``worker``: one started beforehand (:meth:`Worker.start`) for a large layout; the
    caller closes it. Without one, a large layout starts its own.
    """
    job: Job = (strategy, list(nodes), start_m, list(links), budget_s)
    if not uses_worker(strategy, len(nodes)):
        return _ready(_order(job))
    key = _job_key(job)
    known = _remembered(key)
    if known is not None:
        return _ready(from_answer(known, job[1]))
    worker = worker or Worker.start()
    if worker is None:  # no processes allowed here: order in-process
        visits = _order(job)
        _remember(key, visits, job[1])
        return _ready(visits)
    process = worker.process
    answer: dict[str, bytes] = {}

    def talk() -> None:
        # communicate() in a thread: the pipes are drained while this process generates.
        answer["out"], answer["err"] = process.communicate(pickle.dumps(to_wire(job), protocol=pickle.HIGHEST_PROTOCOL))

    talker = threading.Thread(target=talk, name="order-worker", daemon=True)
    talker.start()

    def collect() -> tuple[list[Visit], bool]:
        talker.join(budget_s + WORKER_GRACE_S)
        if talker.is_alive():  # a hung worker: its search has a deadline, so something else is wrong
            process.kill()
            talker.join()
            return _order(job), False
        if process.returncode == 0:
            try:
                visits = from_answer(pickle.loads(answer["out"]), job[1])
            except (pickle.UnpicklingError, EOFError, ValueError, IndexError, TypeError):
                pass
            else:
                _remember(key, visits, job[1])
                return visits, True
        return _order(job), False  # the worker failed: its error is in answer["err"]; order here

    return PendingOrder(collect, talker.is_alive)


def main() -> int:
    """Worker side: read a pickled :data:`Job` on stdin, write the pickled visits to stdout."""
    job = from_wire(pickle.loads(sys.stdin.buffer.read()))
    sys.stdout.buffer.write(pickle.dumps(to_answer(_order(job), job[1]), protocol=pickle.HIGHEST_PROTOCOL))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Stage 2 in a worker process, so that ordering and stage 3 run at the same time.

The order's local search is pure Python and holds the GIL for seconds on a large
plant, while generation and the collision checks need only the world frame. So on
a large layout the order is computed by a fresh interpreter (``python -m
planner.order_worker``, fed and answered by pickles over its pipes) and collected
when linking needs it. Not ``multiprocessing``: a fork would copy the locks of the
server's threads, and spawn would run the caller's unguarded script again.
Small layouts order in-process, where a worker's start-up would cost more than it
saves; if the worker cannot start or fails, the order is computed in-process.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from planner.chains import Link
from planner.ordering import STRATEGIES, Node, Visit
from sniffpath.conventions import FloatArray

WORKER_MIN_NODES = 2_000
"""Order in a worker process from this many components on."""

WORKER_GRACE_S = 60.0
"""How long past its search budget a worker may take (start-up, pickles) before it is killed."""

Job = tuple[str, Sequence[Node], FloatArray | None, Sequence[Link], float]
"""(strategy, nodes, start, links, time budget in s): what the worker is sent."""


def _order(job: Job) -> list[Visit]:
    strategy, nodes, start_m, links, budget_s = job
    return STRATEGIES[strategy](nodes, start_m, links, time_budget_s=budget_s)


def start_order(
    strategy: str, nodes: Sequence[Node], start_m: FloatArray | None, links: Sequence[Link], budget_s: float
) -> Callable[[], tuple[list[Visit], bool]]:
    """Start ordering; the returned call waits for the visits and says whether a worker computed them.

    The manual strategy only reads the layout and always runs in-process.
    """
    job: Job = (strategy, list(nodes), start_m, list(links), budget_s)
    if strategy == "manual" or len(nodes) < WORKER_MIN_NODES:
        visits = _order(job)
        return lambda: (visits, False)
    root = str(Path(__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    try:
        worker = subprocess.Popen(
            [sys.executable, "-m", "planner.order_worker"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
        )
    except OSError:  # no processes allowed here: order in-process
        visits = _order(job)
        return lambda: (visits, False)
    answer: dict[str, bytes] = {}

    def talk() -> None:
        # communicate() in a thread: the pipes are drained while this process generates.
        answer["out"], answer["err"] = worker.communicate(pickle.dumps(job, protocol=pickle.HIGHEST_PROTOCOL))

    talker = threading.Thread(target=talk, name="order-worker", daemon=True)
    talker.start()

    def collect() -> tuple[list[Visit], bool]:
        talker.join(budget_s + WORKER_GRACE_S)
        if talker.is_alive():  # a hung worker: its search has a deadline, so something else is wrong
            worker.kill()
            talker.join()
            return _order(job), False
        if worker.returncode == 0:
            try:
                visits = pickle.loads(answer["out"])
            except (pickle.UnpicklingError, EOFError):
                pass
            else:
                return visits, True
        return _order(job), False  # the worker failed: its error is in answer["err"]; order here

    return collect


def main() -> int:
    """Worker side: read a pickled :data:`Job` on stdin, write the pickled visits to stdout."""
    job: Job = pickle.loads(sys.stdin.buffer.read())
    sys.stdout.buffer.write(pickle.dumps(_order(job), protocol=pickle.HIGHEST_PROTOCOL))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Pausing CPython's cyclic garbage collector while a plan is computed.

Planning allocates millions of small containers (segments, pose lists, tour and
transit bookkeeping) that stay alive until the plan is done. The generational
collector keeps re-scanning all of them as they pile up: on the 5,000-fitting
plant that was about a sixth of the planning time (bench/bench_planner.py).
Reference counting still frees every object that is not part of a cycle at once;
the few cycles made while planning wait until the collector runs again, when the
last plan in progress in this process finishes (plans may run on several threads
of the server, and ``gc.disable`` is process-wide, hence the count).
"""

from __future__ import annotations

import gc
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_lock = threading.Lock()
_active = 0
_was_enabled = False


@contextmanager
def collector_paused() -> Iterator[None]:
    """Run the body with the cyclic collector off; it is back on (if it was) once no paused body runs any more."""
    global _active, _was_enabled
    with _lock:
        if _active == 0:
            _was_enabled = gc.isenabled()
            gc.disable()
        _active += 1
    try:
        yield
    finally:
        with _lock:
            _active -= 1
            if _active == 0 and _was_enabled:
                gc.enable()

"""The cyclic collector is paused while plans are computed, and back on once the last one is done."""

from __future__ import annotations

import gc
import threading

from planner.catalog_file import builtin_catalog
from planner.collector import collector_paused
from planner.examples import paper_union
from planner.layout_io import layout_from_data
from planner.pipeline import PlanOptions, plan_layout


def test_planning_runs_with_the_collector_off_and_leaves_it_on() -> None:
    seen: list[bool] = []
    assert gc.isenabled()
    plan_layout(
        layout_from_data(paper_union()),
        builtin_catalog(),
        PlanOptions(repair=False),
        progress=lambda _: seen.append(gc.isenabled()),
    )
    assert seen and not any(seen)
    assert gc.isenabled()


def test_overlapping_plans_on_threads_turn_it_back_on_only_when_the_last_ends() -> None:
    first_in, release = threading.Event(), threading.Event()
    during: list[bool] = []

    def long_plan() -> None:
        with collector_paused():
            first_in.set()
            release.wait(10)

    t = threading.Thread(target=long_plan)
    t.start()
    first_in.wait(10)
    with collector_paused():
        during.append(gc.isenabled())
    during.append(gc.isenabled())  # the first plan still runs
    release.set()
    t.join(10)
    assert during == [False, False]
    assert gc.isenabled()


def test_a_collector_switched_off_by_the_caller_stays_off() -> None:
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_it_is_back_on_after_a_plan_that_fails() -> None:
    try:
        with collector_paused():
            raise ValueError("bad layout")
    except ValueError:
        pass
    assert gc.isenabled()

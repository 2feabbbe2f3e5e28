"""Two writers on one fitting type at the same time: one wins, the other is refused, nothing is lost.

Real concurrency: two threads, each with its own session (and, through the API,
its own app and engine), released together by a barrier. The winner's change
function holds its transaction open for a while, so the loser's write really
arrives while the winner's transaction is in flight.
"""

from __future__ import annotations

import dataclasses
import threading
import time
from collections.abc import Callable
from typing import Any

from db.engine import Database, connect
from db.errors import StaleVersionError
from db.fitting_types import find_fitting_type, update_fitting_type
from planner.catalog import FittingType
from tests.db_fixtures import EDITOR

UNION = "HyLok CUA-4-STEL"
HOLD_S = 0.3


def _run_together(workers: list[Callable[[], Any]]) -> list[Any]:
    """Run each worker in its own thread, started together; their results or exceptions, in order."""
    barrier = threading.Barrier(len(workers))
    results: list[Any] = [None] * len(workers)

    def run(i: int) -> None:
        barrier.wait()
        try:
            results[i] = workers[i]()
        except Exception as exc:
            results[i] = exc

    threads = [threading.Thread(target=run, args=(i,)) for i in range(len(workers))]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    return results


def test_two_concurrent_writers_one_wins_one_gets_a_conflict(seeded_database: Database) -> None:
    stored = find_fitting_type(seeded_database, UNION)
    assert stored is not None
    in_flight = threading.Event()

    def writer(note: str) -> Callable[[], Any]:
        own = connect(seeded_database.url)  # a second client: own engine, own connection

        def change(ft: FittingType) -> FittingType:
            in_flight.set()
            time.sleep(HOLD_S)  # keep the transaction open while the other writer tries
            return dataclasses.replace(ft, notes=note)

        def work() -> Any:
            try:
                return update_fitting_type(own, stored.id, stored.version, change)
            finally:
                own.dispose()

        return work

    started = time.monotonic()
    results = _run_together([writer("from A"), writer("from B")])
    elapsed = time.monotonic() - started

    winners = [r for r in results if not isinstance(r, Exception)]
    losers = [r for r in results if isinstance(r, Exception)]
    assert len(winners) == 1 and len(losers) == 1, results
    assert isinstance(losers[0], StaleVersionError) and losers[0].current == stored.version + 1
    assert in_flight.is_set() and elapsed < 10 * HOLD_S + 5
    final = find_fitting_type(seeded_database, UNION)
    assert final is not None and final.version == stored.version + 1
    assert final.fitting_type.notes == winners[0].fitting_type.notes  # the winner's change is stored whole
    assert final.fitting_type.sealing_features == stored.fitting_type.sealing_features

    # Nothing is lost: the loser reloads and applies its change on top of the winner's.
    retried = update_fitting_type(
        seeded_database, final.id, final.version, lambda ft: dataclasses.replace(ft, manufacturer=ft.manufacturer + " (rev)")
    )
    assert retried.version == stored.version + 2
    assert retried.fitting_type.notes == final.fitting_type.notes and retried.fitting_type.manufacturer.endswith("(rev)")


def test_two_concurrent_api_clients_patching_one_type(make_api_client: Callable[..., Any]) -> None:
    first, second = make_api_client(), make_api_client()  # two apps, two engines: two server processes
    (line,) = first.get("/api/fitting-types", params={"name": UNION}).json()
    url = f"/api/fitting-types/{line['id']}"

    results = _run_together(
        [
            lambda: first.patch(url, json={"version": line["version"], "notes": "client 1"}, headers=EDITOR),
            lambda: second.patch(url, json={"version": line["version"], "notes": "client 2"}, headers=EDITOR),
        ]
    )

    codes = sorted(r.status_code for r in results)
    assert codes == [200, 409], [r.text for r in results]
    winner = next(r for r in results if r.status_code == 200).json()
    loser = next(r for r in results if r.status_code == 409).json()
    assert loser["current_version"] == line["version"] + 1
    stored = first.get(url).json()
    assert stored["version"] == line["version"] + 1 and stored["notes"] == winner["notes"]

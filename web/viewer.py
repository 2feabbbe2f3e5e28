"""The viser guidance server: one per app, bound to loopback, relayed by FastAPI (``/viewer``).

viser runs its own HTTP + websocket server on its own port (DESIGN.md §7);
:mod:`server.routers.viewer` serves its page under ``/viewer/`` and relays its
websocket so one port serves everything. The hub keeps one
:class:`web.guidance.GuidanceSession` per viser client (client-scoped scene and
GUI), prepared plans shared between them, and one thread that ticks every session
at :data:`web.guidance.TICK_HZ`.

The plan a browser opens comes from its page, ``/viewer/plans/ID/``: viser's
client opens its websocket on the page's own path, so the relay of that browser
knows the plan. viser tells the hub of a new browser (``on_client_connect``) but
not which connection it came on, so the relays let one browser at a time through
the gate between opening its upstream connection and viser announcing it
(:meth:`ViewerHub.expect_client`): the client viser announces then is that
browser, whatever other tabs or browsers do meanwhile.
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import viser

from db import documents
from db.engine import Database
from web.guidance import TICK_HZ, GuidanceSession
from web.scene import PlanCache

log = logging.getLogger(__name__)

OPTIONS_MAX_AGE_S = 10.0
"""How long the hub keeps its list of stored plans for the dropdown."""

VISER_INDEX = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
"""The built viser client (one self-contained page, shipped in the wheel)."""


@dataclass
class ClientClaim:
    """A relayed browser waiting for viser to announce it: the plan it asked for, and its client id once known."""

    plan_id: int | None
    loop: asyncio.AbstractEventLoop
    announced: asyncio.Event = field(default_factory=asyncio.Event)
    client_id: int | None = None


class ViewerHub:
    """The viser server with a guidance session per connected browser."""

    def __init__(self, database: Database, host: str = "127.0.0.1") -> None:
        self.database = database
        self.plans = PlanCache(database)
        self.sessions: dict[int, GuidanceSession] = {}
        self._lock = threading.Lock()
        self._pending: ClientClaim | None = None
        self._options: tuple[float, tuple[str, ...]] | None = None
        self._options_lock = threading.Lock()
        self.connect_gate = asyncio.Lock()
        """Held by a relay from opening its upstream connection until viser announces the client (or a timeout)."""
        self.server = viser.ViserServer(host=host, port=0, label="SniffPath guidance", verbose=False)
        self.server.gui.configure_theme(show_share_button=False, show_logo=False)
        self.server.scene.set_up_direction("+z")
        self.server.scene.configure_default_lights(True, cast_shadow=False)  # shadows cost a software renderer most of its frame
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick_loop, name="sniffpath-viewer-tick", daemon=True)
        self._ticker.start()

    @property
    def port(self) -> int:
        """The port viser actually bound (it moves on if the asked one is taken)."""
        return int(self.server.get_port())

    def plan_options(self, must_hold: int | None = None) -> tuple[str, ...]:
        """Stored plans for the dropdown, newest first: ``"ID: name"``.

        The list (names only, no documents) is kept for :data:`OPTIONS_MAX_AGE_S`;
        it is read again sooner if it does not hold plan ``must_hold``.
        """
        with self._options_lock:
            now = time.monotonic()
            cached = self._options
            fresh = cached is not None and bool(cached[1]) and now - cached[0] < OPTIONS_MAX_AGE_S
            if cached is not None and fresh and (must_hold is None or any(o.split(":")[0] == str(must_hold) for o in cached[1])):
                return cached[1]
            options = tuple(f"{i}: {name}" for i, name in reversed(documents.plan_names(self.database)))
            self._options = (now, options)
            return options

    def expect_client(self, plan_id: int | None) -> ClientClaim:
        """The next client viser announces asked for ``plan_id`` (call while holding :attr:`connect_gate`)."""
        claim = ClientClaim(plan_id, asyncio.get_running_loop())
        with self._lock:
            self._pending = claim
        return claim

    def forget(self, claim: ClientClaim) -> None:
        """Stop waiting for ``claim`` (announced or timed out)."""
        with self._lock:
            if self._pending is claim:
                self._pending = None

    def _claim_of(self, client: viser.ClientHandle) -> ClientClaim | None:
        with self._lock:
            claim, self._pending = self._pending, None
        if claim is not None:
            claim.client_id = client.client_id
            claim.loop.call_soon_threadsafe(claim.announced.set)
        return claim

    def _connected(self, client: viser.ClientHandle) -> None:
        claim = self._claim_of(client)
        try:
            session = GuidanceSession(self, client, claim.plan_id if claim is not None else None)
        except Exception:
            log.exception("viewer: could not set up the guidance for client %s", client.client_id)
            return
        with self._lock:
            self.sessions[client.client_id] = session

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self.sessions.pop(client.client_id, None)

    def session(self, client_id: int) -> GuidanceSession | None:
        with self._lock:
            return self.sessions.get(client_id)

    def _tick_loop(self) -> None:
        period = 1.0 / TICK_HZ
        last = time.monotonic()
        while not self._stop.wait(max(0.0, period - (time.monotonic() - last))):
            now = time.monotonic()
            dt, last = min(now - last, 0.5), now
            with self._lock:
                sessions = list(self.sessions.values())
            for s in sessions:
                try:
                    s.tick(dt)
                except Exception:
                    log.exception("viewer: tick failed for client %s", s.client.client_id)

    def stop(self) -> None:
        self._stop.set()
        self.server.stop()

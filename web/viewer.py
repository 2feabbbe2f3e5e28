"""The viser guidance server: one per app, bound to loopback, relayed by FastAPI (``/viewer``).

viser runs its own HTTP + websocket server on its own port (DESIGN.md §7);
:mod:`server.routers.viewer` serves its page under ``/viewer/`` and relays its
websocket so one port serves everything. The hub keeps one
:class:`web.guidance.GuidanceSession` per viser client (client-scoped scene and
GUI), prepared plans shared between them, and one thread that ticks every session
at :data:`web.guidance.TICK_HZ`.

The plan a browser opens comes from ``/viewer/?plan=ID``: the page sets a cookie
that the relayed websocket carries, and the relay passes it to viser as the
query of its upstream connection.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from urllib.parse import parse_qs, urlsplit

import viser

from db import documents
from db.engine import Database
from web.guidance import TICK_HZ, GuidanceSession
from web.scene import PlanCache

log = logging.getLogger(__name__)

VISER_INDEX = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"
"""The built viser client (one self-contained page, shipped in the wheel)."""


class ViewerHub:
    """The viser server with a guidance session per connected browser."""

    def __init__(self, database: Database, host: str = "127.0.0.1") -> None:
        self.database = database
        self.plans = PlanCache(database)
        self.sessions: dict[int, GuidanceSession] = {}
        self._lock = threading.Lock()
        self.server = viser.ViserServer(host=host, port=0, label="SniffPath guidance", verbose=False)
        self.server.gui.configure_theme(show_share_button=False, show_logo=False)
        self.server.scene.set_up_direction("+z")
        self.server.on_client_connect(self._connected)
        self.server.on_client_disconnect(self._disconnected)
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick_loop, name="sniffpath-viewer-tick", daemon=True)
        self._ticker.start()

    @property
    def port(self) -> int:
        """The port viser actually bound (it moves on if the asked one is taken)."""
        return int(self.server.get_port())

    def plan_options(self) -> tuple[str, ...]:
        """Stored plans for the dropdown, newest first: ``"ID: name"``."""
        return tuple(f"{s.id}: {s.name}" for s in reversed(documents.list_plans(self.database)))

    def _requested_plan(self, client: viser.ClientHandle) -> int | None:
        try:  # the relay put ?plan=ID on the upstream connection (viser keeps its connections privately)
            connection = self.server._websock_server._live_connections[client.client_id]
            query = parse_qs(urlsplit(connection.request.path).query)  # type: ignore[union-attr]
            return int(query["plan"][0])
        except (AttributeError, KeyError, IndexError, ValueError, TypeError):
            return None

    def _connected(self, client: viser.ClientHandle) -> None:
        try:
            session = GuidanceSession(self, client)
            plan_id = self._requested_plan(client)
            if plan_id is not None:
                session.select_plan(plan_id)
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

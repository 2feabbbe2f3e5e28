"""The app served in this process on a free loopback port, in a thread: for benchmarks and browser tests.

``sniffpath serve`` runs uvicorn in the foreground; this runs the same server where
the caller goes on (drives a browser, times requests) and stops it afterwards.
"""

from __future__ import annotations

import socket
import threading
import time
import urllib.request
from types import TracebackType
from typing import Any


class BackgroundServer:
    """uvicorn serving ``app`` on 127.0.0.1 at a port the kernel picks, until :meth:`stop`.

    It is returned once ``ready_path`` answers (within ``timeout_s``, else RuntimeError).
    """

    def __init__(self, app: Any, ready_path: str = "/api/health", timeout_s: float = 20.0) -> None:
        import uvicorn

        self.app = app
        sock = socket.socket()
        sock.bind(("127.0.0.1", 0))
        self.base_url = f"http://127.0.0.1:{sock.getsockname()[1]}"
        self._server = uvicorn.Server(uvicorn.Config(app, log_level="warning", ws="websockets-sansio"))
        self._thread = threading.Thread(target=self._server.run, kwargs={"sockets": [sock]}, daemon=True)
        self._thread.start()
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                urllib.request.urlopen(self.base_url + ready_path, timeout=1)
                return
            except OSError:
                if time.monotonic() > deadline or not self._thread.is_alive():
                    self.stop()
                    raise RuntimeError(
                        f"the server at {self.base_url} did not answer {ready_path} within {timeout_s:g} s"
                    ) from None
                time.sleep(0.1)

    def stop(self, timeout_s: float = 10.0) -> None:
        self._server.should_exit = True
        self._thread.join(timeout=timeout_s)

    def __enter__(self) -> BackgroundServer:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()

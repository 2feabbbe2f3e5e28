"""``sniffpath serve``: the web app — REST API, pages, offline API docs and the guidance viewer — on one port.

Migrates and seeds the database first (as ``sniffpath run`` does), binds to
loopback by default and prints the address. Without an editor token in
``SNIFFPATH_API_TOKENS`` it makes one for this run and puts it in the printed
address (``#token=...``: the part after ``#`` stays in the browser, which keeps
it for the pages' writes).
"""

from __future__ import annotations

import argparse
import contextlib
import secrets
import sys
from typing import Any

from sniffpath.cli import CliError
from sniffpath.cli.output import progress

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8000


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "serve",
        help="serve the web app (pages, REST API, docs, 3D guidance viewer) on one port",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_server_arguments(p)
    p.add_argument(
        "--database-url", default=None, help="SQLAlchemy URL (default: SNIFFPATH_DATABASE_URL or sqlite:///data/sniffpath.db)"
    )
    p.set_defaults(func=run)


def add_server_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default=DEFAULT_HOST, help=f"address to bind (default {DEFAULT_HOST}: this machine only)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"port (default {DEFAULT_PORT}; 0 picks a free one)")


def prepare(database_url: str) -> None:
    """Create the SQLite folder, migrate to the newest schema, add the missing seed entries."""
    from db.engine import connect, ensure_sqlite_folder
    from db.migrate import upgrade
    from db.seed import seed

    ensure_sqlite_folder(database_url)
    upgrade(database_url)
    db = connect(database_url)
    try:
        report = seed(db)
    finally:
        db.dispose()
    progress(
        f"database: {db.url.split('@')[-1]} ({len(report.fitting_types.created)} fitting types and "
        f"{len(report.sensor_profiles.created)} sensor profiles seeded)"
    )


def settings_with_editor_token(**overrides: Any) -> tuple[Any, str | None]:
    """Settings from the environment; plus a fresh editor token for this run when none is configured."""
    from sniffpath.settings import get_settings

    settings = get_settings(**overrides)
    if "editor" in settings.token_roles().values() or "admin" in settings.token_roles().values():
        return settings, None
    token = secrets.token_urlsafe(24)
    existing = settings.api_tokens.get_secret_value().strip(", ")
    spec = f"{existing},{token}:editor" if existing else f"{token}:editor"
    return get_settings(**overrides, api_tokens=spec), token


def serve(settings: Any, host: str, port: int, token: str | None) -> int:
    """Run the app until interrupted; prints the address (with the run's token, if one was made)."""
    import socket

    import uvicorn

    from server.app import create_app

    if not 0 <= port <= 65535:
        raise CliError(f"--port must be between 0 and 65535, got {port}")
    app = create_app(settings)
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        raise CliError(f"cannot listen on {host}:{port}: {exc.strerror}") from None
    bound = sock.getsockname()[1]
    shown = f"[{host}]" if ":" in host else host
    address = f"http://{shown}:{bound}/"
    print(f"SniffPath is running at {address}" + (f"#token={token}" if token else ""), flush=True)
    print(f"  viewer {address}viewer/   API docs {address}docs   (Ctrl+C stops)", flush=True)
    if token:
        progress("an editor token was made for this run (SNIFFPATH_API_TOKENS sets your own); the printed address carries it")
    if host not in ("127.0.0.1", "localhost", "::1"):
        progress(f"warning: bound to {host}: other machines can reach this server")
    config = uvicorn.Config(app, log_level="warning", ws="websockets-sansio" if _has_sansio() else "auto")
    server = uvicorn.Server(config)
    with contextlib.suppress(KeyboardInterrupt):
        server.run(sockets=[sock])
    sys.stdout.flush()
    return 0


def _has_sansio() -> bool:
    try:
        from uvicorn.protocols.websockets import websockets_sansio_impl  # noqa: F401
    except ImportError:
        return False
    return True


def run(args: argparse.Namespace) -> int:
    overrides = {"database_url": args.database_url} if args.database_url else {}
    settings, token = settings_with_editor_token(**overrides)
    prepare(settings.database_url)
    return serve(settings, args.host, args.port, token)

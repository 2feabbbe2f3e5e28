"""Container files: the compose file and Dockerfile are checked as data, and docker/start.sh is run for real.

Docker cannot run here, so the files are parsed (and ``docker compose config`` runs
where the client has the compose plugin); the start script is the same one the
image's entrypoint runs, so starting it on a free loopback port against a fresh
SQLite file and reading ``/api/health`` exercises what the container does.
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path
from typing import Any

import pytest
import yaml

from tests.conftest import ROOT

DOCKER = ROOT / "docker"


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    data: dict[str, Any] = yaml.safe_load((DOCKER / "compose.yaml").read_text(encoding="utf-8"))
    return data


def test_compose_has_the_app_postgres_a_named_volume_and_healthchecks(compose: dict[str, Any]) -> None:
    services = compose["services"]
    assert set(services) == {"app", "db"}
    db, app = services["db"], services["app"]
    assert db["image"].startswith("postgres:")
    assert "pgdata" in compose["volumes"]
    assert any(v.split(":")[0] == "pgdata" and v.split(":")[1] == "/var/lib/postgresql/data" for v in db["volumes"])
    for service in (db, app):
        assert service["healthcheck"]["test"], service
    assert "/api/health" in " ".join(app["healthcheck"]["test"])
    assert app["depends_on"]["db"]["condition"] == "service_healthy"
    assert app["build"] == {"context": "..", "dockerfile": "docker/Dockerfile"}


def test_compose_runs_production_and_has_no_default_secrets(compose: dict[str, Any]) -> None:
    app_env = compose["services"]["app"]["environment"]
    db_env = compose["services"]["db"]["environment"]
    assert app_env["SNIFFPATH_ENVIRONMENT"] == "production"
    assert app_env["SNIFFPATH_DATABASE_URL"].startswith("postgresql+psycopg://sniffpath:")
    assert app_env["SNIFFPATH_DATABASE_URL"].endswith("@db:5432/sniffpath")
    assert app_env["SNIFFPATH_VIEWER_HOST"] == "127.0.0.1"
    # ${VAR:?message}: compose refuses to start without the secret; there is no default to forget.
    for value in (db_env["POSTGRES_PASSWORD"], app_env["SNIFFPATH_API_TOKENS"], app_env["SNIFFPATH_DATABASE_URL"]):
        assert re.search(r"\$\{[A-Z_]+:\?[^}]+\}", value), value
    assert all(p.startswith("127.0.0.1:") for p in compose["services"]["app"]["ports"])  # a TLS proxy goes in front


def test_compose_config_where_the_client_can(compose: dict[str, Any]) -> None:
    docker = shutil.which("docker")
    if docker is None or subprocess.run([docker, "compose", "version"], capture_output=True).returncode != 0:
        pytest.skip("no docker compose client here; the file is checked as YAML above")
    env = {**os.environ, "POSTGRES_PASSWORD": "p" * 24, "SNIFFPATH_API_TOKENS": "t" * 32 + ":admin"}
    proc = subprocess.run([docker, "compose", "-f", str(DOCKER / "compose.yaml"), "config"], capture_output=True, env=env)
    assert proc.returncode == 0, proc.stderr


def test_the_dockerfile_is_small_and_runs_the_start_script_as_a_user() -> None:
    lines = [ln.strip() for ln in (DOCKER / "Dockerfile").read_text(encoding="utf-8").splitlines()]
    instructions = [ln for ln in lines if ln and not ln.startswith("#") and re.match(r"^[A-Z]+\s", ln)]
    assert instructions[0] == "FROM python:3.11-slim"
    users = [ln.split()[1] for ln in instructions if ln.startswith("USER ")]
    assert users and users[-1] not in ("root", "0")
    last_user = max(i for i, ln in enumerate(instructions) if ln.startswith("USER "))
    assert not any(ln.startswith("RUN ") for ln in instructions[last_user:]), "nothing runs as root after USER"
    assert instructions[-1] == 'ENTRYPOINT ["/app/docker/start.sh"]'
    assert any(ln.startswith("HEALTHCHECK") for ln in instructions)
    assert "COPY docker/start.sh ./docker/start.sh" in instructions
    script = (DOCKER / "start.sh").read_text(encoding="utf-8")
    assert os.access(DOCKER / "start.sh", os.X_OK)
    assert "exec uvicorn --factory server.app:create_app" in script and "sniffpath db upgrade" in script
    ignore = (DOCKER / "Dockerfile.dockerignore").read_text(encoding="utf-8")
    assert "**/.venv" in ignore and "**/.git" in ignore


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


@pytest.mark.slow
def test_the_start_script_migrates_seeds_and_serves_health(tmp_path: Path) -> None:
    port = _free_port()
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
        "SNIFFPATH_DATABASE_URL": f"sqlite:///{tmp_path / 'smoke.db'}",
        "SNIFFPATH_HOST": "127.0.0.1",
        "SNIFFPATH_PORT": str(port),
        "SNIFFPATH_API_TOKENS": "smoke-admin-token:admin",
        "SNIFFPATH_LOG_LEVEL": "warning",
    }
    log = (tmp_path / "server.log").open("w")
    proc = subprocess.Popen([str(DOCKER / "start.sh")], cwd=tmp_path, env=env, stdout=log, stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 90
        status, body = 0, b""
        while time.monotonic() < deadline:
            assert proc.poll() is None, (tmp_path / "server.log").read_text()
            try:
                status, body = _get(f"http://127.0.0.1:{port}/api/health")
                break
            except OSError:
                time.sleep(0.3)
        assert status == 200, (status, body, (tmp_path / "server.log").read_text())
        assert b'"status":"ok"' in body
        status, body = _get(f"http://127.0.0.1:{port}/api/fitting-types")
        assert status == 200 and b"HyLok" in body  # seeded on start
    finally:
        proc.terminate()  # start.sh exec'd uvicorn: this is the server itself
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
    assert proc.returncode in (0, -15), (tmp_path / "server.log").read_text()

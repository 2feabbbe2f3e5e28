"""Shared fixtures: paths, the CLI runner, catalogs."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@dataclass
class CliResult:
    code: int
    stdout: str
    stderr: str


def run_cli(*args: str, cwd: Path | None = None, timeout: float = 300) -> CliResult:
    """Run the real ``sniffpath`` console script in a subprocess."""
    exe = Path(sys.executable).with_name("sniffpath")
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    return CliResult(proc.returncode, proc.stdout, proc.stderr)


@pytest.fixture
def cli() -> type[CliResult] | object:
    return run_cli


# Database fixtures (SQLite always; PostgreSQL too when SNIFFPATH_TEST_POSTGRES_URL is set).
from tests.db_fixtures import (  # noqa: E402
    catalog_api,
    database,
    database_url,
    db_dump,
    make_api_client,
    migrated_url,
    postgres_server,
    seeded_database,
    seeded_url,
    sqlite_templates,
)

__all__ = [
    "catalog_api",
    "database",
    "database_url",
    "db_dump",
    "make_api_client",
    "migrated_url",
    "postgres_server",
    "seeded_database",
    "seeded_url",
    "sqlite_templates",
]

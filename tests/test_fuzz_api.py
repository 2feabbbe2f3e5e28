"""Schemathesis against the app's own OpenAPI schema: no 5xx, and every response matches its schema.

In process against the ASGI app, on a seeded SQLite file of its own, with an admin
token on every request (admin may do all, so every write is exercised past the
access check). Bounded examples per operation with a fixed seed (``derandomize``),
so a run is repeatable and stays well under 90 s; a failure prints the case.
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, Phase, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_schema_conformance,
    status_code_conformance,
)

from db.engine import sqlite_url

ADMIN_TOKEN = "fuzz-admin-token-not-a-secret"
HEADERS = {"Authorization": f"Bearer {ADMIN_TOKEN}"}
MAX_EXAMPLES = 25
HEAVY_EXAMPLES = 8
CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_schema_conformance]
HEAVY = ("/api/plans", "/api/simulate")
"""Operations that plan or simulate: fewer examples (each valid one runs the pipeline)."""


@pytest.fixture(scope="module")
def fuzz_app(tmp_path_factory: pytest.TempPathFactory, sqlite_templates: dict[str, Path]) -> Iterator[Any]:
    from server.app import create_app
    from sniffpath.settings import get_settings

    path = tmp_path_factory.mktemp("fuzz") / "fuzz.db"
    shutil.copyfile(sqlite_templates["seeded"], path)
    app = create_app(get_settings(database_url=sqlite_url(path), api_tokens=f"{ADMIN_TOKEN}:admin"))
    yield app
    app.state.database.dispose()


def _aim_at_existing_rows(case: Any) -> None:
    """Point half of the generated ids at rows that exist (the seed's 1..3) and formats at real ones.

    Random 32-bit ids almost always miss (404); mapping them deterministically keeps
    the run repeatable while the routes' real work (updates, deletes, exports) gets
    fuzzed bodies too.
    """
    from planner.exports import FORMATS

    params = case.path_parameters or {}
    for name, value in list(params.items()):
        if name.endswith("_id") and isinstance(value, int) and value % 2 == 0:
            params[name] = 1 + value % 3
        if name == "format" and isinstance(value, str) and len(value) % 2 == 0:
            params[name] = FORMATS[len(value) % len(FORMATS)]


def _operations(app: Any) -> list[Any]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    return [result.ok() for result in schema.get_all_operations()]


@pytest.mark.slow
def test_no_server_errors_and_responses_match_the_schema(fuzz_app: Any) -> None:
    operations = _operations(fuzz_app)
    assert len(operations) >= 15, [op.label for op in operations]
    failures: list[str] = []
    for operation in operations:
        heavy = any(operation.path.startswith(p) for p in HEAVY) and operation.method.upper() != "GET"

        @given(case=operation.as_strategy())
        @settings(
            max_examples=HEAVY_EXAMPLES if heavy else MAX_EXAMPLES,
            derandomize=True,  # a fixed seed: the same cases every run
            deadline=None,
            database=None,
            phases=[Phase.explicit, Phase.generate],
            suppress_health_check=list(HealthCheck),
        )
        def run(case: Any) -> None:
            _aim_at_existing_rows(case)
            case.call_and_validate(headers=HEADERS, checks=CHECKS)

        try:
            run()
        except Exception as exc:  # collect every operation's failure, then report them all
            failures.append(f"{operation.label}: {type(exc).__name__}: {str(exc)[:3000]}")
    assert not failures, "\n\n".join(failures)

"""Exception handlers: every refusal is a JSON body ``{"detail": [{"path": ..., "message": ...}]}``.

- :class:`planner.errors.InputError` (bad input found by the core or ``db/``) -> 422;
- FastAPI's ``RequestValidationError`` -> 422, same shape, paths as in the request
  body (``sealing_features[0].params``), or ``query.version`` for other sources;
- :class:`db.errors.NotFoundError` -> 404;
- :class:`db.errors.ConflictError` -> 409 (a stale version adds ``current_version``;
  a type in use adds ``used_by`` with the layouts and plans).
"""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request, status
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import DataError

from db.errors import ConflictError, InUseError, NotFoundError, StaleVersionError
from planner.errors import InputError, format_loc, message_for
from server.schemas.common import NAME_PATTERN

SOURCES_SHOWN = ("query", "path", "header", "cookie")


def problem_dicts_from_validation(exc: RequestValidationError) -> list[dict[str, str]]:
    """Readable problems from FastAPI's errors: the body's own field paths, other sources prefixed."""
    out: list[dict[str, str]] = []
    seen: set[tuple[str, str]] = set()
    for err in exc.errors():
        loc = list(err.get("loc", ()))
        if loc and loc[0] == "body":
            loc = loc[1:]
        path = format_loc(loc, frozenset({"parametric", "mesh"}))
        message = message_for(err)
        if err.get("type") == "string_pattern_mismatch" and (err.get("ctx") or {}).get("pattern") == NAME_PATTERN:
            message = "must not contain control characters"
        if err.get("type") == "json_invalid":
            # FastAPI puts the character offset where the path would be.
            reason = (err.get("ctx") or {}).get("error", "JSON decode error")
            path, message = "", f"malformed JSON at character {loc[0] if loc else '?'}: {reason}"
        if (path, message) not in seen:
            seen.add((path, message))
            out.append({"path": path, "message": message})
    return out


def _body(problems: list[dict[str, str]], **extra: Any) -> dict[str, Any]:
    return {"detail": problems, **extra}


async def _input_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, InputError)
    return JSONResponse(_body(exc.as_dicts()), status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)


async def _validation_error(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return JSONResponse(_body(problem_dicts_from_validation(exc)), status_code=status.HTTP_422_UNPROCESSABLE_CONTENT)


async def _not_found(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, NotFoundError)
    return JSONResponse(_body(exc.as_dicts()), status_code=status.HTTP_404_NOT_FOUND)


async def _conflict(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ConflictError)
    extra: dict[str, Any] = {}
    if isinstance(exc, StaleVersionError):
        extra["current_version"] = exc.current
    if isinstance(exc, InUseError):
        extra["used_by"] = {
            "layouts": [{"id": i, "name": n} for i, n in exc.layouts],
            "plans": [{"id": i, "name": n} for i, n in exc.plans],
        }
    return JSONResponse(_body(exc.as_dicts(), **extra), status_code=status.HTTP_409_CONFLICT)


async def _data_error(request: Request, exc: Exception) -> JSONResponse:
    # Backstop for values a backend refuses that validation let through (PostgreSQL
    # refuses NUL characters in text, say): still bad input, never a 500.
    assert isinstance(exc, DataError)
    reason = str(exc.orig).splitlines()[0] if exc.orig is not None else "invalid value"
    return JSONResponse(
        _body([{"path": "", "message": f"the database refused a value: {reason}"}]),
        status_code=status.HTTP_422_UNPROCESSABLE_CONTENT,
    )


def install_error_handlers(app: FastAPI) -> None:
    """Register the handlers above on ``app``."""
    app.add_exception_handler(DataError, _data_error)
    app.add_exception_handler(InputError, _input_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(NotFoundError, _not_found)
    app.add_exception_handler(ConflictError, _conflict)

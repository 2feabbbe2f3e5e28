"""Why a database operation was refused, independent of HTTP (the server maps these to status codes).

Bad input itself is a :class:`planner.errors.InputError` (the server answers 422);
the errors here are about the state of the database: a missing row (404), a name
that is taken, a stale version or a type still in use (409).
"""

from __future__ import annotations

from collections.abc import Sequence

from planner.errors import Problem


class CatalogError(Exception):
    """Base class: a refused operation on the feature database, with field-path problems."""

    def __init__(self, problems: Sequence[Problem]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(str(p) for p in self.problems))

    def as_dicts(self) -> list[dict[str, str]]:
        return [{"path": p.path, "message": p.message} for p in self.problems]


class NotFoundError(CatalogError):
    """No row with that key."""

    def __init__(self, what: str, key: object) -> None:
        super().__init__([Problem("", f"no {what} {key!r}")])
        self.what = what
        self.key = key


class ConflictError(CatalogError):
    """The request is valid but clashes with what is stored (a taken name, say)."""


class StaleVersionError(ConflictError):
    """Someone else changed the row since the client read it; nothing was changed."""

    def __init__(self, what: str, key: object, sent: int, current: int) -> None:
        super().__init__(
            [
                Problem(
                    "version",
                    f"{what} {key!r} is at version {current}, the request was based on version {sent}; reload and retry",
                )
            ]
        )
        self.sent = sent
        self.current = current


class InUseError(ConflictError):
    """A fitting type that stored layouts or plans use cannot be deleted or renamed."""

    def __init__(
        self, fitting_type: str, action: str, layouts: Sequence[tuple[int, str]], plans: Sequence[tuple[int, str]]
    ) -> None:
        users = []
        if layouts:
            users.append("layouts " + ", ".join(f"{name!r} (id {i})" for i, name in layouts))
        if plans:
            users.append("plans " + ", ".join(f"{name!r} (id {i})" for i, name in plans))
        super().__init__([Problem("", f"cannot {action} fitting type {fitting_type!r}: used by stored {'; '.join(users)}")])
        self.layouts = list(layouts)
        self.plans = list(plans)

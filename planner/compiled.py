"""The planner's C extensions (planner/_tour_search.c, planner/_clearance.c): the message where one is not built."""

from __future__ import annotations


def not_built(name: str, exc: ImportError) -> ImportError:
    """The ImportError to raise when ``planner.<name>`` did not import: how to build it."""
    return ImportError(
        f"planner.{name} is not built: run `make install` (or `pip install -e .`), which compiles planner/{name}.c "
        f"and needs a C compiler and the Python headers ({exc})"
    )

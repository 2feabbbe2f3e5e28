"""The HTTP layer: FastAPI app, routers, settings and dependencies.

Thin: translates requests into calls of the core and ``db/`` and nothing else.
May import everything below it and FastAPI; never viser (that is ``web/``).
"""

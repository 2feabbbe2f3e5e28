"""Browser pages and the viser guidance viewer.

Thin: translates browser and viewer events into calls of the core. May import
everything below it, FastAPI and viser.
"""

"""The planning pipeline: from a piping layout to one verified probe trajectory.

Holds the layout format and its loader, the feature-catalog protocol the database
implements, world-frame geometry, ordering, per-component generation, linking,
verification and exports.

May import: ``rules``, ``simulator``, ``sniffpath.conventions``, numpy, scipy,
pydantic, pyyaml and trimesh. Never FastAPI, SQLAlchemy or viser.
"""

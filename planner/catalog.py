"""Fitting types and their sealing features as the planner sees them, and the catalog protocol.

A fitting type is described once, in its own component frame (metres; main tube
axis along local +x, see ``sniffpath.conventions``), and every instance in a layout
reuses it through its pose. The registry data (name, manufacturer, kind, tube size,
ports) is kept apart from the product data (body geometry, sealing features), as
the study's database requirements ask.

Sealing features are generic primitives: a ``kind`` and typed parameters. Only the
circle exists so far; a new primitive is one more class in :data:`PRIMITIVE_KINDS`,
with no change to the storage schema (``db/`` stores ``kind`` + a parameter dict).

The planner never talks to a database: it receives a :class:`FeatureCatalog`.
``db/`` implements it; :class:`InMemoryCatalog` serves tests and files.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np

from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray, any_perpendicular, check_unit_vector, check_vector3, length_from_m, m_from_length

FITTING_KINDS: tuple[str, ...] = ("union", "elbow", "tee", "cross", "reducer", "valve", "other")


@dataclass(frozen=True)
class CirclePrimitive:
    """A sealing circle: where gas escapes around a joint (component frame, metres).

    ``leak_share`` is the fraction of the fitting's leak assumed to leave here, used
    to weight the ensemble in verification; ``surface_normal`` is not stored because
    a circle's outward normal at each point is radial.
    """

    kind: ClassVar[str] = "circle"
    centre_m: tuple[float, float, float]
    radius_m: float
    axis: tuple[float, float, float]

    PARAM_NAMES: ClassVar[tuple[str, ...]] = ("centre", "radius", "axis")
    LENGTH_PARAMS: ClassVar[tuple[str, ...]] = ("centre", "radius")

    @classmethod
    def from_params(cls, params: Mapping[str, Any], units: str = "m") -> CirclePrimitive:
        """Build from a parameter dict (lengths in ``units``); ValueError names the bad parameter."""
        missing = [f"{key}: field required" for key in cls.PARAM_NAMES if key not in params]
        extra = [f"{key}: unknown parameter for a circle" for key in sorted(set(params) - set(cls.PARAM_NAMES))]
        if missing or extra:
            raise ValueError("; ".join(missing + extra))
        try:
            centre = m_from_length(check_vector3(params["centre"], "centre"), units)
        except (ValueError, TypeError) as exc:
            raise ValueError(f"centre: {exc}") from None
        radius_in = params["radius"]
        if isinstance(radius_in, bool) or not isinstance(radius_in, (int, float)):
            raise ValueError(f"radius: must be a number, got {radius_in!r}")
        radius = float(m_from_length(float(radius_in), units))
        if not np.isfinite(radius) or radius <= 0:
            raise ValueError(f"radius: must be > 0, got {radius_in!r}")
        try:
            axis = check_unit_vector(params["axis"], "axis")
        except (ValueError, TypeError) as exc:
            raise ValueError(f"axis: {exc}") from None
        return cls(
            (float(centre[0]), float(centre[1]), float(centre[2])),
            radius,
            (float(axis[0]), float(axis[1]), float(axis[2])),
        )

    def to_params(self, units: str = "m") -> dict[str, Any]:
        """The parameter dict, lengths in ``units``."""
        return {
            "centre": length_from_m(self.centre_m, units).tolist(),
            "radius": float(length_from_m(self.radius_m, units)),
            "axis": list(self.axis),
        }

    def bounds_m(self) -> FloatArray:
        """Axis-aligned bounds ``(2, 3)`` of the circle."""
        axis = np.asarray(self.axis)
        extent = self.radius_m * np.sqrt(np.clip(1.0 - axis**2, 0.0, 1.0))
        c = np.asarray(self.centre_m)
        return np.stack([c - extent, c + extent])

    def sample(self, n: int) -> tuple[FloatArray, FloatArray]:
        """``n`` points on the circle and their outward radial normals, both ``(n, 3)``.

        The angle starts at a deterministic perpendicular of the axis and turns
        right-handed about it.
        """
        axis = np.asarray(self.axis)
        u = any_perpendicular(axis)
        w = np.cross(axis, u)
        phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
        normals = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w
        return np.asarray(self.centre_m) + self.radius_m * normals, normals


Primitive = CirclePrimitive
PRIMITIVE_KINDS: dict[str, type[CirclePrimitive]] = {"circle": CirclePrimitive}


def primitive_from(kind: str, params: Mapping[str, Any], units: str = "m") -> Primitive:
    """The typed primitive for a stored ``kind`` + parameter dict; ValueError if unknown or invalid."""
    try:
        cls = PRIMITIVE_KINDS[kind]
    except KeyError:
        known = ", ".join(sorted(PRIMITIVE_KINDS))
        raise ValueError(f"kind: unknown sealing primitive {kind!r}; known: {known}") from None
    return cls.from_params(params, units)


@dataclass(frozen=True)
class SealingFeature:
    """One sealing feature of a fitting type: an id unique within the type, and its geometry."""

    id: str
    primitive: Primitive
    leak_share: float = 1.0
    label: str = ""


@dataclass(frozen=True)
class Port:
    """Where a tube enters the fitting: position and outward direction (component frame)."""

    name: str
    position_m: tuple[float, float, float]
    direction: tuple[float, float, float]


@dataclass(frozen=True)
class BodySection:
    """One solid of a parametric body: a cylinder or a hexagonal prism between two points.

    For a hex, ``radius_m`` is half the width across flats (what catalogues give).
    """

    shape: str  # "cylinder" | "hex"
    start_m: tuple[float, float, float]
    end_m: tuple[float, float, float]
    radius_m: float


@dataclass(frozen=True)
class ParametricBody:
    sections: tuple[BodySection, ...]

    def bounds_m(self) -> FloatArray:
        """Axis-aligned bounds ``(2, 3)`` (min, max) of the body, conservatively using each section's circumradius."""
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        for s in self.sections:
            r = s.radius_m * (2 / np.sqrt(3) if s.shape == "hex" else 1.0)
            for p in (np.asarray(s.start_m), np.asarray(s.end_m)):
                lo = np.minimum(lo, p - r)
                hi = np.maximum(hi, p + r)
        return np.stack([lo, hi])


@dataclass(frozen=True)
class MeshBody:
    """An uploaded body mesh (STL, OBJ or GLB bytes), in the component frame, metres."""

    file_format: str
    data: bytes = field(repr=False)


@dataclass(frozen=True)
class FittingType:
    """A fitting type: registry data plus product data (body and sealing features)."""

    name: str
    kind: str
    tube_od_m: float
    manufacturer: str = ""
    ports: tuple[Port, ...] = ()
    body: ParametricBody | MeshBody | None = None
    sealing_features: tuple[SealingFeature, ...] = ()
    approximate: bool = False
    notes: str = ""

    def feature(self, feature_id: str) -> SealingFeature:
        for f in self.sealing_features:
            if f.id == feature_id:
                return f
        raise KeyError(f"fitting type {self.name!r} has no sealing feature {feature_id!r}")


@runtime_checkable
class FeatureCatalog(Protocol):
    """What the planner needs from a feature database."""

    def fitting_type(self, name: str) -> FittingType | None:
        """The fitting type of that name, or None."""
        ...

    def fitting_type_names(self) -> list[str]:
        """All fitting-type names, sorted."""
        ...

    def sensor_profile(self, name: str) -> SensorProfile | None:
        """The sensor profile of that name, or None."""
        ...

    def sensor_profile_names(self) -> list[str]:
        """All sensor-profile names, sorted."""
        ...


class InMemoryCatalog:
    """A :class:`FeatureCatalog` held in dictionaries (tests, catalogue files)."""

    def __init__(self, fitting_types: Iterable[FittingType] = (), sensor_profiles: Iterable[SensorProfile] = ()) -> None:
        self._fittings = {f.name: f for f in fitting_types}
        self._sensors = {s.name: s for s in sensor_profiles}

    def fitting_type(self, name: str) -> FittingType | None:
        return self._fittings.get(name)

    def fitting_type_names(self) -> list[str]:
        return sorted(self._fittings)

    def sensor_profile(self, name: str) -> SensorProfile | None:
        return self._sensors.get(name)

    def sensor_profile_names(self) -> list[str]:
        return sorted(self._sensors)

"""The layout file format ``sniffpath.layout/1``: pydantic models, in the file's units.

A layout lists the components of a piping system with their pose and type. Lengths
are in the layout's ``units`` ("mm" by default, "m" allowed); angles in degrees
(``roll_deg``); directions and quaternions must be unit (within
``TOL.unit_norm_input``) and are normalised. :func:`planner.layout_io.load_layout`
reads a file into a :class:`LayoutFile` and :mod:`planner.model` converts it to SI
once.

Validation here is structural: shapes, finiteness, unit vectors, duplicate ids,
degenerate polylines. Whether a ``fitting_type`` exists is checked at plan time
against the feature catalog (:func:`planner.model.check_fitting_types`).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from sniffpath.conventions import TOL

LAYOUT_FORMAT = "sniffpath.layout/1"

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Vec3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]


def _unit(v: list[float], what: str) -> list[float]:
    norm = math.sqrt(sum(c * c for c in v))
    if norm < TOL.length_m:
        raise PydanticCustomError("zero_vector", "{what} must not be the zero vector", {"what": what})
    if abs(norm - 1.0) > TOL.unit_norm_input:
        raise PydanticCustomError(
            "not_unit",
            "{what} must have norm 1 (± {tol}), got norm {norm}",
            {"what": what, "tol": f"{TOL.unit_norm_input:g}", "norm": f"{norm:.4g}"},
        )
    return [c / norm for c in v]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Attributes(_Strict):
    """Optional per-component steering of the generation."""

    mode: Literal["auto", "straight", "plunging"] = Field(
        "auto", description="Path choice: 'auto' follows the rules; the others override them."
    )
    force: bool = Field(False, description="Accept a mode override that breaks the rules; the plan then records a warning.")
    access_direction: Vec3 | None = Field(None, description="Unit vector: the side the probe may approach from (world frame).")
    order_hint: Annotated[int, Field(ge=0)] | None = Field(
        None, description="Position in the visiting order for strategy 'manual' (lower first)."
    )

    @field_validator("access_direction")
    @classmethod
    def _access_unit(cls, v: list[float] | None) -> list[float] | None:
        return None if v is None else _unit(v, "access_direction")


class Pipe(_Strict):
    """A straight or bent tube given by its axis polyline."""

    id: Annotated[str, Field(min_length=1, max_length=200)]
    type: Literal["pipe"]
    outer_diameter: Annotated[FiniteFloat, Field(gt=0)] = Field(description="Tube outer diameter, layout units.")
    axis: list[Vec3] = Field(min_length=2, description="Axis polyline, at least 2 points, layout units.")
    bend_radius: Annotated[FiniteFloat, Field(gt=0)] | None = Field(
        None, description="Centre-line bend radius at the polyline's corners, layout units."
    )
    attributes: Attributes = Field(default_factory=Attributes)

    @model_validator(mode="after")
    def _polyline(self) -> Pipe:
        pts = np.asarray(self.axis, dtype=np.float64)
        seg = np.diff(pts, axis=0)
        length = np.linalg.norm(seg, axis=1)
        # The smallest sensible segment is a thousandth of the tube diameter.
        tiny = max(self.outer_diameter * 1e-3, 0.0)
        for i, ell in enumerate(length):
            if ell <= tiny:
                raise PydanticCustomError(
                    "zero_length_segment",
                    "segment {i}->{j} has zero length (points {i} and {j} coincide)",
                    {"i": i, "j": i + 1},
                )
        direction = seg / length[:, None]
        cos_limit = math.cos(math.radians(TOL.doubled_back_deg))
        for i in range(len(direction) - 1):
            if float(np.dot(direction[i], direction[i + 1])) < cos_limit:
                raise PydanticCustomError(
                    "doubled_back",
                    "the polyline doubles back on itself at point {j}",
                    {"j": i + 1},
                )
        if self.bend_radius is not None:
            for i in range(len(direction) - 1):
                turn = math.acos(max(-1.0, min(1.0, float(np.dot(direction[i], direction[i + 1])))))
                need = self.bend_radius * math.tan(turn / 2)
                room = min(
                    length[i] if i == 0 else length[i] / 2, length[i + 1] if i + 1 == len(length) - 1 else length[i + 1] / 2
                )
                if need > room + 1e-9:
                    raise PydanticCustomError(
                        "bend_too_tight",
                        "bend_radius {r} needs {need} of straight run on each side of point {j}, only {room} available",
                        {"r": f"{self.bend_radius:g}", "need": f"{need:.3g}", "room": f"{room:.3g}", "j": i + 1},
                    )
        return self


class Pose(_Strict):
    """Where a fitting sits: position plus either a quaternion or an axis direction with a roll.

    The fitting's main axis is its local +x. With ``axis`` + ``roll_deg``, local +z
    points as close to world up as the axis allows at roll 0 (see
    ``sniffpath.conventions.R_world_component_from_axis_roll``).
    """

    position: Vec3
    quaternion_wxyz: Annotated[list[FiniteFloat], Field(min_length=4, max_length=4)] | None = Field(
        None, description="Unit quaternion, scalar first (w, x, y, z)."
    )
    axis: Vec3 | None = Field(None, description="Unit vector: the fitting's main axis in the world frame.")
    roll_deg: FiniteFloat | None = Field(None, description="Rotation about the axis, degrees (only with 'axis').")

    @field_validator("quaternion_wxyz")
    @classmethod
    def _quat_unit(cls, v: list[float] | None) -> list[float] | None:
        if v is None:
            return None
        norm = math.sqrt(sum(c * c for c in v))
        if abs(norm - 1.0) > TOL.unit_norm_input:
            raise PydanticCustomError(
                "not_unit",
                "quaternion must have norm 1 (± {tol}), got norm {norm}",
                {"tol": f"{TOL.unit_norm_input:g}", "norm": f"{norm:.4g}"},
            )
        return [c / norm for c in v]

    @field_validator("axis")
    @classmethod
    def _axis_unit(cls, v: list[float] | None) -> list[float] | None:
        return None if v is None else _unit(v, "axis")

    @model_validator(mode="after")
    def _one_orientation(self) -> Pose:
        if (self.quaternion_wxyz is None) == (self.axis is None):
            raise PydanticCustomError(
                "orientation_choice", "give exactly one of 'quaternion_wxyz' or 'axis' (with optional 'roll_deg')"
            )
        if self.roll_deg is not None and self.axis is None:
            raise PydanticCustomError("roll_without_axis", "'roll_deg' goes with 'axis', not with 'quaternion_wxyz'")
        return self


class Fitting(_Strict):
    """A fitting instance: a type from the feature database placed at a pose."""

    id: Annotated[str, Field(min_length=1, max_length=200)]
    type: Literal["fitting"]
    fitting_type: Annotated[str, Field(min_length=1)] = Field(description="Name of an entry of the feature database.")
    pose: Pose
    attributes: Attributes = Field(default_factory=Attributes)


Component = Annotated[Pipe | Fitting, Field(discriminator="type")]


class MountingSurface(_Strict):
    """A plane the probe cannot pass (a wall, a rack plate): the free side is where ``normal`` points."""

    id: Annotated[str, Field(min_length=1)] | None = None
    point: Vec3
    normal: Vec3

    @field_validator("normal")
    @classmethod
    def _normal_unit(cls, v: list[float]) -> list[float]:
        return _unit(v, "normal")


class LayoutFile(_Strict):
    """A SniffPath piping layout (``sniffpath.layout/1``)."""

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        title="SniffPath layout",
        json_schema_extra={"$id": "https://sniffpath.invalid/schema/layout-1.json"},
    )

    format: Literal["sniffpath.layout/1"] = Field(description="Format and version of this file.")
    name: Annotated[str, Field(min_length=1, max_length=200)]
    units: Literal["mm", "m"] = Field("mm", description="Unit of every length in this file.")
    strategy: Literal["nearest", "bottom_up", "manual"] = Field("nearest", description="How to order the components.")
    start: Vec3 | None = Field(None, description="Where the inspection starts; default: the lowest component.")
    mounting_surfaces: list[MountingSurface] = Field(default_factory=list)
    components: list[Component] = Field(min_length=1)

    @field_validator("format", mode="before")
    @classmethod
    def _format(cls, v: object) -> object:
        if v != LAYOUT_FORMAT:
            raise PydanticCustomError(
                "format_version",
                "unsupported format {got}; this version of SniffPath reads '{want}'",
                {"got": repr(v), "want": LAYOUT_FORMAT},
            )
        return v

    @model_validator(mode="after")
    def _unique_ids(self) -> LayoutFile:
        first: dict[str, int] = {}
        for i, c in enumerate(self.components):
            if c.id in first:
                # Raised as a plain ValueError so the loader can attach the path.
                raise DuplicateIdError(i, c.id, first[c.id])
            first[c.id] = i
        return self


class DuplicateIdError(ValueError):
    """Two components share an id; carries where, so the message can name the field path."""

    def __init__(self, index: int, component_id: str, first_index: int) -> None:
        super().__init__(f"duplicate id {component_id!r} (first used by components[{first_index}])")
        self.index = index
        self.component_id = component_id
        self.first_index = first_index

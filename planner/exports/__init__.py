"""Export a :class:`planner.plan.Plan` for AR headsets, collaborative robots and ROS.

:func:`export_plan` is the one entry point (CLI, REST and the ``plan`` command use
it). Formats, frames and units are documented per module and in ``docs/exports.md``:

============== ============================================ =========================
format         what                                         module
============== ============================================ =========================
json           native ``sniffpath.plan/1`` (world frame)    :mod:`planner.plan`
csv            one named-column row per pose                :mod:`planner.exports.csv`
ros-posearray  ``geometry_msgs/msg/PoseArray`` YAML + speeds :mod:`planner.exports.ros`
ros-path       ``nav_msgs/msg/Path`` YAML + speeds           :mod:`planner.exports.ros`
urscript       UR ``movel`` program                         :mod:`planner.exports.urscript`
glb            glTF 2.0 binary: meshes, path, pose nodes    :mod:`planner.exports.gltf`
============== ============================================ =========================

Every format except ``json`` can be given in the world frame or relative to a
reference component of the plan's layout (``frame=<component id>``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from numpy.typing import ArrayLike

from planner.catalog import FeatureCatalog
from planner.errors import InputError, Problem
from planner.exports.frames import WORLD, plan_layout, poses_in_frame
from planner.model import PipeSpec
from planner.plan import Plan, plan_to_json
from sniffpath.conventions import transform_points

FORMATS: Final = ("json", "csv", "ros-posearray", "ros-path", "urscript", "glb")
UNITS: Final = ("m", "mm")


@dataclass(frozen=True)
class ExportResult:
    """An exported file: its bytes, media type and file-name suffix, and an optional sidecar file.

    ``sidecar`` (ROS formats: per-pose speeds, ``sniffpath.pose_speeds/1`` YAML) is
    written next to the main file with ``sidecar_suffix``.
    """

    data: bytes
    media_type: str
    filename_suffix: str
    sidecar: bytes | None = None
    sidecar_suffix: str | None = None
    sidecar_media_type: str | None = None


MEDIA_TYPES: Final = {
    "json": ("application/json", ".plan.json"),
    "csv": ("text/csv; charset=utf-8", ".csv"),
    "ros-posearray": ("application/yaml", ".posearray.yaml"),
    "ros-path": ("application/yaml", ".path.yaml"),
    "urscript": ("text/plain; charset=utf-8", ".script"),
    "glb": ("model/gltf-binary", ".glb"),
}
SIDECAR_SUFFIX: Final = ".speeds.yaml"


def _check_options(fmt: str, frame: str, units: str, base: object, tool_offset: object) -> None:
    problems = []
    if fmt not in FORMATS:
        problems.append(Problem("format", f"unknown export format {fmt!r}; known: {', '.join(FORMATS)}"))
    if units not in UNITS:
        problems.append(Problem("units", f"unknown units {units!r}; known: {', '.join(UNITS)}"))
    elif units != "m" and fmt != "csv":
        problems.append(Problem("units", f"only csv can be written in {units!r}; {fmt} is in metres by its standard"))
    if fmt == "json" and frame != WORLD:
        problems.append(Problem("frame", "the native sniffpath.plan/1 file is always in the world frame; choose another format"))
    if fmt != "urscript":
        for name, value in (("base", base), ("tool_offset", tool_offset)):
            if value is not None:
                problems.append(Problem(name, f"applies to urscript only, not to {fmt}"))
    if problems:
        raise InputError(problems)


def export_plan(
    plan: Plan,
    fmt: str,
    *,
    frame: str = WORLD,
    units: str = "m",
    base: ArrayLike | None = None,
    tool_offset: ArrayLike | None = None,
    catalog: FeatureCatalog | None = None,
    acceleration_m_s2: float | None = None,
    blend_radius_m: float = 0.0,
) -> ExportResult:
    """Export ``plan`` as ``fmt`` (one of :data:`FORMATS`).

    Parameters
    ----------
    frame
        "world", or the id of a component of the plan's layout: poses are then given
        as ``T_component_world · T_world_probe``.
    units
        "m" or "mm", csv only (every other format is in metres by its standard).
    base, tool_offset
        urscript only: the robot base's pose in the output frame (``T_frame_base``)
        and the TCP's pose on the flange (``T_flange_tcp``), each a ``(4, 4)``
        transform or a UR pose ``[x, y, z, rx, ry, rz]`` (m, rad).
    catalog
        glb only: where fitting bodies come from (default: the built-in seed catalogue).
    acceleration_m_s2, blend_radius_m
        urscript only: ``a`` of every ``movel`` and the blend radius (0: none).

    Raises :class:`planner.errors.InputError` naming the offending option.
    """
    _check_options(fmt, frame, units, base, tool_offset)
    media_type, suffix = MEDIA_TYPES[fmt]
    if fmt == "json":
        text = plan_to_json(plan)
        return ExportResult(text.encode("utf-8"), media_type, suffix)

    poses = poses_in_frame(plan, frame)
    if fmt == "csv":
        from planner.exports.csv import plan_csv

        return ExportResult(plan_csv(plan, poses, units), media_type, suffix)
    if fmt in ("ros-posearray", "ros-path"):
        from planner.exports import ros

        if fmt == "ros-posearray":
            msg, msg_type = ros.pose_array_msg(poses), ros.POSE_ARRAY
        else:
            msg, msg_type = ros.path_msg(plan, poses), ros.PATH
        sidecar = ros.dump_sidecar(ros.speed_sidecar(plan, poses, msg_type))
        return ExportResult(ros.dump_yaml(msg), media_type, suffix, sidecar, SIDECAR_SUFFIX, "application/yaml")
    if fmt == "urscript":
        from planner.exports.urscript import DEFAULT_ACCELERATION_M_S2, T_from_pose_input, plan_urscript

        data = plan_urscript(
            plan,
            poses,
            T_frame_base=T_from_pose_input(base, "base"),
            T_flange_tcp=None if tool_offset is None else T_from_pose_input(tool_offset, "tool_offset"),
            acceleration_m_s2=DEFAULT_ACCELERATION_M_S2 if acceleration_m_s2 is None else acceleration_m_s2,
            blend_radius_m=blend_radius_m,
        )
        return ExportResult(data, media_type, suffix)

    assert fmt == "glb"
    from planner.catalog_file import builtin_catalog
    from planner.exports.gltf import plan_glb
    from planner.meshes import layout_meshes

    layout = plan_layout(plan)
    try:
        meshes = layout_meshes(layout, catalog if catalog is not None else builtin_catalog())
    except KeyError as exc:
        raise InputError([Problem("layout", str(exc.args[0]))]) from None
    for mesh in meshes.values():
        mesh.vertices = transform_points(poses.T_frame_world, mesh.vertices)
    types = {c.id: "pipe" if isinstance(c, PipeSpec) else "fitting" for c in layout.components}
    return ExportResult(plan_glb(plan, poses, meshes, types), media_type, suffix)

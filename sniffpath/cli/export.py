"""``sniffpath export PLAN --format FMT -o FILE``: write a plan for AR, robots or ROS.

PLAN is a ``sniffpath.plan/1`` JSON file. ROS formats also write their per-pose
speed sidecar next to FILE (``x.path.yaml`` → ``x.path.speeds.yaml``) unless
``--sidecar`` names another file. :func:`write_export` is shared with ``sniffpath
plan ... --format``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sniffpath.cli import CliError
from sniffpath.cli.output import progress

FORMAT_HELP = (
    "json: native sniffpath.plan/1; csv: one row per pose (named columns); "
    "ros-posearray / ros-path: ROS 2 geometry_msgs/PoseArray or nav_msgs/Path YAML + speed sidecar; "
    "urscript: Universal Robots movel program; glb: glTF 2.0 binary (+Y up) for AR"
)


def _ur_pose(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected x,y,z,rx,ry,rz (numbers, m and rad), got {text!r}") from None
    if len(values) != 6:
        raise argparse.ArgumentTypeError(f"expected 6 comma-separated numbers x,y,z,rx,ry,rz, got {len(values)}")
    return values


def add_export_options(p: argparse.ArgumentParser, *, with_format: bool = True, with_catalog: bool = True) -> None:
    """The options every command that exports shares (``export`` and ``plan``)."""
    from planner.exports import FORMATS

    if with_format:
        p.add_argument("--format", "-f", required=True, choices=FORMATS, help=FORMAT_HELP)
    p.add_argument(
        "--frame",
        default="world",
        help="output frame: 'world' (default) or the id of a layout component the poses are given relative to",
    )
    p.add_argument("--units", default="m", choices=("m", "mm"), help="csv: lengths and speed in metres (default) or millimetres")
    p.add_argument(
        "--base",
        type=_ur_pose,
        help="urscript: robot base pose in the output frame, x,y,z,rx,ry,rz (m, rad); write --base=-0.5,... for a leading minus",
    )
    p.add_argument("--tool-offset", type=_ur_pose, help="urscript: TCP on the flange for set_tcp, x,y,z,rx,ry,rz (m, rad)")
    p.add_argument("--acceleration", type=float, help="urscript: movel acceleration a in m/s^2 (default 0.5)")
    p.add_argument(
        "--blend-radius", type=float, default=0.0, help="urscript: movel blend radius r in m (default 0: stop at each pose)"
    )
    if with_catalog:
        p.add_argument("--catalog", help="glb: catalogue file for fitting bodies; default: the built-in seed catalogue")
    p.add_argument("--sidecar", help="ROS formats: where the per-pose speed sidecar goes (default: next to the output)")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export",
        help="export a plan for AR headsets, robots and ROS",
        description="Export a sniffpath.plan/1 file as JSON, CSV, ROS 2 YAML, URScript or glTF (.glb). See docs/exports.md.",
    )
    p.add_argument("plan", help="plan file (sniffpath.plan/1 JSON)")
    p.add_argument("-o", "--output", help="file to write; default: stdout (not for glb on a terminal)")
    add_export_options(p)
    p.set_defaults(func=run)


def sidecar_path(output: str, suffix: str) -> Path:
    """``x.path.yaml`` → ``x.path.speeds.yaml``; a name without an extension just gets ``suffix``."""
    path = Path(output)
    return path.with_suffix(suffix) if path.suffix else path.with_name(path.name + suffix)


def write_export(result: object, output: str | None, sidecar: str | None = None) -> None:
    """Write an :class:`planner.exports.ExportResult` to ``output`` (or stdout) and its sidecar."""
    from planner.exports import ExportResult

    assert isinstance(result, ExportResult)
    if output is None or output == "-":
        if result.media_type == "model/gltf-binary" and sys.stdout.isatty():
            raise CliError("glb is binary: give -o FILE (or redirect stdout)")
        sys.stdout.buffer.write(result.data)
        sys.stdout.flush()
    else:
        path = Path(output)
        if not path.parent.exists():
            raise CliError(f"{output}: folder {path.parent} does not exist")
        path.write_bytes(result.data)
        progress(f"wrote {output}")
    if result.sidecar is not None:
        assert result.sidecar_suffix is not None
        if sidecar is None and (output is None or output == "-"):
            progress("speed sidecar not written: give -o FILE or --sidecar FILE")
            return
        side = Path(sidecar) if sidecar is not None else sidecar_path(str(output), result.sidecar_suffix)
        if not side.parent.exists():
            raise CliError(f"{side}: folder {side.parent} does not exist")
        side.write_bytes(result.sidecar)
        progress(f"wrote {side} (per-pose speeds)")


def export_kwargs(args: argparse.Namespace) -> dict[str, object]:
    """The keyword arguments of :func:`planner.exports.export_plan` from parsed options."""
    catalog = None
    if getattr(args, "catalog", None):
        from planner.catalog_file import catalog_from_file

        catalog = catalog_from_file(args.catalog)
    return {
        "frame": args.frame,
        "units": args.units,
        "base": args.base,
        "tool_offset": args.tool_offset,
        "catalog": catalog,
        "acceleration_m_s2": args.acceleration,
        "blend_radius_m": args.blend_radius,
    }


def load_plan_file(path: str) -> object:
    """Read a ``sniffpath.plan/1`` JSON file into a :class:`planner.plan.Plan`; InputError says what is wrong."""
    from planner.errors import InputError, Problem
    from planner.plan import plan_from_dict

    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError([Problem("", "no such file")], path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError([Problem("", f"cannot read: {exc}")], path) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError([Problem("", f"malformed JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}")], path) from None
    return plan_from_dict(data, path)


def run(args: argparse.Namespace) -> int:
    from planner.exports import export_plan
    from planner.plan import Plan

    plan = load_plan_file(args.plan)
    assert isinstance(plan, Plan)
    opts = export_kwargs(args)
    # Options that do not apply are refused by export_plan; argparse defaults are not options given.
    if args.format != "urscript":
        opts.pop("acceleration_m_s2")
        opts.pop("blend_radius_m")
    result = export_plan(plan, args.format, **opts)  # type: ignore[arg-type]
    write_export(result, args.output, args.sidecar)
    if args.output not in (None, "-"):
        progress(f"  {plan.n_poses} poses, {len(plan.segments)} segments, format {args.format}, frame {args.frame}")
    return 0

"""``sniffpath simulate``: the paper's cases and single passes through the leak simulator."""

from __future__ import annotations

import argparse
import math

from sniffpath.cli import EXIT_BAD_INPUT, CliError
from sniffpath.cli.output import dumps

TOPOLOGIES = ("vertical_pipe", "horizontal_pipe", "horizontal_fitting", "vertical_fitting")
PATHS = ("straight", "plunging")
PROBES = ("axial", "vertical", "horizontal", "lateral")


def _positive(name: str, allow_zero: bool = False) -> argparse._ActionsContainer | object:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {text!r}")
        return v

    return parse


def _count(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if n < 1 or n > 100000:
        raise argparse.ArgumentTypeError(f"must be between 1 and 100000, got {n}")
    return n


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="run the leak simulator (paper cases, single passes)", description=__doc__)
    s2 = p.add_subparsers(dest="simulate_command", metavar="WHAT", required=True)
    pc = s2.add_parser("paper-cases", help="every row of paper Table res:eval at 10 and 30 mm/s")
    pc.add_argument("--json", action="store_true", help="print one JSON list")
    pc.add_argument("--repetitions", type=_count, default=20, help="passes per row (default 20, >= 5 recommended)")
    pc.add_argument("--seed", type=int, default=20240601)
    pc.set_defaults(func=run_paper_cases)

    ps = s2.add_parser("pass", help="one configuration, repeated")
    ps.add_argument("--topology", choices=TOPOLOGIES, required=True)
    ps.add_argument("--path", choices=PATHS, default="straight")
    ps.add_argument("--probe", choices=PROBES, default=None, help="default: the paper's probe for that topology and path")
    ps.add_argument("--velocity-mm-s", type=_positive("--velocity-mm-s"), default=10.0)
    ps.add_argument("--rate-mln-min", type=_positive("--rate-mln-min"), default=20.0)
    ps.add_argument("--geometry", choices=("hole", "slit", "gap"), default=None, help="pipes: hole or slit; fittings: gap")
    ps.add_argument(
        "--outflow-deg",
        type=float,
        default=None,
        help="outflow angle from the upward vertical (horizontal pipe) or from the scan side's opposite (vertical pipe/fitting); default: the paper's worst case",
    )
    ps.add_argument("--sensor", default="XXS-H2", help="XXS-H2 or ASM-310, or custom:T90,D,FLOW,THRESHOLD")
    ps.add_argument("--repetitions", type=_count, default=5)
    ps.add_argument("--seed", type=int, default=1)
    ps.add_argument("--json", action="store_true")
    ps.set_defaults(func=run_pass)


def run_paper_cases(args: argparse.Namespace) -> int:
    from simulator.paper_cases import run_paper_cases as run

    rows = run(repetitions=args.repetitions, seed=args.seed)
    if args.json:
        print(dumps([r.as_dict() for r in rows]))
        return 0
    print(f"{'topology':<19} {'path':<9} {'probe':<10} {'v':>4} {'mean±sigma (ppm)':>18} {'SM_kons':>8} {'detect':>7}")
    for r in rows:
        print(
            f"{r.topology:<19} {r.path:<9} {r.probe:<10} {r.v_mm_s:>4.0f} {r.mean_peak_ppm:>10.0f} ± {r.sigma_ppm:<5.0f} "
            f"{r.sm_kons:>8.2f} {r.detection_rate:>7.2f}"
        )
    return 0


def parse_sensor(text: str) -> object:
    from simulator.sensor import PAPER_SENSORS_BY_NAME, sensor_profile

    if text in PAPER_SENSORS_BY_NAME:
        return PAPER_SENSORS_BY_NAME[text]
    if text.startswith("custom:"):
        parts = text[len("custom:") :].split(",")
        try:
            t90, d, flow, thr = (float(x) for x in parts)
            return sensor_profile("custom", t90, d, flow, thr)
        except ValueError as exc:
            raise CliError(
                f"--sensor: expected custom:T90,D,FLOW,THRESHOLD with numbers, got {text!r} ({exc})", EXIT_BAD_INPUT
            ) from None
    known = ", ".join(sorted(PAPER_SENSORS_BY_NAME))
    raise CliError(f"--sensor: unknown sensor {text!r}; known: {known}, or custom:T90,D,FLOW,THRESHOLD", EXIT_BAD_INPUT)


DEFAULT_PROBE = {
    ("vertical_pipe", "straight"): "axial",
    ("vertical_pipe", "plunging"): "axial",
    ("horizontal_pipe", "straight"): "vertical",
    ("horizontal_pipe", "plunging"): "vertical",
    ("horizontal_fitting", "straight"): "vertical",
    ("horizontal_fitting", "plunging"): "vertical",
    ("vertical_fitting", "straight"): "axial",
    ("vertical_fitting", "plunging"): "lateral",
}


def run_pass(args: argparse.Namespace) -> int:
    import numpy as np

    from rules.margin import sm_kons
    from simulator.ensemble import combined_peaks
    from simulator.leaks import Geometry, Leak
    from simulator.paper_cases import build_case
    from simulator.sensor import SensorProfile

    sensor = parse_sensor(args.sensor)
    assert isinstance(sensor, SensorProfile)
    probe = args.probe or DEFAULT_PROBE[(args.topology, args.path)]
    fitting = args.topology.endswith("fitting")
    geometry = args.geometry or ("gap" if fitting else "hole")
    if fitting and geometry != "gap":
        raise CliError(f"--geometry: a fitting leaks through its gap, got {geometry!r}", EXIT_BAD_INPUT)
    if not fitting and geometry == "gap":
        raise CliError("--geometry: gap is a fitting's leak; pipes take hole or slit", EXIT_BAD_INPUT)
    if args.path == "plunging" and args.topology == "horizontal_pipe":
        raise CliError("--path: the paper has no plunging path on a horizontal pipe", EXIT_BAD_INPUT)
    if args.outflow_deg is not None and not math.isfinite(args.outflow_deg):
        raise CliError(f"--outflow-deg: must be finite, got {args.outflow_deg!r}", EXIT_BAD_INPUT)
    case = build_case(args.topology, args.path, probe, args.rate_mln_min)
    leaks = list(case.leaks)
    if args.outflow_deg is not None or geometry == "slit":
        th = math.radians(args.outflow_deg) if args.outflow_deg is not None else None
        new = []
        for lk in leaks:
            n = lk.radial_outflow_world
            if th is not None:
                a = lk.axis_world
                if args.topology.startswith("horizontal"):
                    n = np.array([0.0, math.sin(th), math.cos(th)])
                else:
                    n = np.array([-math.sin(th), math.cos(th), 0.0])
                n = n - float(np.dot(n, a)) * a
                n /= np.linalg.norm(n)
            pos = (
                lk.position_world_m if lk.geometry == "gap" else lk.position_world_m * 0 + n * np.linalg.norm(lk.position_world_m)
            )
            geo: Geometry = "gap" if fitting else ("slit" if geometry == "slit" else "hole")
            new.append(Leak(pos, n, geo, lk.rate_mln_min, lk.body, lk.axis_world, lk.radius_m))
        leaks = new
    t = case.times_s(args.velocity_mm_s * 1e-3)
    pk = combined_peaks(
        case.positions_world_m, t, leaks, sensor, args.repetitions, args.seed, probe_axes_world=case.probe_axes_world
    )
    sigma = float(np.std(pk, ddof=1)) if len(pk) > 1 else 0.0
    result = {
        "topology": args.topology,
        "path": args.path,
        "probe": probe,
        "geometry": geometry,
        "outflow_deg": args.outflow_deg,
        "sensor": sensor.name,
        "v_mm_s": args.velocity_mm_s,
        "rate_mln_min": args.rate_mln_min,
        "repetitions": args.repetitions,
        "seed": args.seed,
        "peaks_ppm": [round(float(x), 1) for x in pk],
        "mean_peak_ppm": round(float(pk.mean()), 1),
        "sigma_ppm": round(sigma, 1),
        "sm_kons": round(sm_kons(pk, sensor.threshold_ppm), 2),
        "detection_rate": round(float(np.mean(pk > sensor.threshold_ppm)), 3),
    }
    if args.json:
        print(dumps(result))
    else:
        print(
            f"{args.topology} {args.path} ({probe}), {geometry}, {args.rate_mln_min:g} mln/min, {sensor.name} at {args.velocity_mm_s:g} mm/s: "
            f"{result['mean_peak_ppm']} ± {result['sigma_ppm']} ppm, SM_kons {result['sm_kons']}, detected {result['detection_rate']:.0%}"
        )
    return 0

"""``sniffpath fv``: the velocity-reduction factor F_v (paper Eq. rules:Fv) and its figure."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from sniffpath.cli import EXIT_BAD_INPUT, CliError
from sniffpath.cli.output import dumps, progress


def _number(name: str, lo: float = 0.0, allow_lo: bool = True) -> object:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v) or v < lo or (v == lo and not allow_lo):
            raise argparse.ArgumentTypeError(f"{name} must be {'>=' if allow_lo else '>'} {lo:g}, got {text!r}")
        return v

    return parse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fv",
        help="velocity-reduction factor F_v, or draw the paper's F_v figure",
        description=(
            "Print the retained fraction and F_v = C0/C_max for the representative plume (a 36.6 mm triangle "
            "centred on a 50 mm path, DESIGN §4), or for a paper case's field and path with --case; "
            "--plot draws the registered peak against speed for T90 = 1, 2, 4, 8 s."
        ),
    )
    p.add_argument("--t90", type=_number("--t90"), help="sensor response time T90 (s)")
    p.add_argument("--velocity-mm-s", type=_number("--velocity-mm-s"), help="probe speed (mm/s)")
    p.add_argument(
        "--base-mm", type=_number("--base-mm", 0.0, allow_lo=False), default=36.6, help="triangle base (mm), default 36.6"
    )
    p.add_argument(
        "--case",
        help="evaluate over a paper case's field and path instead: TOPOLOGY/PATH/PROBE, e.g. vertical_pipe/straight/axial",
    )
    p.add_argument("--plot", metavar="FILE.png", help="draw registered peak vs speed for T90 = 1, 2, 4, 8 s")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.plot:
        return _plot(args.plot)
    if args.t90 is None or args.velocity_mm_s is None:
        raise CliError("fv: give --t90 and --velocity-mm-s (or --plot FILE.png)", EXIT_BAD_INPUT)
    v_m_s = args.velocity_mm_s * 1e-3
    if args.case:
        retained = _case_retained(args.case, args.t90, v_m_s)
    else:
        from rules.velocity import retained_fraction_triangle

        retained = retained_fraction_triangle(args.t90, v_m_s, args.base_mm * 1e-3)
    out = {"retained_fraction": round(retained, 6), "f_v": round(1.0 / retained, 6) if retained > 0 else None}
    if args.json:
        print(dumps(out))
    else:
        print(
            f"T90 {args.t90:g} s at {args.velocity_mm_s:g} mm/s: retains {retained:.1%} of the static peak, F_v = {1 / retained:.3f}"
        )
    return 0


def _case_retained(spec: str, t90_s: float, v_m_s: float) -> float:
    import numpy as np

    from rules.velocity import retained_fraction_profile
    from simulator.fields import AnalyticLeakField, SuperposedField
    from simulator.paper_cases import PAPER_ROWS, build_case
    from simulator.sensor import XXS_H2

    parts = spec.split("/")
    known = {f"{t}/{p}/{o}" for t, p, o, _ in PAPER_ROWS}
    if spec not in known:
        raise CliError(f"--case: unknown case {spec!r}; known: {', '.join(sorted(known))}", EXIT_BAD_INPUT)
    case = build_case(parts[0], parts[1], parts[2])
    field = SuperposedField([AnalyticLeakField(lk, XXS_H2) for lk in case.leaks])
    c, _ = field.concentration_and_intensity(case.positions_world_m, case.probe_axes_world)
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(case.positions_world_m, axis=0), axis=1))]
    keep = np.r_[True, np.diff(s) > 0]
    return retained_fraction_profile(c[keep], s[keep], v_m_s, t90_s)


def _plot(path_text: str) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rules.velocity import retained_fraction_triangle

    out = Path(path_text)
    if out.suffix.lower() != ".png":
        raise CliError(f"--plot: expected a .png file name, got {path_text!r}", EXIT_BAD_INPUT)
    if not out.parent.exists():
        raise CliError(f"--plot: folder {out.parent} does not exist", EXIT_BAD_INPUT)
    v_mm_s = np.linspace(0.0, 50.0, 201)
    fig, ax = plt.subplots(figsize=(6.0, 4.0), dpi=120)
    for t90 in (1.0, 2.0, 4.0, 8.0):
        r = [retained_fraction_triangle(t90, v * 1e-3) for v in v_mm_s]
        ax.plot(v_mm_s, np.array(r) * 100, label=f"T90 = {t90:g} s")
    ax.axvline(20.0, color="grey", lw=0.8, ls="--")
    ax.annotate("70 %", (20, 70.1), xytext=(24, 76), arrowprops={"arrowstyle": "-", "color": "grey"})
    ax.annotate("21 %", (20, 20.9), xytext=(24, 28), arrowprops={"arrowstyle": "-", "color": "grey"})
    ax.set_xlabel("probe speed v (mm/s)")
    ax.set_ylabel("registered peak / static peak (%)")
    ax.set_title("Velocity-dependent signal reduction (36.6 mm triangle on a 5 cm path)")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)
    progress(f"wrote {out}")
    return 0

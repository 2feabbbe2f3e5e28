"""Fit the analytic field's free parameters; ``python -m simulator.calibrate [--max-evaluations N]``.

Fitted to, and only to:

1. the 10 mm/s rows of paper Table res:eval — mean registered peak AND scatter
   (sigma over repetitions), XXS-H2 cell, 20 mln/min, the setups of
   :mod:`simulator.paper_cases` (:func:`simulator.paper_cases.run_case`), whose
   passes start and end outside the leak's influence (paper Sec. methods:protocols);
2. the static-map statements of paper Sec. res:static, as :mod:`simulator.statics`
   evaluates them (:data:`simulator.statics.STATEMENTS`), except the mass
   spectrometer's 0.25 cm stand-off (reported only);
3. per outflow direction, the vertical probe's zenith pass over the horizontal
   pipe's hole detects at 10 mm/s (Sec. res:dynamic:orientation);
4. the F_v anchor of paper Sec. rules:model: a scan over the upward hole retains
   about 70 % / 21 % of the static peak at 20 mm/s (T90 1 s / 8 s).

Set from a statement, not fitted (:data:`FIXED`): the tilt capture, from Sec.
res:static:angle (the probe centred above the leak and rotated about its tip reads
about 10 % less at 75° and 25 % less at 90°).

The mass spectrometer's stand-off (0.25 cm at the sideways 20 mln/min slit) is
reported, not fitted: it does not contradict the still-air diffusion bound
(DESIGN §4 caps the mean, it is no floor at a point), but the model's isotropic
source cloud cannot be that confined (docs/physics.md).
The 30 mm/s results are withheld in the paper and are not used here: they are the
model's predictions. Also written: the mass spectrometer's *effective* T90,
inferred from the paper's explicit statement (Sec. rules:model) that the model
predicts negligible loss up to at least 200 mm/s.

Two optimisers, both in log-parameter space from the fixed start :data:`START`: scipy's
bounded ``least_squares`` (trust region reflective, the default) over every fitted
parameter, and ``--powell``, a derivative-free bounded Powell search over :data:`POWELL`.
The committed ``simulator/calibration.json`` comes from
``python -m simulator.calibrate --powell --max-evaluations 400`` (Powell converges after
330 evaluations, cost 9.77, about 7 minutes on one core); a rerun reproduces it.
``--dry-run`` prints the committed file's residuals and cost in a few seconds.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, fields

import numpy as np
from scipy.optimize import brentq, least_squares, minimize

from rules.margin import sm_kons
from rules.velocity import REPRESENTATIVE_BASE_M, retained_fraction_profile, retained_fraction_triangle
from simulator.calibration import CALIBRATION_FILE, FieldParams
from simulator.ensemble import combined_peaks
from simulator.fields import AnalyticLeakField
from simulator.leaks import Leak
from simulator.paper_cases import PAPER_10_MM_S, TUBE_RADIUS_M, X, Z, build_case, pipe_body, run_case
from simulator.sensor import XXS_H2
from simulator.statics import STATEMENTS, check_statements

BOUNDS: dict[str, tuple[float, float]] = {
    "sigma0_m": (5e-4, 0.012),
    "spread": (0.02, 0.6),
    "rise_speed_m_s": (0.003, 0.3),
    "capture_velocity_m_s": (0.005, 2.0),
    "cling_strength": (0.05, 10.0),
    "cling_length_m": (5e-4, 0.03),
    "jet_length_coeff": (0.02, 5.0),
    "wall_layer_m": (2e-4, 0.006),
    "wall_layer_spread": (0.001, 0.3),
    "wall_layer_length_m": (0.002, 0.08),
    "intensity_attached": (0.01, 1.0),
    "intensity_free": (0.01, 1.5),
    "correlation_time_s": (0.1, 20.0),
    "gap_unevenness": (0.01, 0.99),
    "coanda_froude": (2.0, 200.0),
    "sample_offset_fraction": (0.05, 4.0),
    "wrap_m": (1e-4, 0.05),
    "wrap_length_m": (0.002, 0.08),
    "lazy_cloud": (1.0, 300.0),
    "jet_pool_froude": (20.0, 300.0),
}
FITTED = tuple(BOUNDS)
FIXED: dict[str, float] = {"tilt_loss_75deg": 0.10, "tilt_loss_90deg": 0.25}
"""Set from a statement directly, not fitted: the tilt capture from Sec. res:static:angle (with the probe centred
above the leak and rotated about its tip, the reading fell by roughly 10 % at 75° and up to 25 % at 90°)."""
START: dict[str, float] = {
    "sigma0_m": 0.00536454,
    "spread": 0.147968,
    "rise_speed_m_s": 0.0331631,
    "capture_velocity_m_s": 0.830164,
    "cling_strength": 2.40112,
    "cling_length_m": 0.00813963,
    "jet_length_coeff": 0.677118,
    "wall_layer_m": 0.000237578,
    "wall_layer_spread": 0.00126258,
    "wall_layer_length_m": 0.014117,
    "intensity_attached": 0.0845837,
    "intensity_free": 0.2,
    "correlation_time_s": 4.60661,
    "gap_unevenness": 0.115772,
    "coanda_froude": 14.3053,
    "sample_offset_fraction": 0.375756,
    "wrap_m": 0.0365967,
    "wrap_length_m": 0.0346485,
    "lazy_cloud": 30.0,
    "jet_pool_froude": 60.0,
}
"""Fixed start of the fit. How it was reached: from the previous calibration (before the wrap and the
mass-conserving azimuthal normalisation) the wrap was added (2 cm round the pipe at the orifice, decaying over 1 cm)
and the wall layer thinned so that its tail no longer reaches 5 mm; two trust-region runs (12 and 30 iterations)
stalled at cost ~260 in a rough landscape (puffs are laid in discrete steps), with the free-plume intensity reset
from a spurious 0.89 to 0.2 between them; one-at-a-time scans of the 10 mm/s rows then moved the sample offset to
0.3 capture radii, the wall pull's range to 9 mm and the rise speed to 3.3 cm/s (cost 32.6); ``--powell`` from
there reached cost 24.6 (90 evaluations) with the wrap applied round every pipe. That optimum is this start: the
wrap is now level-only (scaled by |axis . up|: it does not run down round a horizontal pipe), and the file comes
from ``--powell`` from here; a rerun reproduces it. (A run that also moved the capture velocity, the spread and the
layer width, with the slit spreads as band residuals, reached cost 19.0 but left the slit spreads where they were
and moved the fitting's loop row out of the paper's scatter; not kept.) The lazy source cloud's ``lazy_cloud``
starts at 30, from a scan of the slit spreads and the 10 mm/s rows (10, 30, 100, 300) with the rest here; the jet's
``jet_pool_froude`` at 60, from a scan of the statics and the 10 mm/s rows (30, 45, 60, 80, 100: the 100 mln/min jet
height meets < 2 cm from 45 to 80; at 30 the plunging row jumps to 1,158 ppm, see docs/physics.md). The
committed ``calibration.json`` is ``--powell --max-evaluations 400`` from here, under the measurement protocol and
the plunging line's new reading (Powell converges after 330 evaluations, cost 9.77, every allowed target met); a
rerun reproduces it. (The file before it, fitted with ``--max-evaluations 180`` and ``intensity_free`` free before
the protocol, scores 28.8 on today's cases.)"""
POWELL = (
    "sample_offset_fraction",
    "rise_speed_m_s",
    "cling_length_m",
    "coanda_froude",
    "wrap_m",
    "wrap_length_m",
    "sigma0_m",
    "intensity_attached",
    "lazy_cloud",
    "jet_pool_froude",
)
"""Parameters the derivative-free refinement (``--powell``) moves; the rest stay at :data:`START`.

``intensity_free`` stays at START (0.2): in a trial before the protocol refit, Powell with it free doubled it (0.39)
for the vertical fitting's sigma, which overshot the horizontal pipe's (69 against 53 ppm) and made the planner's
verification slow every horizontal pipe below the table speed (docs/physics.md, Calibration)."""
REPETITIONS = 40
SEED = 20240601
MS_NEGLIGIBLE_RETAINED = 0.95
"""'Negligible loss' read as at least 95 % retained (the representative plume, 200 mm/s)."""
WHAT = {
    "sigma0_m": "puff width at the orifice (the source cloud)",
    "spread": "growth of the puff width along the plume path",
    "rise_speed_m_s": "buoyant transport speed of the diluted plume",
    "capture_velocity_m_s": "aspiration capture velocity (sets the capture radius of each sensor)",
    "cling_strength": "pull of the plume toward a nearby surface across gravity",
    "cling_length_m": "range of the wall pull",
    "jet_length_coeff": "momentum length = coeff * d * Fr",
    "wall_layer_m": "width across the wall of the attached layer",
    "wall_layer_spread": "growth of the wall layer's width along the plume path (entrainment)",
    "wall_layer_length_m": "plume path over which the source cloud collapses to the wall layer",
    "intensity_attached": "fluctuation log-amplitude in wall-attached gas",
    "intensity_free": "fluctuation log-amplitude in the free plume",
    "correlation_time_s": "fluctuation correlation time",
    "gap_unevenness": "gap outflow share round the circle ~ 1 + e cos(angle from the dominant direction)",
    "coanda_froude": "wall attachment: a share 1/(1 + (Fr/coanda_froude)^4) of the outflow leaves along the surface",
    "sample_offset_fraction": "the probe samples this many capture radii ahead of its tip along its axis",
    "wrap_m": "the wrap: extra width round the pipe of the wall-attached gas at the orifice (decays with wrap_length_m)",
    "wrap_length_m": "plume path over which the wrap decays",
    "lazy_cloud": "lazy source cloud: dilution of the wall-attached outflow at the orifice (its thickness across the wall "
    "grows with the flux: sigma^2 += lazy_cloud Q_b / (2 pi w))",
    "jet_pool_froude": "a directed jet starts at the nozzle's width: d/2 + (sigma_start - d/2) / (1 + (Fr/jet_pool_froude)^4)",
    "clearance_factor": "the plume centre keeps this many normal widths off a surface",
    "tilt_loss_75deg": "tilt capture: share of the reading lost with the probe axis 75 deg off the inward surface normal",
    "tilt_loss_90deg": "tilt capture: share of the reading lost with the probe axis 90 deg off the inward surface normal",
    "max_path_m": "plume path followed from the orifice",
}


def params_from_vector(x: np.ndarray, base: FieldParams | None = None) -> FieldParams:
    """Parameters from the optimiser's vector of logs (clipped to :data:`BOUNDS`)."""
    values = {}
    for name, xi in zip(FITTED, x, strict=True):
        lo, hi = BOUNDS[name]
        values[name] = min(max(math.exp(float(xi)), lo), hi)
    return (base or FieldParams()).with_values(**values)


def vector_from_params(p: FieldParams) -> np.ndarray:
    return np.array([math.log(getattr(p, n)) for n in FITTED])


def row_stats(params: FieldParams, key: tuple[str, str, str], v_mm_s: float = 10.0) -> tuple[float, float]:
    r = run_case(*key, v_mm_s, repetitions=REPETITIONS, seed=SEED, params=params)
    return r.mean_peak_ppm, r.sigma_ppm


def representative_retained(params: FieldParams, t90_s: float, v_m_s: float = 0.02) -> float:
    """F_v anchor (paper Sec. rules:model): straight scan 5 mm over an upward 20 mln/min hole on a horizontal pipe."""
    leak = Leak(TUBE_RADIUS_M * Z, Z, "hole", 20.0, pipe_body(X), X)
    f = AnalyticLeakField(leak, XXS_H2, params)
    s = np.linspace(-0.1, 0.1, 401)
    c = f.concentration(np.c_[s, np.zeros_like(s), np.full_like(s, TUBE_RADIUS_M + 0.005)])
    return retained_fraction_profile(c, s - s[0], v_m_s, t90_s)


def ms_effective_t90_s() -> float:
    """The T90 at which the representative plume keeps :data:`MS_NEGLIGIBLE_RETAINED` at 200 mm/s.

    Paper Sec. rules:model: "with a measured response time below 1 s for the mass
    spectrometer, the model predicts negligible loss up to at least 200 mm/s". With
    T90 = 1 s the same model keeps only ~15 % there, so the statement implies a
    much faster effective response; 1 s is only an upper bound.
    """
    return float(brentq(lambda t: retained_fraction_triangle(t, 0.2, REPRESENTATIVE_BASE_M) - MS_NEGLIGIBLE_RETAINED, 1e-5, 1.0))


def residuals(params: FieldParams, verbose: bool = False) -> np.ndarray:
    """Weighted residuals; each is about 1 where the model is off by the paper's tolerance."""
    res: list[float] = []
    log: list[str] = []
    for key, (m_p, s_p) in PAPER_10_MM_S.items():
        m, s = row_stats(params, key)
        # Mean: within half the reported scatter counts as 1; sigma: a factor 1.35 counts as 1.
        res += [(m - m_p) / (0.5 * s_p), math.log(max(s, 1e-3) / s_p) / 0.3]
        log.append(f"  {key}: {m:.0f} ± {s:.0f} (paper {m_p:.0f} ± {s_p:.0f})")
    r8, r1 = representative_retained(params, 8.0), representative_retained(params, 1.0)
    res += [(r8 - 0.21) / 0.05, (r1 - 0.70) / 0.08]
    log.append(f"  representative plume retains {r1:.2f} (T90 1 s) / {r8:.2f} (T90 8 s) at 20 mm/s")
    # Per outflow direction, the vertical probe's zenith pass detects at 10 mm/s (Sec. res:dynamic:orientation:
    # "detected every combination"; only the 10 mm/s passes are used).
    case = build_case("horizontal_pipe", "straight", "vertical")
    dirs = []
    for k, leaks in enumerate(case.leak_sets):
        pk = combined_peaks(
            case.positions_world_m, case.times_s(0.01), leaks, XXS_H2, REPETITIONS // 3, SEED + k,
            probe_axes_world=case.probe_axes_world, params=params,
        )  # fmt: skip
        dirs.append(sm_kons(pk, XXS_H2.threshold_ppm))
    res += [3.0 * max(0.0, math.log(1.3 / max(d, 1e-3))) for d in dirs]
    log.append(f"  zenith pass SM_kons per direction at 10 mm/s {[round(d, 2) for d in dirs]}")
    st = {k: v for k, (v, _) in check_statements(params).items()}
    for g in ("hole", "slit"):
        res += [3.0 * max(0.0, math.log(150.0 / max(st[f"zenith_{g}_{a}deg_ppm"], 1e-3))) for a in ("0", "90", "180")]
    res.append(3.0 * max(0.0, math.log(0.004 / max(st["sideways_hole_field_offset_m"], 1e-5))))
    res.append(3.0 * max(0.0, math.log(150.0 / max(st["vertical_hole_20_far_side_2mm_ppm"], 1e-3))))
    res.append(3.0 * max(0.0, math.log(max(st["vertical_hole_100_far_side_2mm_ppm"], 1e-3) / 70.0)))
    res.append(3.0 * max(0.0, math.log(max(st["vertical_hole_100_region_height_m"], 1e-5) / 0.018)))
    res.append(math.log(max(st["slit_20_radial_spread_m"], 1e-4) / 0.01) / 0.3)
    res.append(math.log(max(st["slit_100_radial_spread_m"], 1e-4) / 0.0275) / 0.2)
    res.append(3.0 * max(0.0, math.log(150.0 / max(st["fitting_min_high_ppm"], 1e-3))))
    log.append("  " + ", ".join(f"{k} {v:.4g}" for k, v in st.items()))
    out = np.array(res)
    if verbose:
        print("\n".join(log) + f"\n  cost {0.5 * float(out @ out):.3f}", file=sys.stderr)
    return out


TARGETS = "Table res:eval 10 mm/s rows (mean and sigma) + Sec. res:static statements + F_v anchor"


def parameter_source(name: str, moved: tuple[str, ...]) -> str:
    """What the calibration file says a parameter came from; ``moved``: the parameters the final run optimised."""
    if name in moved:
        return f"fitted: {TARGETS}"
    if name == "intensity_free":
        return "set, not fitted: held at 0.2 (freed, the fit doubles it for one row's sigma and overshoots others'; calibrate.POWELL)"
    if name in FITTED:
        return f"fitted by the earlier runs that reached calibrate.START ({TARGETS}); held there by the final run"
    if name in FIXED:
        return (
            "fixed from paper Sec. res:static:angle (probe centred above the leak, rotated about its tip: roughly "
            "10 % less at 75 deg, up to 25 % at 90 deg); checked by the tilt_*deg_ratio statements"
        )
    if name == "clearance_factor":
        return "fixed: numerical (keeps the puff centre off the wall)"
    return "fixed: plume followed 16 cm, beyond every detectable region in the static maps"


def write_calibration(params: FieldParams, cost: float, nfev: int, status: str, moved: tuple[str, ...] = FITTED) -> None:
    rows = {}
    for key, (m_p, s_p) in PAPER_10_MM_S.items():
        m, s = row_stats(params, key)
        rows["/".join(key)] = {
            "model_mean_ppm": round(m, 1),
            "model_sigma_ppm": round(s, 1),
            "paper_mean_ppm": m_p,
            "paper_sigma_ppm": s_p,
            "within_scatter": abs(m - m_p) <= s_p,
        }
    entries = {
        f.name: {"value": getattr(params, f.name), "what": WHAT.get(f.name, f.name), "source": parameter_source(f.name, moved)}
        for f in fields(FieldParams)
    }
    t90_ms = float(f"{ms_effective_t90_s():.3g}")  # 3 digits: the value the seed catalogue carries
    data = {
        "format": "sniffpath.calibration/2",
        "fitted_to": [
            "paper Table res:eval, 10 mm/s rows: mean registered peak and sigma (XXS-H2, 20 mln/min), the passes "
            "following the measurement protocol (Sec. methods:protocols: start and end segments outside the leak "
            "influence; simulator.paper_cases)",
            "paper Sec. res:static: the statements of simulator.statics.STATEMENTS (zenith detects every outflow "
            "direction of hole and slit; sideways field off the top; vertical-pipe hole cloud at 20 and jet at "
            "100 mln/min; slit radial spread 1 cm -> 2.5-3 cm; fittings high within 2 cm; MS stand-off 0.25 cm)",
            "paper Sec. res:dynamic:orientation: the vertical probe's zenith pass detects every outflow direction "
            "(10 mm/s passes only)",
            "paper Sec. rules:model: a straight scan over the upward hole retains ~70 % / ~21 % at 20 mm/s (T90 1 s / 8 s)",
        ],
        "not_fitted_to": "the 30 mm/s rows (withheld; predicted)",
        "optimiser": f"scipy.optimize (log parameters, bounded) from calibrate.START; {nfev} evaluations; {status}",
        "repetitions": REPETITIONS,
        "seed": SEED,
        "cost": cost,
        "residuals_10_mm_s": rows,
        "static_statements": {
            st.key: {"model": round(v, 5), "target": st.target, "holds": ok, "paper": st.paper}
            for st, (v, ok) in zip(STATEMENTS, check_statements(params).values(), strict=True)
        },
        "ms_slit_standoff": (
            "reported, not weighted. The still-air diffusion bound of DESIGN §4 caps the hemispherical mean; it is no "
            "floor at a point: a rising plume (Peclet number w L / D about 3 at 1 cm) can leave the zenith of a sideways "
            "slit almost clean, so 0.25 cm does not contradict it. The model cannot meet it: its raw plume is one "
            f"isotropic source cloud (sigma0 {params.sigma0_m * 1e3:.1f} mm) and the aspiration only widens it, so the mass spectrometer (small "
            "capture radius) still reads the plume that rises over the zenith several cm up; see docs/physics.md."
        ),
        "sensors": {
            "ASM-310": {
                "effective_t90_s": t90_ms,
                "source": (
                    "inferred, not measured: paper Sec. rules:model states that with T90 < 1 s the model predicts "
                    f"negligible loss up to at least 200 mm/s; read as >= {MS_NEGLIGIBLE_RETAINED:.0%} retained by the "
                    "representative plume (triangle, base 36.6 mm) at 200 mm/s. The paper's 1 s is an upper bound. "
                    "sniffpath/data/seed_catalog.json seeds this value (3 significant digits)."
                ),
            }
        },
        "parameters": entries,
    }
    CALIBRATION_FILE.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m simulator.calibrate", description=__doc__.splitlines()[0])
    ap.add_argument("--max-evaluations", type=int, default=60, help="trust-region iterations (each ~14 evaluations)")
    ap.add_argument("--dry-run", action="store_true", help="print the residuals of the current calibration only")
    ap.add_argument(
        "--powell", action="store_true", help="derivative-free Powell over calibrate.POWELL from START (rough landscapes)"
    )
    args = ap.parse_args(argv)
    if args.dry_run:
        from simulator.calibration import CALIBRATION

        r = residuals(CALIBRATION, verbose=True)
        print(0.5 * float(r @ r))
        return 0
    base = FieldParams().with_values(**FIXED)
    x0 = vector_from_params(base.with_values(**START))
    lo = np.log([BOUNDS[n][0] for n in FITTED])
    hi = np.log([BOUNDS[n][1] for n in FITTED])
    best_cost = [math.inf]
    best_x = [x0]

    def fun(x: np.ndarray) -> np.ndarray:
        r = residuals(params_from_vector(x, base))
        c = 0.5 * float(r @ r)
        if c < best_cost[0]:
            best_cost[0], best_x[0] = c, x.copy()
            print(f"cost {c:.3f}", file=sys.stderr, flush=True)
        return r

    if args.powell:
        idx = [FITTED.index(n) for n in POWELL]

        def cost(y: np.ndarray) -> float:
            x = x0.copy()
            x[idx] = y
            r = fun(x)
            return 0.5 * float(r @ r)

        res = minimize(
            cost, x0[idx], method="Powell", bounds=list(zip(lo[idx], hi[idx], strict=True)),
            options={"maxfev": args.max_evaluations, "xtol": 0.01, "ftol": 1e-3},
        )  # fmt: skip
        nfev, status = int(res.nfev), f"Powell over {', '.join(POWELL)}; {res.message}"
    else:
        sol = least_squares(fun, x0, bounds=(lo, hi), method="trf", diff_step=0.03, x_scale=1.0, max_nfev=args.max_evaluations)
        nfev, status = int(sol.nfev), str(sol.message)
    params = params_from_vector(best_x[0], base)
    r = residuals(params, verbose=True)
    write_calibration(params, 0.5 * float(r @ r), nfev, status, POWELL if args.powell else FITTED)
    print(json.dumps(asdict(params), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

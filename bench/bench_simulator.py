"""Simulator speed: medians of repeated runs (not a timed test). ``python bench/bench_simulator.py``.

- one 30 s pass at 100 Hz through the analytic field and through a 1 cm measured grid;
- one viewer step (``SensorState.step`` + one field evaluation);
- 10,000 leak passes through ``ensemble_peaks`` (planner-style: poses near a fitting,
  8 outflow directions per call, 5 repetitions).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from simulator.bodies import Cylinder
from simulator.dynamics import SensorState
from simulator.ensemble import _grids, ensemble_peaks
from simulator.fields import AnalyticLeakField, MeasuredGridField
from simulator.leaks import Leak
from simulator.paper_cases import TUBE_RADIUS_M, X, Z, pipe_body, union_body
from simulator.passes import simulate_pass
from simulator.sensor import XXS_H2


def median_s(fn: Callable[[], object], n: int = 7) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    leak = Leak(TUBE_RADIUS_M * Z, Z, "hole", 20.0, pipe_body(X), X)
    field = AnalyticLeakField(leak, XXS_H2)
    x = np.linspace(-0.3, 0.3, 601)
    pos = np.c_[x, np.zeros_like(x), np.full_like(x, TUBE_RADIUS_M + 0.005)]
    t = np.linspace(0.0, 30.0, len(x))
    ta = median_s(lambda: simulate_pass(pos, t, field, XXS_H2, dt_s=0.01, tail_s=0.0))
    g = np.arange(-0.05, 0.0501, 0.01)
    gx, gy, gz = np.meshgrid(g, g, g + 0.05, indexing="ij")
    grid = MeasuredGridField(g, g, g + 0.05, field.concentration(np.c_[gx.ravel(), gy.ravel(), gz.ravel()]).reshape(gx.shape))
    tg = median_s(lambda: simulate_pass(pos, t, grid, XXS_H2, dt_s=0.01, tail_s=0.0))
    print(f"30 s pass at 100 Hz, analytic field: {ta * 1e3:.1f} ms (median)")
    print(f"30 s pass at 100 Hz, 1 cm measured grid (cubic): {tg * 1e3:.1f} ms (median)")

    state = SensorState(XXS_H2)
    p1 = pos[300:301]

    def step() -> None:
        for _ in range(100):
            state.step(float(field.concentration(p1)[0]), 1 / 30)

    ts = median_s(step) / 100
    print(f"viewer step (field at one point + SensorState.step): {ts * 1e6:.0f} µs per step")

    body = union_body(X)
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    leaks = [Leak(-22.6e-3 * X, np.array([0.0, np.sin(a), np.cos(a)]), "gap", 20.0, body, X, radius_m=3.4e-3) for a in ang]
    th = np.linspace(0, 2 * np.pi, 150)
    loop = np.c_[np.full_like(th, -0.0246), 0.0052 * np.sin(th), 0.0052 * np.cos(th)]
    tl = np.linspace(0.0, 3.0, len(th))
    ensemble_peaks(loop, tl, leaks, XXS_H2, 5, seed=0)  # warm the plume cache and the local grids
    calls = 1250  # x 8 leaks = 10,000 leak passes
    t0 = time.perf_counter()
    for i in range(calls):
        ensemble_peaks(loop, tl, leaks, XXS_H2, 5, seed=i)
    te = time.perf_counter() - t0
    print(f"10,000 leak passes, same poses (1,250 calls x 8 directions, 150 poses, 5 repetitions): {te:.2f} s")

    # Distinct configurations: new leak objects and a new loop every call (no path reuse);
    # the local plume configuration repeats (one fitting type), as in a plan.
    def distinct(i: int, lookup: str, jitter: bool) -> None:
        shift = np.array([0.0, 0.0, 0.001 * i])
        moved = tuple(Cylinder(c.start_m + shift, c.end_m + shift, c.radius_m) for c in body)
        lk = [Leak(lk0.position_world_m + shift, lk0.outflow_world, "gap", 20.0, moved, X, radius_m=3.4e-3) for lk0 in leaks]
        # jitter: the loop itself differs from call to call in the fitting's frame too (radius and plane)
        d = np.array([0.0005 * ((i * 7) % 5), 0.0, 0.0]) if jitter else np.zeros(3)
        r = 1.0 + 0.04 * ((i * 3) % 7) if jitter else 1.0
        path = np.c_[loop[:, 0], loop[:, 1] * r, loop[:, 2] * r] + d + shift
        ensemble_peaks(path, tl, lk, XXS_H2, 5, seed=i, lookup=lookup)

    results = {}
    for lookup in ("direct", "grid"):
        for jitter in (False, True):
            _grids.clear()
            t0 = time.perf_counter()
            for i in range(calls):
                distinct(i, lookup, jitter)
            results[lookup, jitter] = time.perf_counter() - t0
            what = "local paths differ too" if jitter else "same local path"
            print(f"10,000 leak passes, distinct poses and leak objects ({what}), {lookup}: {results[lookup, jitter]:.2f} s")
    for jitter in (False, True):
        print(
            f"ratio direct/grid ({'local paths differ' if jitter else 'same local path'}): "
            f"{results['direct', jitter] / results['grid', jitter]:.1f}"
        )
    print(f"ratio analytic/grid pass: {ta / tg:.2f}")


if __name__ == "__main__":
    main()

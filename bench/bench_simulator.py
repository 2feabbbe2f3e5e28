"""Simulator speed: medians of repeated runs (not a timed test). ``python bench/bench_simulator.py``.

- one 30 s pass at 100 Hz (3,001 steps) through the analytic field and through a 1 cm measured grid;
- one viewer step (``SensorState.step`` + one field evaluation) and a 30 Hz batch of them;
- 10,000 leak passes through ``ensemble_peaks`` (planner-style: 8 outflow directions per call, 5 repetitions):
  the same poses every call (the speed search), distinct leak objects on the same local loop (one fitting type
  repeated in a plan), and sparse distinct passes (every call a new local configuration: the planner's
  verification of a varied layout), each with ``lookup="direct"`` and ``lookup="grid"``;
- the memory the local grids hold afterwards (bounded by ``GRID_MEMORY_BUDGET_BYTES``).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from simulator.bodies import Cylinder
from simulator.dynamics import SensorState
from simulator.ensemble import GRID_MEMORY_BUDGET_BYTES, _grids, ensemble_peaks, grid_cache_nbytes
from simulator.fields import AnalyticLeakField, MeasuredGridField
from simulator.leaks import Leak
from simulator.paper_cases import TUBE_RADIUS_M, X, Z, pipe_body, union_body
from simulator.passes import simulate_pass
from simulator.sensor import XXS_H2

CALLS = 1250
"""x 8 outflow directions = 10,000 leak passes."""
REPEATS = 3
"""Each 10,000-pass figure is the median of this many runs (the machine is shared)."""


def median_s(fn: Callable[[], object], n: int = 7) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def single_passes() -> None:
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
    print(f"30 s pass at 100 Hz (3,001 steps), analytic field: {ta * 1e3:.1f} ms (median)")
    print(f"30 s pass at 100 Hz (3,001 steps), 1 cm measured grid (cubic): {tg * 1e3:.1f} ms (median)")

    state = SensorState(XXS_H2)
    p1 = pos[300:301]

    def step() -> None:
        for _ in range(100):
            state.step(float(field.concentration(p1)[0]), 1 / 30)

    ts = median_s(step) / 100
    print(f"viewer step (field at one point + SensorState.step): {ts * 1e6:.0f} µs per step")
    batch = pos[::20][:30]  # one second of 30 Hz steps evaluated as one batch
    tb = median_s(lambda: field.concentration(batch), 21)
    print(f"viewer batch (30 field points in one call): {tb * 1e6:.0f} µs")


def fitting_loop() -> tuple[tuple[Cylinder, ...], list[Leak], np.ndarray, np.ndarray]:
    body = union_body(X)
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    leaks = [Leak(-22.6e-3 * X, np.array([0.0, np.sin(a), np.cos(a)]), "gap", 20.0, body, X, radius_m=3.4e-3) for a in ang]
    th = np.linspace(0, 2 * np.pi, 150)
    loop = np.c_[np.full_like(th, -0.0246), 0.0052 * np.sin(th), 0.0052 * np.cos(th)]
    return body, leaks, loop, np.linspace(0.0, 3.0, len(th))


def same_poses() -> float:
    _, leaks, loop, tl = fitting_loop()
    ensemble_peaks(loop, tl, leaks, XXS_H2, 5, seed=0)  # warm the plume cache
    t0 = time.perf_counter()
    for i in range(CALLS):
        ensemble_peaks(loop, tl, leaks, XXS_H2, 5, seed=i)
    return time.perf_counter() - t0


def repeated_fitting(lookup: str, jitter: bool) -> float:
    """New leak objects and a new loop every call (no path reuse); the local plume configuration repeats."""
    body, leaks, loop, tl = fitting_loop()
    _grids.clear()
    t0 = time.perf_counter()
    for i in range(CALLS):
        shift = np.array([0.0, 0.0, 0.001 * i])
        moved = tuple(Cylinder(c.start_m + shift, c.end_m + shift, c.radius_m) for c in body)
        lk = [Leak(lk0.position_world_m + shift, lk0.outflow_world, "gap", 20.0, moved, X, radius_m=3.4e-3) for lk0 in leaks]
        # jitter: the loop itself differs from call to call in the fitting's frame too (radius and plane)
        d = np.array([0.0005 * ((i * 7) % 5), 0.0, 0.0]) if jitter else np.zeros(3)
        r = 1.0 + 0.04 * ((i * 3) % 7) if jitter else 1.0
        path = np.c_[loop[:, 0], loop[:, 1] * r, loop[:, 2] * r] + d + shift
        ensemble_peaks(path, tl, lk, XXS_H2, 5, seed=i, lookup=lookup)
    return time.perf_counter() - t0


def sparse(lookup: str, calls: int = CALLS) -> float:
    """A new path every call (stand-off 4-8 mm, offset sideways, speed 10-30 mm/s) past the 8 hole directions of a
    pipe (new leak objects, the local plume configurations repeat): the planner's verification of a varied layout,
    where a path samples each 4 mm grid brick at a point or two."""
    _grids.clear()
    body = pipe_body(X)
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    x = np.linspace(-0.1, 0.1, 201)
    t0 = time.perf_counter()
    for i in range(calls):
        lk = [Leak(TUBE_RADIUS_M * np.array([0, np.sin(a), np.cos(a)]), np.array([0, np.sin(a), np.cos(a)]), "hole", 20.0, body, X)
              for a in ang]  # fmt: skip
        h = TUBE_RADIUS_M + 0.004 + 0.004 * ((i * 7) % 11) / 10
        y = 0.003 * (((i * 5) % 13) / 6 - 1)
        pos = np.c_[x, np.full_like(x, y), np.full_like(x, h)]
        v = 0.01 + 0.02 * ((i * 3) % 17) / 16
        ensemble_peaks(pos, (x - x[0]) / v, lk, XXS_H2, 5, seed=i, lookup=lookup)
    return time.perf_counter() - t0


def main() -> None:
    single_passes()
    print(f"10,000 leak passes, same poses (1,250 calls x 8 directions, 150 poses, 5 repetitions): {same_poses():.2f} s")
    results: dict[tuple[str, str], float] = {}
    for lookup in ("direct", "grid"):
        for name, fn in (
            ("same local loop", lambda lookup=lookup: repeated_fitting(lookup, False)),
            ("local loops differ", lambda lookup=lookup: repeated_fitting(lookup, True)),
            ("sparse: a new path every call", lambda lookup=lookup: sparse(lookup)),
        ):
            results[lookup, name] = statistics.median(fn() for _ in range(REPEATS))
            print(f"10,000 leak passes, {name}, {lookup}: {results[lookup, name]:.2f} s (median of {REPEATS})")
        print(f"  local grids hold {grid_cache_nbytes() / 2**20:.1f} MiB (budget {GRID_MEMORY_BUDGET_BYTES / 2**20:.0f} MiB)")
    for name in ("same local loop", "local loops differ", "sparse: a new path every call"):
        print(f"ratio grid/direct ({name}): {results['grid', name] / results['direct', name]:.1f}")


if __name__ == "__main__":
    main()

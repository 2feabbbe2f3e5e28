"""Benchmark: plan (and verify) generated electrolyzer plants of growing size.

Run: ``.venv/bin/python bench/bench_planner.py [--sizes 1000 5000 20000] [--verify 5000] [--lkh 1000] [--cli 5000]``.

Each size is planned in its own subprocess so its peak memory (max RSS) is its own.
Prints the stage times the pipeline reports, the end-to-end median of ``--repeat``
runs, poses, transit length and peak memory; with ``--lkh N`` it compares the
order's transit length at N fittings with an LKH-3 tour of the same problem (the
optional ``elkai`` package, not a runtime dependency: ``pip install elkai``); with ``--verify N`` it
times the verification of that plan and, separately, its verify-and-repair
(:mod:`planner.repair`, the CLI's and API's default): the plan times are planning
alone (``repair=False``); with ``--cli N`` it times the plan command as a user runs
it (``--no-repair``, layout file in, plan file out). Figures go to stdout; nothing
is asserted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _one(n: int, verify: bool) -> dict[str, object]:
    import resource

    from planner.catalog_file import builtin_catalog
    from planner.examples import electrolyzer
    from planner.layout_io import layout_from_data
    from planner.pipeline import PlanOptions, plan_layout

    stages: list[str] = []
    layout = layout_from_data(electrolyzer(n, seed=1))
    t0 = time.perf_counter()
    plan = plan_layout(layout, builtin_catalog(), PlanOptions(repair=False), progress=stages.append)
    t_plan = time.perf_counter() - t0
    out: dict[str, object] = {
        "fittings": n,
        "components": len(layout.components),
        "plan_s": round(t_plan, 2),
        "poses": plan.n_poses,
        "transit_m": round(plan.totals()["transit_length_m"], 1),
        "stages": stages,
    }
    if verify:
        from planner.verify import VerifyOptions, verify_plan

        t1 = time.perf_counter()
        report = verify_plan(plan, builtin_catalog(), VerifyOptions(), progress=stages.append)
        out["verify_s"] = round(time.perf_counter() - t1, 2)
        out["verify_sites"] = report.stats.get("sites")
        out["verify_simulated"] = report.stats.get("simulated")
        from planner.pipeline import prepare
        from planner.repair import repair_plan

        t2 = time.perf_counter()
        resolved, world = prepare(layout, builtin_catalog())
        repaired = repair_plan(plan, resolved, world, builtin_catalog(), PlanOptions(), progress=stages.append)
        out["repair_s"] = round(time.perf_counter() - t2, 2)
        out["repair_verified"] = repaired.verified
    out["max_rss_mb"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
    return out


def _lkh_ratio(n: int, trials: int) -> dict[str, float] | None:
    """Our order's transit at ``n`` fittings against LKH-3's on the same problem (the optional ``elkai`` package).

    The problem LKH gets is the one our search solves: the chains of joined components
    (:mod:`planner.chains`) as nodes with two ends and a forced edge between them, an
    open path from the start (a dummy node, joined to the start by a forced edge and to
    every other point at no cost). Forced edges: cost 0, every other edge its length
    plus a constant (elkai's LKH crashes on a FIXED_EDGES_SECTION). With LKH's default
    alpha candidates that constant misleads the search (tours 12-16 % worse than ours);
    POPMUSIC candidates do not depend on it. Measured once at 1,000 fittings: LKH on the
    chains is within 0.15 % of LKH on every component (89.51 vs 89.37 m), so the chains
    cost next to nothing. The transit inside chains is the same for both and is added.
    """
    try:
        from elkai import _elkai  # type: ignore[import-not-found]
    except ImportError:
        return None
    import numpy as np

    from planner.catalog_file import builtin_catalog
    from planner.chains import chains
    from planner.examples import electrolyzer
    from planner.layout_io import layout_from_data
    from planner.ordering import Node, _single_point, lowest_point, order_nearest, transit_length_m
    from planner.pipeline import ordering_nodes, prepare

    _, world = prepare(layout_from_data(electrolyzer(n, seed=1)), builtin_catalog())
    nodes, links = ordering_nodes(world)
    start = lowest_point(nodes)
    t0 = time.perf_counter()
    ours = transit_length_m(order_nearest(nodes, start, links, 60.0), start)
    t_ours = time.perf_counter() - t0

    def ends(k: int, at_b: bool) -> tuple[np.ndarray, np.ndarray]:
        nd = nodes[k]
        return (nd.end_b_m, nd.end_a_m) if at_b else (nd.end_a_m, nd.end_b_m)

    groups = chains(_single_point(nodes), links)
    inside = sum(float(np.linalg.norm(ends(*g[k + 1])[0] - ends(*g[k])[1])) for g in groups for k in range(len(g) - 1))
    supers = [Node(f"chain{i}", ends(*g[0])[0], ends(*g[-1])[1]) for i, g in enumerate(groups)]
    pts = [start]
    forced = []
    for nd in supers:
        if np.allclose(nd.end_a_m, nd.end_b_m):
            pts.append(nd.end_a_m)
        else:
            pts += [nd.end_a_m, nd.end_b_m]
            forced.append((len(pts) - 2, len(pts) - 1))
    P = np.array(pts)
    N = len(P) + 1
    dummy = N - 1
    offset = 30_000  # units of 1 mm: more than any jump between two points of the plant
    D = np.pad(np.round(np.linalg.norm(P[:, None] - P[None], axis=2) * 1e3).astype(np.int64) + offset, ((0, 1), (0, 1)))
    D[dummy, :] = D[:, dummy] = offset
    for a, b in [*forced, (0, dummy)]:
        D[a, b] = D[b, a] = 0
    np.fill_diagonal(D, 0)
    problem = f"TYPE : TSP\nDIMENSION : {N}\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n"
    problem += "\n".join(" ".join(map(str, row)) for row in D.tolist()) + "\n"
    del D
    params = f"PROBLEM_FILE = :stdin:\nRUNS = 1\nMAX_CANDIDATES = 8\nCANDIDATE_SET_TYPE = POPMUSIC\nMAX_TRIALS = {trials}\n"
    t0 = time.perf_counter()
    tour = [i - 1 for i in _elkai.solve_problem(params, problem)]
    t_lkh = time.perf_counter() - t0
    k = tour.index(dummy)
    tour = tour[k + 1 :] + tour[:k]
    if tour[0] != 0:
        tour = tour[::-1]
    at = {v: i for i, v in enumerate(tour)}
    assert tour[0] == 0 and all(abs(at[a] - at[b]) == 1 for a, b in forced), "LKH broke a forced edge"
    fs = set(forced) | {(b, a) for a, b in forced}
    lkh = inside + sum(
        float(np.linalg.norm(P[tour[i]] - P[tour[i + 1]])) for i in range(len(tour) - 1) if (tour[i], tour[i + 1]) not in fs
    )
    return {
        "fittings": n,
        "ours_m": round(ours, 3),
        "lkh_m": round(lkh, 3),
        "ratio": round(ours / lkh, 4),
        "ours_s": round(t_ours, 2),
        "lkh_s": round(t_lkh, 1),
    }


def _cli_seconds(n: int, repeat: int) -> tuple[list[float], int]:
    """Wall times of ``sniffpath plan LAYOUT --no-repair -o plan.json`` as a user runs it, and the plan file's size.

    From a fresh interpreter: imports, reading and validating the layout file, planning,
    and writing the sniffpath.plan/1 JSON.
    """
    import os
    import tempfile

    from planner.examples import electrolyzer

    with tempfile.TemporaryDirectory() as tmp:
        layout, out = Path(tmp) / "layout.json", Path(tmp) / "plan.json"
        layout.write_text(json.dumps(electrolyzer(n, seed=1)), encoding="utf-8")
        cmd = [sys.executable, "-c", "import sys; from sniffpath.cli import main; sys.exit(main())"]
        cmd += ["plan", str(layout), "--no-repair", "-o", str(out)]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            subprocess.run(cmd, capture_output=True, check=True, env=env)
            times.append(time.perf_counter() - t0)
        return times, out.stat().st_size


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--repeat", type=int, default=3, help="runs per size for the median (default 3)")
    ap.add_argument("--verify", type=int, default=5000, help="also verify the plan of this size (0: never)")
    ap.add_argument("--lkh", type=int, default=1000, help="compare the order with LKH-3 at this size (0: never)")
    ap.add_argument("--lkh-trials", type=int, default=1000, help="LKH's MAX_TRIALS (default 1000: 75 s at 1,000 fittings)")
    ap.add_argument("--cli", type=int, default=5000, help="time the plan command end to end at this size (0: never)")
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--child-verify", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(_one(args.child, args.child_verify)))
        return 0
    print("fittings  components  plan median (s)  runs (s)            poses    transit (m)  max RSS (MB)  verify (s)  repair (s)")
    for n in args.sizes:
        runs = []
        last: dict[str, object] = {}
        for r in range(args.repeat if n <= 5000 else 1):
            cmd = [sys.executable, __file__, "--child", str(n)] + (["--child-verify"] if n == args.verify and r == 0 else [])
            res = subprocess.run(cmd, capture_output=True, text=True, check=True)
            data = json.loads(res.stdout.strip().splitlines()[-1])
            runs.append(float(data["plan_s"]))  # type: ignore[arg-type]
            last = data if "verify_s" in data or not last else last
        med = statistics.median(runs)
        print(
            f"{n:>8}  {last['components']:>10}  {med:>15.2f}  {', '.join(f'{x:.2f}' for x in runs):<18}  {last['poses']:>7}  "
            f"{last['transit_m']:>11}  {last['max_rss_mb']:>12}  {last.get('verify_s', '-'):>10}  {last.get('repair_s', '-'):>10}"
        )
        for line in last["stages"]:  # type: ignore[union-attr]
            print(f"          {line}")
    if args.cli:
        times, size = _cli_seconds(args.cli, args.repeat)
        print(
            f"sniffpath plan --no-repair -o plan.json at {args.cli} fittings (fresh interpreter, layout file in, "
            f"{size / 1e6:.0f} MB plan file out): median {statistics.median(times):.2f} s ({', '.join(f'{x:.2f}' for x in times)})"
        )
    if args.lkh:
        ratio = _lkh_ratio(args.lkh, args.lkh_trials)
        if ratio is None:
            print("order vs LKH-3: elkai not installed (pip install elkai) — skipped")
        else:
            print(
                f"order vs LKH-3 at {ratio['fittings']} fittings: ours {ratio['ours_m']} m in {ratio['ours_s']} s, "
                f"LKH {ratio['lkh_m']} m in {ratio['lkh_s']} s, ratio {ratio['ratio']}"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())

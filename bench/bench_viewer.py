"""Benchmark: the guidance viewer on a generated plant — what the server prepares and sends, and how a real browser copes.

Run: ``.venv/bin/python bench/bench_viewer.py [--fittings 5000] [--steps 30] [--jumps 5] [--no-browser] [--cache DIR]``.

1. *Prepare* (each in its own subprocess, so peak memory is its own):
   ``web.scene.prepare_plan`` on the stored plan document — wall time, the
   process's max RSS (the parsed plan document included), then, in a second
   untimed run, the Python heap's peak while preparing and what stays
   (tracemalloc, numpy included) — and what one browser receives: line
   segments (trajectory, sealing circles), mesh vertices and instances, pose
   frames, scene nodes. With ``--before REV`` (default ``40d57da``, the last
   commit before the viewer was made light) the same for that revision's
   ``web/scene.py``, read with ``git show``, as the baseline.
2. *Browser* (Debian chromium through Playwright, software WebGL): a real
   uvicorn server on a fresh SQLite file holding the plan; the time from
   opening ``/viewer/?plan=ID`` to the panel showing pose 1 (the server
   prepares the plan on this first visit) and again for a second visit (the
   prepared plan is shared), the bytes the viewer's websocket received, frames
   per second over 3 s while idle and while playing (the chart then runs at
   25 Hz), the median and worst latency of a step
   (the arrow key, to the panel showing the next pose) over ``--steps`` steps, and of
   ``--jumps`` jumps across the plant with the pose box (each moves the
   full-resolution window).

The plan is made once per size (``planner.examples.electrolyzer``, seed 1) and
kept in ``--cache`` (default: a folder under the system's temp dir). Figures go
to stdout; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CHROMIUM = "/usr/bin/chromium"
FPS_JS = (
    "() => new Promise(r => { let n = 0; const t0 = performance.now();"
    " const f = () => { n++; if (performance.now() - t0 < 3000) requestAnimationFrame(f);"
    " else r(Math.round(10 * n * 1000 / (performance.now() - t0)) / 10); }; requestAnimationFrame(f); })"
)
"""Animation frames per second over 3 s."""


def plan_document(fittings: int, cache: Path) -> Path:
    """The plan of the generated plant (made once, then read from ``cache``)."""
    path = cache / f"electrolyzer-{fittings}-seed1.plan.json"
    if not path.exists():
        from planner.catalog_file import builtin_catalog
        from planner.examples import electrolyzer
        from planner.layout_io import layout_from_data
        from planner.pipeline import PlanOptions, plan_layout
        from planner.plan import plan_to_dict

        t0 = time.perf_counter()
        plan = plan_layout(layout_from_data(electrolyzer(fittings, seed=1)), builtin_catalog(), PlanOptions())
        print(f"planned {fittings} fittings in {time.perf_counter() - t0:.1f} s: {plan.n_poses:,} poses")
        cache.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(plan_to_dict(plan)))
    return path


# --- 1. prepare, in a subprocess ---------------------------------------------------------


def _prepare_child(document_path: str, scene_file: str | None) -> dict[str, Any]:
    import importlib.util
    import resource
    import tracemalloc

    from planner.catalog_file import builtin_catalog
    from web.catalog import MemoCatalog

    if scene_file:
        spec = importlib.util.spec_from_file_location("scene_before", scene_file)
        assert spec is not None and spec.loader is not None
        scene = importlib.util.module_from_spec(spec)
        sys.modules["scene_before"] = scene  # dataclasses look their module up
        spec.loader.exec_module(scene)
    else:
        import web.scene as scene
    document = json.loads(Path(document_path).read_text())
    catalog = MemoCatalog(builtin_catalog())
    catalog.fitting_type_names()
    t0 = time.perf_counter()
    p = scene.prepare_plan(1, "bench", document, catalog)
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    del p
    tracemalloc.start()  # a second time, for the heap (tracemalloc slows Python down: not timed)
    base = tracemalloc.get_traced_memory()[0]
    p = scene.prepare_plan(1, "bench", document, catalog)
    current, peak = tracemalloc.get_traced_memory()
    out: dict[str, Any] = {
        "prepare_s": round(wall, 2),
        "heap_peak_mb": round((peak - base) / 2**20, 1),
        "heap_kept_mb": round((current - base) / 2**20, 1),
        "max_rss_mb": round(rss, 1),
        "poses": p.n_poses,
    }
    if hasattr(p, "scene_size"):
        out.update(p.scene_size())
    else:  # the baseline: everything at full resolution, one node each
        out.update(
            {
                "path_line_segments": len(p.path_segments),
                "circle_line_segments": len(p.circle_segments),
                "circle_points": 0,
                "mesh_vertices": len(p.pipe_vertices) + sum(len(f.vertices) for f in p.fittings),
                "mesh_instances": sum(len(f.positions) for f in p.fittings),
                "pose_axes": len(range(0, p.n_poses, max(1, -(-p.n_poses // 20_000)))),
                "scene_nodes": 5 + len(p.fittings),
            }
        )
    return out


def prepare_figures(document: Path, before: str | None) -> dict[str, dict[str, Any]]:
    runs: dict[str, str | None] = {"after": None}
    tmp = tempfile.TemporaryDirectory()
    if before:
        try:
            old = subprocess.run(["git", "show", f"{before}:web/scene.py"], cwd=ROOT, capture_output=True, text=True, check=True)
            path = Path(tmp.name) / "scene_before.py"
            path.write_text(old.stdout)
            runs = {"before": str(path), **runs}
        except (OSError, subprocess.CalledProcessError) as exc:
            print(f"baseline {before}: not available ({exc})")
    out: dict[str, dict[str, Any]] = {}
    for label, scene_file in runs.items():
        code = (
            "import json, sys; sys.path.insert(0, sys.argv[1]); from bench.bench_viewer import _prepare_child; "
            "print(json.dumps(_prepare_child(sys.argv[2], sys.argv[3] or None)))"
        )
        proc = subprocess.run(
            [sys.executable, "-c", code, str(ROOT), str(document), scene_file or ""], capture_output=True, text=True, cwd=ROOT
        )
        if proc.returncode != 0:
            print(f"{label}: failed\n{proc.stderr[-2000:]}")
            continue
        out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    tmp.cleanup()
    return out


# --- 2. a real browser -------------------------------------------------------------------


def _serve(document: Path, folder: Path) -> tuple[str, int, Any]:
    from db import documents
    from db.engine import connect, sqlite_url
    from db.migrate import upgrade
    from db.seed import seed
    from server.app import create_app
    from server.background import BackgroundServer
    from sniffpath.settings import get_settings

    url = sqlite_url(folder / "bench.db")
    upgrade(url)
    db = connect(url)
    seed(db)
    plan_id = documents.create_plan(db, "bench: generated plant", json.loads(document.read_text())).id
    db.dispose()
    running = BackgroundServer(create_app(get_settings(database_url=url, api_tokens="bench-viewer-token-0123456789:editor")))
    return running.base_url, plan_id, running


def _pose_box(page: Any) -> Any:
    return page.locator(
        "xpath=//label[normalize-space()='Pose']/ancestor::div[.//input[@type='text']][1]//input[@type='text']"
    ).first


def _count_websocket_bytes(page: Any) -> list[int]:
    """A one-item list that adds up the bytes every websocket of ``page`` receives."""
    received = [0]

    def add(frame: Any) -> None:
        received[0] += len(frame)

    page.on("websocket", lambda ws: ws.on("framereceived", add))
    return received


def browser_figures(document: Path, n_poses: int, steps: int, jumps: int) -> dict[str, Any]:
    from playwright.sync_api import sync_playwright

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as folder:
        base, plan_id, server = _serve(document, Path(folder))
        try:
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
                for visit in ("first", "second"):
                    context = browser.new_context(viewport={"width": 1400, "height": 1000})
                    page = context.new_page()
                    page.set_default_timeout(600_000)
                    received = _count_websocket_bytes(page)
                    t0 = time.perf_counter()
                    page.goto(f"{base}/viewer/?plan={plan_id}")
                    page.get_by_text(f"Pose 1 of {n_poses}").wait_for()
                    out[f"{visit}_visit_to_pose_1_s"] = round(time.perf_counter() - t0, 2)
                    page.wait_for_timeout(3000)  # let the scene arrive and render
                    out[f"{visit}_visit_websocket_mb"] = round(received[0] / 2**20, 1)
                    if visit == "second":
                        break
                    context.close()
                out["idle_fps"] = page.evaluate(FPS_JS)
                page.get_by_role("button", name="Play").click()  # the probe moves, the chart runs at 25 Hz
                out["playing_fps"] = page.evaluate(FPS_JS)
                page.get_by_role("button", name="Pause").click()
                page.get_by_role("button", name="Play").wait_for()
                page.get_by_role("button", name="Previous").click()  # back to the first pose (play moved on)
                box = _pose_box(page)
                box.fill("0")
                box.press("Enter")
                page.get_by_text(f"Pose 1 of {n_poses}").wait_for()
                step_s = []
                page.get_by_role("button", name="Next").click()  # the first by the button, then the arrow key
                page.get_by_text(f"Pose 2 of {n_poses}").wait_for()
                for k in range(2, steps + 2):
                    t0 = time.perf_counter()
                    page.keyboard.press("ArrowRight")
                    page.get_by_text(f"Pose {k + 1} of {n_poses}").wait_for()
                    step_s.append(time.perf_counter() - t0)
                jump_s = []
                box = _pose_box(page)
                for j in range(1, jumps + 1):
                    target = (j * n_poses) // (jumps + 1)
                    t0 = time.perf_counter()
                    box.fill(str(target))
                    box.press("Enter")
                    page.get_by_text(f"Pose {target + 1} of {n_poses}").wait_for()
                    jump_s.append(time.perf_counter() - t0)
                out["step_median_ms"] = round(1000 * statistics.median(step_s))
                out["step_max_ms"] = round(1000 * max(step_s))
                out["jump_median_ms"] = round(1000 * statistics.median(jump_s))
                out["jump_max_ms"] = round(1000 * max(jump_s))
                browser.close()
        finally:
            server.stop()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fittings", type=int, default=5000)
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--jumps", type=int, default=5)
    parser.add_argument("--before", default="40d57da", help="git revision of the baseline web/scene.py ('' for none)")
    parser.add_argument("--no-browser", action="store_true")
    parser.add_argument("--cache", type=Path, default=Path(tempfile.gettempdir()) / "sniffpath-bench-viewer")
    args = parser.parse_args()

    document = plan_document(args.fittings, args.cache)
    figures = prepare_figures(document, args.before or None)
    keys = [k for k in ("before", "after") if k in figures]
    print(f"\nprepare_plan, {args.fittings} fittings:")
    rows = sorted(
        {k for f in figures.values() for k in f}, key=lambda k: list(figures[keys[-1]]).index(k) if k in figures[keys[-1]] else 99
    )
    print(f"  {'':24s}" + "".join(f"{k:>14s}" for k in keys))
    for row in rows:
        print(f"  {row:24s}" + "".join(f"{figures[k].get(row, '-')!s:>14s}" for k in keys))
    if args.no_browser:
        return
    if not Path(CHROMIUM).exists():
        print("\nbrowser: skipped (no /usr/bin/chromium)")
        return
    n_poses = int(figures[keys[-1]]["poses"])
    print(f"\nbrowser (chromium, software WebGL), {args.fittings} fittings, {n_poses:,} poses:")
    for key, value in browser_figures(document, n_poses, args.steps, args.jumps).items():
        print(f"  {key:28s}{value!s:>10s}")


if __name__ == "__main__":
    main()

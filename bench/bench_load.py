"""Load benchmark: the real server under concurrent planners, catalogue traffic and live-reading websockets.

Starts ``docker/start.sh`` (migrate, seed, uvicorn) on a free loopback port with a
fresh SQLite file in a temporary folder, then runs three bounded phases with a
small asyncio client (httpx; ``websockets`` for the stream):

1. upload-and-plan: ``--planners`` concurrent clients (default 20), each
   ``--rounds`` times: upload the paper-bend layout, plan it, download the CSV
   export (skipped, saying so, if the server has no ``/api/plans``);
2. catalogue and exports: the same number of clients reading fitting types and
   exporting a plan, ``--requests`` each;
3. viewer-like sessions: ``--sessions`` websockets on ``/api/simulate/stream``
   streaming ``--poses`` probe poses each at full speed (if the route exists).

Reports requests/s, p50/p99 latency and errors per phase (``--json FILE`` writes
them). Loopback only; every loop is bounded in count and by ``--deadline`` seconds,
and the server is stopped at the end. Exit 1 if any request failed.

    .venv/bin/python bench/bench_load.py              # the figures in docs/hardening.md
    .venv/bin/python bench/bench_load.py --planners 5 --rounds 1 --requests 10 --sessions 2
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
ADMIN_TOKEN = "bench-admin-token-loopback-only"


@dataclass
class Phase:
    """Latencies (s) and errors of one phase."""

    name: str
    latencies: list[float] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    skipped: str = ""

    def record(self, started: float, ok: bool, what: str) -> None:
        self.latencies.append(time.perf_counter() - started)
        if not ok:
            self.errors.append(what)

    def summary(self) -> dict[str, Any]:
        lat = sorted(self.latencies)
        n = len(lat)

        def pct(q: float) -> float:
            return round(1000 * lat[min(n - 1, int(q * n))], 1) if n else 0.0

        return {
            "phase": self.name,
            "requests": n,
            "errors": len(self.errors),
            "wall_s": round(self.wall_s, 2),
            "req_per_s": round(n / self.wall_s, 1) if self.wall_s else 0.0,
            "p50_ms": pct(0.50),
            "p99_ms": pct(0.99),
            "mean_ms": round(1000 * statistics.fmean(lat), 1) if n else 0.0,
            "skipped": self.skipped,
            "first_errors": self.errors[:5],
        }


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(folder: Path, port: int) -> subprocess.Popen[bytes]:
    env = {
        **os.environ,
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
        "SNIFFPATH_DATABASE_URL": f"sqlite:///{folder / 'bench.db'}",
        "SNIFFPATH_HOST": "127.0.0.1",
        "SNIFFPATH_PORT": str(port),
        "SNIFFPATH_API_TOKENS": f"{ADMIN_TOKEN}:admin",
        "SNIFFPATH_LOG_LEVEL": "warning",
    }
    log = (folder / "server.log").open("wb")
    return subprocess.Popen([str(ROOT / "docker" / "start.sh")], cwd=folder, env=env, stdout=log, stderr=subprocess.STDOUT)


async def wait_healthy(base: str, proc: subprocess.Popen[bytes], timeout_s: float = 90) -> None:
    deadline = time.monotonic() + timeout_s
    async with httpx.AsyncClient(base_url=base, timeout=5) as client:
        while time.monotonic() < deadline:
            if proc.poll() is not None:
                raise SystemExit(f"the server exited with {proc.returncode}")
            try:
                if (await client.get("/api/health")).status_code == 200:
                    return
            except httpx.TransportError:
                pass
            await asyncio.sleep(0.3)
    raise SystemExit("the server did not become healthy in time")


def paper_bend_json() -> bytes:
    sys.path.insert(0, str(ROOT))
    from planner.examples import paper_bend

    return json.dumps(paper_bend()).encode()


async def planner_client(client: httpx.AsyncClient, phase: Phase, layout: bytes, rounds: int, deadline: float) -> str | None:
    """Upload, plan, export ``rounds`` times; returns one plan id (for phase 2)."""
    plan_id = None
    for k in range(rounds):
        if time.monotonic() > deadline:
            phase.errors.append("deadline reached")
            return plan_id
        t = time.perf_counter()
        r = await client.post("/api/layouts", content=layout, headers={"Content-Type": "application/json"})
        phase.record(t, r.status_code == 201, f"upload {r.status_code} {r.text[:200]}")
        if r.status_code != 201:
            continue
        t = time.perf_counter()
        r = await client.post("/api/plans", json={"layout_id": r.json()["id"], "name": f"bench {k}"})
        phase.record(t, r.status_code == 201, f"plan {r.status_code} {r.text[:200]}")
        if r.status_code != 201:
            continue
        plan_id = r.json()["id"]
        t = time.perf_counter()
        r = await client.get(f"/api/plans/{plan_id}/exports/csv")
        phase.record(t, r.status_code == 200, f"export {r.status_code} {r.text[:200]}")
    return plan_id


async def catalogue_client(
    client: httpx.AsyncClient, phase: Phase, plan_doc: dict[str, Any] | None, n: int, deadline: float
) -> None:
    for k in range(n):
        if time.monotonic() > deadline:
            phase.errors.append("deadline reached")
            return
        t = time.perf_counter()
        if k % 3 == 0:
            r = await client.get("/api/fitting-types")
        elif k % 3 == 1:
            r = await client.get("/api/sensor-profiles")
        elif plan_doc is not None:
            r = await client.post("/api/exports/csv", json=plan_doc)
        else:
            r = await client.get("/api/fitting-types/1")
        phase.record(t, r.status_code == 200, f"{r.request.method} {r.request.url.path} {r.status_code}")


async def stream_session(url: str, phase: Phase, poses: int, deadline: float) -> None:
    from websockets.asyncio.client import connect

    async with connect(url, open_timeout=10) as ws:
        t = time.perf_counter()
        await ws.send(json.dumps({"sensor": "XXS-H2"}))
        ready = json.loads(await ws.recv())
        phase.record(t, bool(ready.get("ready")), f"stream start {ready}")
        for i in range(poses):
            if time.monotonic() > deadline:
                phase.errors.append("deadline reached")
                return
            t = time.perf_counter()
            await ws.send(json.dumps({"t_s": 0.05 * i, "position_m": [0.001 * i, 0.0, 0.1]}))
            sample = json.loads(await ws.recv())
            phase.record(t, "reading_ppm" in sample, f"stream sample {sample}")


async def run(args: argparse.Namespace) -> list[dict[str, Any]]:
    folder = Path(tempfile.mkdtemp(prefix="sniffpath-bench-"))
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = start_server(folder, port)
    deadline = time.monotonic() + args.deadline
    results: list[Phase] = []
    try:
        await wait_healthy(base, proc)
        limits = httpx.Limits(max_connections=args.planners + args.sessions + 4)
        async with httpx.AsyncClient(base_url=base, timeout=args.deadline, limits=limits) as admin:
            r = await admin.post(
                "/api/tokens", json={"role": "planner", "name": "bench"}, headers={"Authorization": f"Bearer {ADMIN_TOKEN}"}
            )
            r.raise_for_status()
            planner_token = r.json()["token"]  # a stored, hashed token: the lookup is part of what is measured
            has_plans = (await admin.get("/api/plans")).status_code == 200
            paths = (await admin.get("/openapi.json")).json().get("paths", {})
        headers = {"Authorization": f"Bearer {planner_token}"}
        async with httpx.AsyncClient(base_url=base, timeout=args.deadline, limits=limits, headers=headers) as client:
            plan = Phase(f"upload-and-plan x{args.planners}")
            plan_doc = None
            if has_plans:
                t0 = time.perf_counter()
                layout = paper_bend_json()
                ids = await asyncio.gather(
                    *(planner_client(client, plan, layout, args.rounds, deadline) for _ in range(args.planners))
                )
                plan.wall_s = time.perf_counter() - t0
                some = next((i for i in ids if i is not None), None)
                if some is not None:
                    plan_doc = (await client.get(f"/api/plans/{some}")).json().get("document")
            else:
                plan.skipped = "the server has no /api/plans yet"
            results.append(plan)

            cat = Phase(f"catalogue+exports x{args.planners}")
            t0 = time.perf_counter()
            await asyncio.gather(
                *(catalogue_client(client, cat, plan_doc, args.requests, deadline) for _ in range(args.planners))
            )
            cat.wall_s = time.perf_counter() - t0
            results.append(cat)

        ws = Phase(f"live-reading websockets x{args.sessions}")
        if "/api/simulate/pass" in paths or has_plans:
            t0 = time.perf_counter()
            url = f"ws://127.0.0.1:{port}/api/simulate/stream"
            outcomes = await asyncio.gather(
                *(stream_session(url, ws, args.poses, deadline) for _ in range(args.sessions)), return_exceptions=True
            )
            ws.errors += [repr(o) for o in outcomes if isinstance(o, BaseException)]
            ws.wall_s = time.perf_counter() - t0
        else:
            ws.skipped = "the server has no /api/simulate/stream"
        results.append(ws)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return [p.summary() for p in results]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planners", type=int, default=20, help="concurrent planner clients (default 20)")
    parser.add_argument("--rounds", type=int, default=2, help="upload-plan-export rounds per planner (default 2)")
    parser.add_argument("--requests", type=int, default=30, help="catalogue/export requests per client (default 30)")
    parser.add_argument("--sessions", type=int, default=10, help="concurrent websocket sessions (default 10)")
    parser.add_argument("--poses", type=int, default=200, help="poses streamed per session (default 200)")
    parser.add_argument("--deadline", type=float, default=600, help="stop every phase after this many seconds (default 600)")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()
    results = asyncio.run(run(args))
    print(f"{'phase':34} {'requests':>8} {'errors':>6} {'req/s':>8} {'p50 ms':>8} {'p99 ms':>8}")
    for r in results:
        if r["skipped"]:
            print(f"{r['phase']:34} skipped: {r['skipped']}")
            continue
        print(f"{r['phase']:34} {r['requests']:>8} {r['errors']:>6} {r['req_per_s']:>8} {r['p50_ms']:>8} {r['p99_ms']:>8}")
        for e in r["first_errors"]:
            print(f"  error: {e}")
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    return 1 if any(r["errors"] for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())

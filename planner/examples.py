"""Example layouts: the study's two validation cases and a generated electrolyzer plant.

All builders return layout data in file form (``sniffpath.layout/1``, millimetres),
ready to be written as JSON or YAML or validated with
:func:`planner.layout_io.layout_from_data`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

TUBE_OD_MM = 6.35
UNION = "HyLok CUA-4-STEL"
ELBOW = "HyLok CUL-4-STEL"
TEE = "HyLok CUT-4-STEL"
UNION_HALF_MM = 22.6
"""Centre to nut end of the union (see the seed catalogue)."""
LEG_MM = 20.6
"""Centre to nut end of the elbow and tee legs."""

FLOOR = {"id": "support_plate", "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}


def _pipe(pid: str, *points: list[float], **extra: Any) -> dict[str, Any]:
    return {"id": pid, "type": "pipe", "outer_diameter": TUBE_OD_MM, "axis": [list(map(float, p)) for p in points], **extra}


def _fitting(
    fid: str, ftype: str, position: list[float], axis: list[float], roll_deg: float = 0.0, **attributes: Any
) -> dict[str, Any]:
    out: dict[str, Any] = {
        "id": fid,
        "type": "fitting",
        "fitting_type": ftype,
        "pose": {"position": [float(c) for c in position], "axis": [float(c) for c in axis], "roll_deg": float(roll_deg)},
    }
    if attributes:
        out["attributes"] = attributes
    return out


def paper_union() -> dict[str, Any]:
    """Validation case 1 (paper Sec. pipe:validation): two horizontal pipes joined by a union."""
    z = 50.0
    return {
        "format": "sniffpath.layout/1",
        "name": "paper validation case 1: two horizontal pipes and a union",
        "units": "mm",
        "strategy": "nearest",
        "mounting_surfaces": [FLOOR],
        "components": [
            _pipe("pipe_left", [-222.6, 0, z], [-UNION_HALF_MM, 0, z]),
            _fitting("union", UNION, [0, 0, z], [1, 0, 0], mode="straight", access_direction=[0.0, 0.0, 1.0]),
            _pipe("pipe_right", [UNION_HALF_MM, 0, z], [222.6, 0, z]),
        ],
    }


def paper_bend() -> dict[str, Any]:
    """Validation case 2: the pipe-bend demonstrator, two fittings and three pipes.

    The middle pipe runs horizontal, vertical, horizontal, joined by two bends; the
    first fitting is assigned the plunging path, the second the straight pass.
    """
    z0, z1 = 100.0, 400.0
    return {
        "format": "sniffpath.layout/1",
        "name": "paper validation case 2: pipe-bend demonstrator",
        "units": "mm",
        "strategy": "nearest",
        "mounting_surfaces": [FLOOR],
        "components": [
            _pipe("pipe_in", [-300, 0, z0], [-UNION_HALF_MM, 0, z0]),
            _fitting("union_low", UNION, [0, 0, z0], [1, 0, 0], mode="plunging", access_direction=[0.0, 0.0, 1.0]),
            _pipe(
                "pipe_bend",
                [UNION_HALF_MM, 0, z0],
                [200, 0, z0],
                [200, 0, z1],
                [400, 0, z1],
                bend_radius=30.0,
            ),
            _fitting(
                "union_high", UNION, [400 + UNION_HALF_MM, 0, z1], [1, 0, 0], mode="straight", access_direction=[0.0, 0.0, 1.0]
            ),
            _pipe("pipe_out", [400 + 2 * UNION_HALF_MM, 0, z1], [700, 0, z1]),
        ],
    }


def electrolyzer(fittings: int, seed: int = 0) -> dict[str, Any]:
    """A modular-electrolyzer-like plant with exactly ``fittings`` fittings, deterministic for ``seed``.

    Racks stand side by side in rows. Each rack has a horizontal header along x at
    a low height with tees whose branches rise as vertical lines; each line has one
    or two unions, an elbow at the top turning horizontal (toward +y, away from the
    rack plane), and a union on the short horizontal run that follows. Fittings left over are unions set into header runs.
    Every pipe end meets a fitting port or is an open stub.
    """
    if fittings < 1:
        raise ValueError(f"fittings must be >= 1, got {fittings}")
    rng = np.random.default_rng(seed)
    comps: list[dict[str, Any]] = []
    remaining = fittings
    rack = 0
    racks_per_row = 10
    while remaining > 0:
        risers = int(rng.integers(8, 17))
        x0 = (rack % racks_per_row) * 2600.0
        y = (rack // racks_per_row) * 450.0
        z_header = float(rng.choice([80.0, 120.0, 160.0]))
        pitch = float(rng.choice([120.0, 140.0, 160.0]))
        # Decide the risers of this rack first (4 or 5 fittings each), then the leftovers.
        plan: list[int] = []
        budget = remaining
        while len(plan) < risers and budget >= 4:
            size = 5 if (budget >= 5 and rng.random() < 0.25) else 4
            plan.append(size)
            budget -= size
        # Fewer than 4 fittings left: they become unions in this rack's header stub.
        header_unions = budget if budget < 4 else 0
        remaining = budget - header_unions
        tee_x = [x0 + 100.0 + i * pitch for i in range(len(plan))]
        tag = f"r{rack:03d}"
        # Header: a stub holding the leftover unions, tee-to-tee runs, an open stub.
        first = (tee_x[0] if tee_x else x0 + 200.0) - LEG_MM
        stub = 80.0 + (2 * UNION_HALF_MM + 60.0) * header_unions
        runs = [(first - stub, first)]
        runs += [(tee_x[i] + LEG_MM, tee_x[i + 1] - LEG_MM) for i in range(len(tee_x) - 1)]
        if tee_x:
            runs.append((tee_x[-1] + LEG_MM, tee_x[-1] + LEG_MM + 80.0))
        for k, (a, b) in enumerate(runs):
            n_unions = header_unions if k == 0 else 0
            xs = [a]
            for u in range(n_unions):
                cx = a + (b - a) * (u + 1) / (n_unions + 1)
                xs += [cx - UNION_HALF_MM, cx + UNION_HALF_MM]
                comps.append(_fitting(f"{tag}_hu{u}", UNION, [cx, y, z_header], [1, 0, 0]))
            xs.append(b)
            for s in range(0, len(xs), 2):
                comps.append(_pipe(f"{tag}_h{k}_{s // 2}", [xs[s], y, z_header], [xs[s + 1], y, z_header]))
        for i, size in enumerate(plan):
            x = tee_x[i]
            lid = f"{tag}_l{i:02d}"
            comps.append(_fitting(f"{lid}_tee", TEE, [x, y, z_header], [1, 0, 0]))
            z_top = z_header + float(rng.integers(5, 11)) * 60.0
            n_vertical_unions = size - 3
            bottom = z_header + LEG_MM
            top = z_top - LEG_MM
            zs = [bottom]
            for u in range(n_vertical_unions):
                cz = bottom + (top - bottom) * (u + 1) / (n_vertical_unions + 1)
                zs += [cz - UNION_HALF_MM, cz + UNION_HALF_MM]
                comps.append(_fitting(f"{lid}_vu{u}", UNION, [x, y, cz], [0, 0, 1]))
            zs.append(top)
            for s in range(0, len(zs), 2):
                comps.append(_pipe(f"{lid}_v{s // 2}", [x, y, zs[s]], [x, y, zs[s + 1]]))
            # Elbow: leg a down onto the riser, leg b toward +y (roll 90°: local +z -> world +y),
            # away from the rack plane so neighbouring lines never cross.
            comps.append(_fitting(f"{lid}_elbow", ELBOW, [x, y, z_top], [0, 0, 1], 90.0))
            run = float(rng.choice([100.0, 120.0]))
            uy = y + LEG_MM + run / 2 + UNION_HALF_MM
            comps.append(_pipe(f"{lid}_t0", [x, y + LEG_MM, z_top], [x, uy - UNION_HALF_MM, z_top]))
            comps.append(_fitting(f"{lid}_tu", UNION, [x, uy, z_top], [0, 1, 0]))
            comps.append(_pipe(f"{lid}_t1", [x, uy + UNION_HALF_MM, z_top], [x, uy + UNION_HALF_MM + 40.0, z_top]))
        rack += 1
    return {
        "format": "sniffpath.layout/1",
        "name": f"generated electrolyzer: {fittings} fittings, seed {seed}",
        "units": "mm",
        "strategy": "nearest",
        "mounting_surfaces": [FLOOR],
        "components": comps,
    }


EXAMPLES = {"paper-union": paper_union, "paper-bend": paper_bend}

"""URScript export: a strict parser checks the syntax, then every move is compared with the plan."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.errors import InputError
from planner.exports import export_plan
from planner.exports.frames import poses_in_frame
from tests.test_export_plans import T_world_probe_of, assert_poses_close, fixture_plan, rotated_union_plan

NUM = r"-?\d+(?:\.\d+)?"
POSE = rf"p\[\s*({NUM})\s*,\s*({NUM})\s*,\s*({NUM})\s*,\s*({NUM})\s*,\s*({NUM})\s*,\s*({NUM})\s*\]"
STATEMENTS = {
    "movel": re.compile(rf"movel\({POSE}, a=({NUM}), v=({NUM})(?:, r=({NUM}))?\)"),
    "sleep": re.compile(rf"sleep\(({NUM})\)"),
    "set_tcp": re.compile(rf"set_tcp\({POSE}\)"),
}


@dataclass
class Program:
    name: str
    moves: list[dict[str, float | list[float]]] = field(default_factory=list)
    sleeps: list[tuple[int, float]] = field(default_factory=list)
    """(number of moves before the sleep, seconds)."""
    tcp: list[float] | None = None


def _finite(text: str) -> float:
    x = float(text)
    assert math.isfinite(x), f"not finite: {text}"
    return x


def parse_urscript(text: str) -> Program:
    """Parse the subset SniffPath writes; fail on anything else.

    Every line is a comment, ``def NAME():``, ``end`` or one known statement
    indented by two spaces inside the function; brackets balance per line.
    """
    lines = text.split("\n")
    assert lines[-1] == "", "file must end with a newline"
    program: Program | None = None
    ended = False
    for n, line in enumerate(lines[:-1], start=1):
        where = f"line {n}: {line!r}"
        assert "\t" not in line and line == line.rstrip(), where
        depth = 0
        for ch in line.split("#", 1)[0]:
            depth += {"(": 1, "[": 1, ")": -1, "]": -1}.get(ch, 0)
            assert depth >= 0, f"unbalanced brackets, {where}"
        assert depth == 0, f"unbalanced brackets, {where}"
        stripped = line.strip()
        if stripped.startswith("#") or not stripped:
            continue
        if program is None:
            m = re.fullmatch(r"def ([a-z_][a-z0-9_]*)\(\):", line)
            assert m, f"expected 'def name():', {where}"
            program = Program(m.group(1))
            continue
        assert not ended, f"statement after 'end', {where}"
        if line == "end":
            ended = True
            continue
        assert line.startswith("  ") and not line.startswith("   "), f"indentation, {where}"
        body = line[2:].split("  #", 1)[0]
        kind = body.split("(", 1)[0]
        assert kind in STATEMENTS, f"unknown statement {kind!r}, {where}"
        m = STATEMENTS[kind].fullmatch(body)
        assert m, f"malformed {kind}, {where}"
        nums = [None if g is None else _finite(g) for g in m.groups()]
        if kind == "movel":
            move: dict[str, float | list[float]] = {
                "pose": [float(x) for x in nums[:6] if x is not None],
                "a": nums[6],
                "v": nums[7],
            }
            if nums[8] is not None:
                move["r"] = nums[8]
            assert move["a"] > 0 and move["v"] > 0, f"a and v must be > 0, {where}"
            program.moves.append(move)
        elif kind == "sleep":
            assert nums[0] is not None and nums[0] >= 0
            program.sleeps.append((len(program.moves), nums[0]))
        else:
            assert program.tcp is None and not program.moves, f"set_tcp once, before the moves, {where}"
            program.tcp = [float(x) for x in nums if x is not None]
    assert program is not None and ended, "needs 'def name():' ... 'end'"
    return program


def _T_of_ur(poses: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(poses)
    return a[:, :3], Rotation.from_rotvec(a[:, 3:]).as_matrix()


def test_one_movel_per_pose_at_the_plan_speed() -> None:
    plan = fixture_plan()
    result = export_plan(plan, "urscript")
    assert result.filename_suffix == ".script"
    prog = parse_urscript(result.data.decode())
    assert prog.name == "sniffpath_plan" and prog.tcp is None
    assert len(prog.moves) == plan.n_poses
    pos, R = _T_of_ur([m["pose"] for m in prog.moves])  # type: ignore[misc]
    assert_poses_close(T_world_probe_of(plan), pos, R)
    v = np.array([m["v"] for m in prog.moves])
    moving = plan.v_m_s > 0
    np.testing.assert_allclose(v[moving], plan.v_m_s[moving], atol=1e-9)
    assert all("r" not in m for m in prog.moves)
    # The dwell: its zero-length move, then the hold.
    dwell = np.flatnonzero(~moving)
    assert prog.sleeps == [(int(i) + 1, pytest.approx(float(plan.t_s[i] - plan.t_s[i - 1]), abs=1e-9)) for i in dwell]


def test_base_frame_and_tool_offset() -> None:
    plan = rotated_union_plan()
    base = [0.4, -0.3, 0.02, 0.0, 0.0, math.pi / 2]  # UR pose of the base in the union's frame
    tool = [0.0, 0.0, 0.16, 0.0, 0.0, 0.0]
    prog = parse_urscript(export_plan(plan, "urscript", frame="union", base=base, tool_offset=tool).data.decode())
    np.testing.assert_allclose(prog.tcp, tool, atol=1e-12)
    T_union_base = np.eye(4)
    T_union_base[:3, :3] = Rotation.from_rotvec(base[3:]).as_matrix()
    T_union_base[:3, 3] = base[:3]
    expected = np.linalg.inv(T_union_base) @ poses_in_frame(plan, "union").T_frame_probe
    pos, R = _T_of_ur([m["pose"] for m in prog.moves])  # type: ignore[misc]
    assert_poses_close(expected, pos, R)
    # A 4x4 base gives the same program.
    same = export_plan(plan, "urscript", frame="union", base=T_union_base, tool_offset=tool).data
    assert parse_urscript(same.decode()).moves == prog.moves


def test_blend_radius_never_overlaps() -> None:
    plan = fixture_plan()
    prog = parse_urscript(export_plan(plan, "urscript", blend_radius_m=0.05).data.decode())
    pts = np.array([m["pose"][:3] for m in prog.moves])  # type: ignore[index]
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    for i, m in enumerate(prog.moves):
        if "r" in m:
            assert 0 < i < len(prog.moves) - 1
            assert m["r"] <= 0.45 * min(step[i - 1], step[i]) + 1e-9
            assert plan.v_m_s[i] > 0 and plan.v_m_s[i + 1] > 0
    assert any("r" in m for m in prog.moves)


def test_parser_is_strict() -> None:
    good = "def p():\n  movel(p[0.1, 0.0, 0.0, 0.0, 0.0, 0.0], a=0.5, v=0.02)\nend\n"
    assert len(parse_urscript(good).moves) == 1
    for bad in (
        good.replace("movel(", "movej("),
        good.replace("0.02)", "0.02"),
        good.replace("v=0.02", "v=nan"),
        good.replace("v=0.02", "v=1e-2"),
        good.replace("end\n", ""),
    ):
        with pytest.raises(AssertionError):
            parse_urscript(bad)


def test_bad_base_is_refused_with_what_came() -> None:
    with pytest.raises(
        InputError, match=r"base: expected \[x, y, z, rx, ry, rz\] \(m, rad\) or a \(4, 4\) transform, got shape \(3,\)"
    ):
        export_plan(fixture_plan(), "urscript", base=[1, 2, 3])
    with pytest.raises(InputError, match=r"tool_offset: a \(4, 4\) transform must be rigid"):
        export_plan(fixture_plan(), "urscript", tool_offset=np.diag([2.0, 1, 1, 1]))

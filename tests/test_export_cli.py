"""``sniffpath export``: the real console script, every format, and its refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from planner.exports import FORMATS, export_plan
from planner.plan import plan_to_dict
from tests.conftest import run_cli
from tests.test_export_plans import fixture_plan


@pytest.fixture
def plan_file(tmp_path: Path) -> Path:
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(plan_to_dict(fixture_plan())), encoding="utf-8")
    return path


def test_every_format_through_the_cli(tmp_path: Path, plan_file: Path) -> None:
    for fmt in FORMATS:
        out = tmp_path / f"out-{fmt}"
        r = run_cli("export", str(plan_file), "--format", fmt, "-o", str(out))
        assert r.code == 0, r.stderr
        assert out.stat().st_size > 0
        assert f"wrote {out}" in r.stderr
    # Same bytes as the library gives (the plan file round trip loses nothing that matters).
    from planner.plan import plan_from_dict

    plan = plan_from_dict(json.loads(plan_file.read_text()))
    assert (tmp_path / "out-csv").read_bytes() == export_plan(plan, "csv").data
    assert (tmp_path / "out-ros-path.speeds.yaml").exists()


def test_ros_sidecar_sits_next_to_the_output(tmp_path: Path, plan_file: Path) -> None:
    out = tmp_path / "run1.path.yaml"
    r = run_cli("export", str(plan_file), "-f", "ros-path", "-o", str(out), "--frame", "union")
    assert r.code == 0, r.stderr
    side = yaml.safe_load((tmp_path / "run1.path.speeds.yaml").read_text())
    assert side["frame_id"] == "union" and side["poses"] == 25
    assert yaml.safe_load(out.read_text())["header"]["frame_id"] == "union"


def test_csv_to_stdout_in_millimetres(plan_file: Path) -> None:
    r = run_cli("export", str(plan_file), "-f", "csv", "--units", "mm")
    assert r.code == 0, r.stderr
    header, first = r.stdout.splitlines()[:2]
    assert header.startswith("index,time_s,x_mm,y_mm,z_mm,qx,qy,qz,qw,speed_mm_s")
    assert np.isclose(float(first.split(",")[4]), 150.0)


def test_urscript_options(tmp_path: Path, plan_file: Path) -> None:
    out = tmp_path / "plan.script"
    r = run_cli(
        "export", str(plan_file), "-f", "urscript", "-o", str(out), "--base=-0.5,0,0,0,0,0", "--tool-offset", "0,0,0.15,0,0,0"
    )
    assert r.code == 0, r.stderr
    text = out.read_text()
    assert "set_tcp(p[0.0, 0.0, 0.15, 0.0, 0.0, 0.0])" in text
    assert "movel(p[0.2774, 0.0, 0.15," in text  # -0.2226 m in the world is 0.2774 m from the base


@pytest.mark.parametrize(
    "args,message",
    [
        (["-f", "csv", "--base", "1,2,3,0,0,0"], "base: applies to urscript only"),
        (["-f", "glb", "--units", "mm"], "units: only csv can be written in 'mm'"),
        (["-f", "json", "--frame", "union"], "frame: the native sniffpath.plan/1 file is always in the world frame"),
        (["-f", "csv", "--frame", "nope"], "frame: no component 'nope'"),
    ],
)
def test_bad_options_exit_2_saying_why(plan_file: Path, args: list[str], message: str) -> None:
    r = run_cli("export", str(plan_file), *args)
    assert r.code == 2
    assert message in r.stderr


def test_bad_plan_files_exit_2(tmp_path: Path) -> None:
    r = run_cli("export", str(tmp_path / "missing.json"), "-f", "csv")
    assert r.code == 2 and "missing.json: no such file" in r.stderr
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "sniffpath.layout/1"}')
    r = run_cli("export", str(bad), "-f", "csv")
    assert r.code == 2 and "unsupported format 'sniffpath.layout/1'" in r.stderr
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    r = run_cli("export", str(broken), "-f", "csv")
    assert r.code == 2 and "malformed JSON at line 1" in r.stderr

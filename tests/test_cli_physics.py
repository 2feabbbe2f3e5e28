"""The physics commands through the real CLI: JSON shapes, exit codes, messages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sniffpath.cli import main

KEYS = {"topology", "path", "probe", "v_mm_s", "rate_mln_min", "mean_peak_ppm", "sigma_ppm", "sm_kons", "detection_rate"}


def test_paper_cases_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "paper-cases", "--json", "--repetitions", "5"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert isinstance(rows, list) and len(rows) == 18
    assert all(set(r) == KEYS for r in rows)
    assert {r["v_mm_s"] for r in rows} == {10.0, 30.0}
    assert {r["topology"] for r in rows} == {"vertical_pipe", "horizontal_pipe", "horizontal_fitting", "vertical_fitting"}
    assert all(r["rate_mln_min"] == 20.0 for r in rows)


def test_fv_json_anchor(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["fv", "--t90", "8", "--velocity-mm-s", "20", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["retained_fraction"] == pytest.approx(0.209, abs=0.002)
    assert out["f_v"] == pytest.approx(1 / out["retained_fraction"], rel=1e-4)


def test_fv_plot(tmp_path: Path) -> None:
    png = tmp_path / "fv.png"
    assert main(["fv", "--plot", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_simulate_pass_json(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["simulate", "pass", "--topology", "horizontal_pipe", "--velocity-mm-s", "10", "--outflow-deg", "180", "--json"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert len(out["peaks_ppm"]) == 5 and out["sensor"] == "XXS-H2"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["fv", "--t90", "-1", "--velocity-mm-s", "20"], "--t90 must be >= 0"),
        (["fv", "--t90", "1"], "give --t90 and --velocity-mm-s"),
        (["fv", "--plot", "/no/such/folder/x.png"], "does not exist"),
        (["fv", "--plot", "x.jpg"], "expected a .png"),
        (["fv", "--t90", "1", "--velocity-mm-s", "1", "--case", "bogus"], "unknown case"),
        (["simulate", "pass", "--topology", "moon"], "invalid choice"),
        (["simulate", "pass", "--topology", "vertical_pipe", "--sensor", "nose"], "unknown sensor"),
        (["simulate", "pass", "--topology", "vertical_pipe", "--geometry", "gap"], "gap is a fitting"),
        (["simulate", "pass", "--topology", "vertical_pipe", "--velocity-mm-s", "0"], "must be > 0"),
        (["simulate", "paper-cases", "--repetitions", "0"], "between 1 and"),
    ],
)
def test_bad_arguments_exit_2_with_a_message(args: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        code = main(args)
        raise SystemExit(code)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err

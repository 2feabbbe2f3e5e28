"""``sniffpath plan`` and ``sniffpath verify`` through the real console script."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema

from planner.catalog_file import catalog_to_dict, seed_catalog_data
from tests.conftest import EXAMPLES, run_cli


def test_plan_writes_a_plan_that_matches_its_schema(tmp_path: Path) -> None:
    out = tmp_path / "bend-plan.json"
    r = run_cli("plan", str(EXAMPLES / "paper-bend.yaml"), "-o", str(out))
    assert r.code == 0, r.stderr
    assert "plan:" in r.stderr and "poses in" in r.stderr
    plan = json.loads(out.read_text())
    schema = json.loads(run_cli("schema", "plan").stdout)
    jsonschema.validate(plan, schema)
    assert plan["format"] == "sniffpath.plan/1" and plan["units"] == "m" and plan["sensor"] == "XXS-H2"
    kinds = {s["kind"] for s in plan["segments"]}
    assert {"straight", "plunging", "loop", "transit"} <= kinds
    assert next(o["component_id"] for o in plan["order"]) in ("pipe_in", "pipe_out")


def test_plan_options_and_other_formats(tmp_path: Path) -> None:
    r = run_cli(
        "plan", str(EXAMPLES / "paper-union.yaml"), "--format", "csv", "--strategy", "manual", "-o", str(tmp_path / "p.csv")
    )
    assert r.code == 0, r.stderr
    header = (tmp_path / "p.csv").read_text().splitlines()[0]
    assert "qx" in header and "qw" in header
    bad = run_cli("plan", str(EXAMPLES / "paper-union.yaml"), "--sensor", "Nose")
    assert bad.code == 2 and "sensor: unknown sensor profile 'Nose'; known: ASM-310, XXS-H2" in bad.stderr
    bad = run_cli("plan", str(EXAMPLES / "paper-union.yaml"), "--min-rate", "0")
    assert bad.code == 2 and "min_rate_mln_min: must be > 0, got 0" in bad.stderr
    bad = run_cli("plan", str(EXAMPLES / "paper-union.yaml"), "--format", "pdf")
    assert bad.code == 2 and "--format must be one of" in bad.stderr


def _catalog_with_threshold(tmp_path: Path, threshold: float) -> Path:
    data = seed_catalog_data()
    for s in data["sensor_profiles"]:
        s["threshold_ppm"] = threshold
    p = tmp_path / f"cat-{threshold:g}.json"
    p.write_text(json.dumps(data))
    return p


def test_verify_exit_codes_follow_the_verdict(tmp_path: Path) -> None:
    easy = _catalog_with_threshold(tmp_path, 1.0)
    r = run_cli("verify", str(EXAMPLES / "paper-union.yaml"), "--catalog", str(easy), "--json", "--repetitions", "3")
    assert r.code == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["verified"] is True
    assert {"features", "baseline_straight"} <= set(report)
    assert {"component_id", "feature_id", "worst_sm_kons", "worst_direction_deg", "detection_probability"} <= set(
        report["features"][0]
    )
    hard = _catalog_with_threshold(tmp_path, 1e7)
    r = run_cli("verify", str(EXAMPLES / "paper-union.yaml"), "--catalog", str(hard), "--repetitions", "3", "--no-baseline")
    assert r.code == 1
    assert "NOT VERIFIED" in r.stdout and "FAIL" in r.stdout


def test_verify_a_plan_file(tmp_path: Path) -> None:
    easy = _catalog_with_threshold(tmp_path, 1.0)
    plan = tmp_path / "plan.json"
    assert run_cli("plan", str(EXAMPLES / "paper-union.yaml"), "--catalog", str(easy), "-o", str(plan)).code == 0
    r = run_cli("verify", str(plan), "--catalog", str(easy), "--json", "--repetitions", "2", "--no-baseline")
    assert r.code == 0, r.stderr
    assert "baseline_straight" not in json.loads(r.stdout)
    assert "frames:" not in r.stderr  # a plan file is verified as it is, not planned again
    bad = run_cli("verify", str(plan), "--repetitions", "1")
    assert bad.code == 2 and "--repetitions must be at least 2" in bad.stderr


def test_catalog_to_dict_round_trips_the_seed() -> None:
    from planner.catalog_file import parse_catalog

    fittings, sensors = parse_catalog(seed_catalog_data())
    again = parse_catalog(catalog_to_dict(fittings, sensors))
    assert [f.name for f in again[0]] == [f.name for f in fittings]

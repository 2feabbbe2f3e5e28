"""Smoke tests through the real ``sniffpath`` console script: exit codes, stdout, stderr."""

from __future__ import annotations

import json
from pathlib import Path

from tests.conftest import EXAMPLES, run_cli


def test_help_on_every_command() -> None:
    top = run_cli("--help")
    assert top.code == 0 and "validate" in top.stdout and "example" in top.stdout
    for cmd in ("run", "example", "schema", "validate"):
        r = run_cli(cmd, "--help")
        assert r.code == 0, (cmd, r.stderr)
        assert "usage: sniffpath" in r.stdout


def test_validate_an_example_prints_its_summary() -> None:
    r = run_cli("validate", str(EXAMPLES / "paper-bend.yaml"))
    assert r.code == 0, r.stderr
    assert "valid sniffpath.layout/1" in r.stdout
    assert "3 pipes" in r.stdout and "2 fittings" in r.stdout
    j = run_cli("validate", "--json", str(EXAMPLES / "paper-bend.yaml"))
    info = json.loads(j.stdout)
    assert info["valid"] is True and info["fittings"] == 2 and info["fitting_types"] == {"HyLok CUA-4-STEL": 2}


def test_validate_bad_layout_exits_2_with_the_field_path(tmp_path: Path) -> None:
    data = json.loads((EXAMPLES / "paper-bend.json").read_text())
    data["components"][3]["pose"]["axis"] = [0, 0, 0]
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    r = run_cli("validate", str(p))
    assert r.code == 2
    assert r.stdout == ""
    assert r.stderr.strip() == f"error: {p}: components[3].pose.axis: axis must not be the zero vector"
    assert "Traceback" not in r.stderr


def test_validate_unknown_fitting_type(tmp_path: Path) -> None:
    data = json.loads((EXAMPLES / "paper-bend.json").read_text())
    data["components"][1]["fitting_type"] = "NoSuchFitting"
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))
    r = run_cli("validate", str(p))
    assert r.code == 2
    assert "components[1].fitting_type: unknown fitting type 'NoSuchFitting'; known: HyLok CUA-4-STEL" in r.stderr


def test_validate_missing_file_and_bad_arguments(tmp_path: Path) -> None:
    r = run_cli("validate", str(tmp_path / "none.yaml"))
    assert r.code == 2 and "none.yaml: no such file" in r.stderr
    r = run_cli("validate")
    assert r.code == 2 and "the following arguments are required: layout" in r.stderr
    r = run_cli("frobnicate")
    assert r.code == 2 and "invalid choice: 'frobnicate'" in r.stderr


def test_example_writes_json_and_yaml(tmp_path: Path) -> None:
    out = tmp_path / "plant.yaml"
    r = run_cli("example", "electrolyzer", "--fittings", "40", "--seed", "3", "-o", str(out))
    assert r.code == 0, r.stderr
    assert "40 fittings, seed 3" in r.stderr
    v = run_cli("validate", "--json", str(out))
    assert v.code == 0 and json.loads(v.stdout)["fittings"] == 40
    s = run_cli("example", "paper-union")
    assert json.loads(s.stdout)["format"] == "sniffpath.layout/1"
    bad = run_cli("example", "electrolyzer", "--fittings", "0")
    assert bad.code == 2 and "--fittings must be at least 1, got 0" in bad.stderr
    nofolder = run_cli("example", "paper-union", "-o", str(tmp_path / "no" / "x.json"))
    assert nofolder.code == 2 and "does not exist" in nofolder.stderr


def test_schema_layout_is_a_json_schema_that_describes_the_format() -> None:
    r = run_cli("schema", "layout")
    assert r.code == 0
    schema = json.loads(r.stdout)
    assert schema["title"] == "SniffPath layout"
    assert set(schema["required"]) >= {"format", "name", "components"}
    assert "units" in schema["properties"]
    import jsonschema  # installed with the test tools

    jsonschema.validate(json.loads((EXAMPLES / "paper-bend.json").read_text()), schema)


def test_run_validates_the_demo_layout(tmp_path: Path) -> None:
    r = run_cli("run", "--no-serve", "--data-dir", str(tmp_path / "d"))
    assert r.code == 0, r.stderr
    assert "pipe-bend demonstrator" in r.stdout
    assert (tmp_path / "d" / "demo-layout.json").exists()

"""CSV export: read back with the csv module and compared with the plan."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.exports import export_plan
from planner.exports.csv import csv_columns
from tests.test_export_plans import T_world_probe_of, assert_one_hemisphere, assert_poses_close, fixture_plan, rotated_union_plan


def _read(data: bytes) -> list[dict[str, str]]:
    text = data.decode("utf-8")
    assert "\r\n" in text  # RFC 4180 line ends
    return list(csv.DictReader(io.StringIO(text, newline="")))


@pytest.mark.parametrize("units,scale", [("m", 1.0), ("mm", 1000.0)])
def test_csv_reads_back_as_the_plan(units: str, scale: float) -> None:
    plan = fixture_plan()
    result = export_plan(plan, "csv", units=units)
    assert result.media_type.startswith("text/csv") and result.filename_suffix == ".csv"
    rows = _read(result.data)
    assert list(rows[0]) == csv_columns(units)
    assert list(rows[0])[5:9] == ["qx", "qy", "qz", "qw"]
    assert len(rows) == plan.n_poses
    pos = np.array([[float(r[f"{c}_{units}"]) for c in "xyz"] for r in rows]) / scale
    q_xyzw = np.array([[float(r[c]) for c in ("qx", "qy", "qz", "qw")] for r in rows])
    assert_poses_close(T_world_probe_of(plan), pos, Rotation.from_quat(q_xyzw).as_matrix())
    assert_one_hemisphere(q_xyzw)
    np.testing.assert_allclose([float(r[f"speed_{units}_s"]) for r in rows], plan.v_m_s * scale, rtol=0, atol=1e-9)
    np.testing.assert_allclose([float(r["time_s"]) for r in rows], plan.t_s, atol=1e-6)
    assert [int(r["segment"]) for r in rows] == plan.segment_of_pose.tolist()
    assert [int(r["index"]) for r in rows] == list(range(plan.n_poses))
    kinds = [plan.segments[s].kind for s in plan.segment_of_pose]
    assert [r["kind"] for r in rows] == kinds
    assert [r["component_id"] or None for r in rows] == plan.component_of_pose
    assert [r["feature_id"] or None for r in rows] == plan.feature_of_pose
    dwell = next(r for r in rows if r["kind"] == "dwell")
    assert float(dwell[f"speed_{units}_s"]) == 0.0


def test_csv_in_a_component_frame() -> None:
    plan = rotated_union_plan()
    rows = _read(export_plan(plan, "csv", frame="union", units="mm").data)
    from planner.exports.frames import poses_in_frame

    expected = poses_in_frame(plan, "union")
    pos = np.array([[float(r[f"{c}_mm"]) for c in "xyz"] for r in rows]) / 1000.0
    np.testing.assert_allclose(pos, expected.positions_m, atol=1e-9)
    # Not just the world poses relabelled.
    assert np.abs(pos - plan.positions_world_m).max() > 0.01

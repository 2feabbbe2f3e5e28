"""Rule table as data and the position-coupled orientation check."""

from __future__ import annotations

import numpy as np
import pytest

from rules.orientation import check_orientation
from rules.table import TOPOLOGIES, TOPOLOGY_RULES, table_speed_m_s


def test_every_topology_has_a_rule() -> None:
    assert set(TOPOLOGY_RULES) == set(TOPOLOGIES)
    for name, rule in TOPOLOGY_RULES.items():
        assert rule.topology == name
        assert rule.rationale
        assert 0 < rule.v_max_m_s <= 0.030


def test_table_speeds_follow_table_rules_summary() -> None:
    assert table_speed_m_s("horizontal_pipe", "straight", "vertical") == pytest.approx(0.020)
    assert table_speed_m_s("horizontal_pipe", "straight", "horizontal") == pytest.approx(0.010)
    assert table_speed_m_s("vertical_pipe", "plunging", "axial") == pytest.approx(0.030)
    assert table_speed_m_s("vertical_pipe", "straight", "axial") is None
    assert table_speed_m_s("horizontal_fitting", "plunging", "lateral") == pytest.approx(0.030)
    assert table_speed_m_s("vertical_fitting", "loop", "lateral") == pytest.approx(0.030)
    assert table_speed_m_s("vertical_fitting", "straight", "axial") is None
    assert TOPOLOGY_RULES["transition"].preferred_path == "plunging"
    with pytest.raises(ValueError, match="unknown topology"):
        table_speed_m_s("bend", "straight", "vertical")


AX0 = np.zeros(3)
AXX = np.array([1.0, 0.0, 0.0])


def test_surface_normal_probe_above_pipe_passes() -> None:
    r = check_orientation(np.array([0, 0, 0.01]), np.array([0, 0, -1.0]), AX0, AXX, 0.003175, 15.0)
    assert r.ok, r.reason
    assert r.angle_deg == pytest.approx(0.0)
    assert r.past_axis_m == pytest.approx(-0.01)


def test_tilted_probe_fails_with_the_angle() -> None:
    d = np.array([np.sin(np.radians(40)), 0.0, -np.cos(np.radians(40))])
    d = np.array([0.0, d[0], d[2]])
    r = check_orientation(np.array([0, 0, 0.01]), d, AX0, AXX, 0.003175, 15.0)
    assert not r.ok
    assert r.angle_deg == pytest.approx(40.0)
    assert "off the surface normal" in r.reason


def test_tip_past_axis_fails_with_the_distance() -> None:
    # Probe pointing down, tip displaced sideways and below the axis line: carried past it.
    r = check_orientation(np.array([0, 0.008, -0.004]), np.array([0, 0, -1.0]), AX0, AXX, 0.003175, 90.0)
    assert not r.ok
    assert r.past_axis_m == pytest.approx(0.004)
    assert "past the component axis" in r.reason


def test_bad_direction_is_refused() -> None:
    with pytest.raises(ValueError, match="probe_axis_world"):
        check_orientation(np.zeros(3) + 0.01, np.zeros(3), AX0, AXX, 0.003)

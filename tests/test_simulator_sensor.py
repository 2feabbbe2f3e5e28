"""Sensor profiles and exact delay + first-order dynamics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from simulator.dynamics import SensorState, register
from simulator.sensor import ASM_310, XXS_H2, sensor_profile


def test_paper_profiles() -> None:
    assert (XXS_H2.t90_s, XXS_H2.delay_s, XXS_H2.aspirated_flow_sccm, XXS_H2.threshold_ppm) == (7.9, 9.4, 500.0, 100.0)
    assert (ASM_310.delay_s, ASM_310.aspirated_flow_sccm, ASM_310.threshold_ppm) == (1.1, 60.0, 50.0)
    assert XXS_H2.tau_s == pytest.approx(7.9 / math.log(10))


def test_step_response_reaches_90_percent_at_delay_plus_t90() -> None:
    dt = 0.01
    y = register(np.ones(3000), dt, XXS_H2)
    k = round((XXS_H2.delay_s + XXS_H2.t90_s) / dt)
    assert y[k] == pytest.approx(0.9, abs=0.003)
    assert y[round(XXS_H2.delay_s / dt) - 1] == 0.0


def test_delay_shifts_but_does_not_lower_the_peak() -> None:
    u = np.exp(-0.5 * ((np.arange(4000) * 0.01 - 5.0) / 1.0) ** 2)
    no_delay = sensor_profile("x", 7.9, 0.0, 500.0, 100.0)
    y0, y1 = register(u, 0.01, no_delay), register(u, 0.01, XXS_H2)
    assert y1.max() == pytest.approx(y0.max(), rel=1e-9)
    assert (np.argmax(y1) - np.argmax(y0)) * 0.01 == pytest.approx(9.4, abs=0.011)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1000.0), min_size=5, max_size=60), st.floats(0.005, 0.5))
def test_streaming_state_equals_batch(c: list[float], dt: float) -> None:
    sensor = sensor_profile("s", 2.0, 3 * dt, 60.0, 50.0)
    state = SensorState(sensor)
    stream = np.array([state.step(x, dt) for x in c])
    assert np.allclose(stream, register(np.array(c), dt, sensor), atol=1e-9)


def test_bad_profiles_are_refused() -> None:
    with pytest.raises(ValueError, match="t90_s"):
        sensor_profile("x", -1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="threshold_ppm"):
        sensor_profile("x", 1.0, 1.0, 1.0, 0.0)


def test_paper_sensors_equal_the_seed_catalogue() -> None:
    """One source of truth: the planner and server read the seed catalogue, the simulator uses PAPER_SENSORS."""
    from planner.catalog_file import seed_catalog_data
    from simulator.sensor import ASM_310_STATED, PAPER_SENSORS

    seeded = {s["name"]: s for s in seed_catalog_data()["sensor_profiles"]}
    assert set(seeded) == {s.name for s in PAPER_SENSORS}
    for s in PAPER_SENSORS:
        row = seeded[s.name]
        assert (row["t90_s"], row["delay_s"], row["aspirated_flow_sccm"], row["threshold_ppm"], row["output_unit"]) == (
            s.t90_s, s.delay_s, s.aspirated_flow_sccm, s.threshold_ppm, s.output_unit,
        ), s.name  # fmt: skip
    assert ASM_310.t90_s < ASM_310_STATED.t90_s == 1.0  # the effective value; the paper's 1 s is the stated bound

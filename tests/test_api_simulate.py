"""The simulator as a service: ``POST /api/simulate/pass`` and the ``WS /api/simulate/stream`` live reading."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from tests.conftest import EXAMPLES
from tests.db_fixtures import EDITOR

HOLE_ON_A_PIPE = {
    "kind": "explicit",
    "position_m": [0.0, 0.0, 0.003175],
    "outflow": [0.0, 0.0, 1.0],
    "axis": [1.0, 0.0, 0.0],
    "geometry": "hole",
    "rate_mln_min": 20.0,
    "body": [{"start_m": [-0.3, 0.0, 0.0], "end_m": [0.3, 0.0, 0.0], "radius_m": 0.003175}],
}


def straight_pass(v_m_s: float, z_m: float = 0.004) -> list[dict[str, Any]]:
    """A straight pass along a pipe's top over x = -0.1 .. 0.1 m at ``v_m_s``."""
    xs = np.linspace(-0.1, 0.1, 41)
    return [{"t_s": float((x + 0.1) / v_m_s), "position_m": [float(x), 0.0, z_m]} for x in xs]


def test_slow_pass_detects_a_fast_one_reads_less(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    slow = client.post(
        "/api/simulate/pass", json={"sensor": "XXS-H2", "leak": HOLE_ON_A_PIPE, "poses": straight_pass(0.005)}, headers=EDITOR
    )
    fast = client.post(
        "/api/simulate/pass", json={"sensor": "XXS-H2", "leak": HOLE_ON_A_PIPE, "poses": straight_pass(0.1)}, headers=EDITOR
    )
    assert slow.status_code == fast.status_code == 200, (slow.text, fast.text)
    s, f = slow.json(), fast.json()
    assert s["peak_ppm"] > 2 * f["peak_ppm"] > 0
    assert s["threshold_ppm"] == 100.0 and s["detected"] == (s["peak_ppm"] >= 100.0)
    # The reading peaks after the delay: the probe is past the leak by then.
    assert s["peak_t_s"] > 9.4 and s["peak_position_m"][0] > 0
    assert len(s["t_s"]) == len(s["reading_ppm"]) == len(s["c_tip_ppm"]) <= 2000


def test_a_leak_placed_on_a_stored_layout(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    layout_id = client.post(
        "/api/layouts", files={"file": ("b.yaml", (EXAMPLES / "paper-bend.yaml").read_bytes())}, headers=EDITOR
    ).json()["id"]
    leak = {"kind": "placed", "layout_id": layout_id, "component_id": "union_low", "feature_id": "nut_a_tube", "rate_mln_min": 50}
    poses = [{"t_s": 0.0, "position_m": [-0.0226, 0.0, 0.110]}, {"t_s": 20.0, "position_m": [-0.0226, 0.0, 0.110]}]
    r = client.post("/api/simulate/pass", json={"sensor": "ASM-310", "leak": leak, "poses": poses}, headers=EDITOR)
    assert r.status_code == 200, r.text
    assert r.json()["detected"] is True
    bad = {**leak, "feature_id": "nut_z"}
    r = client.post("/api/simulate/pass", json={"sensor": "ASM-310", "leak": bad, "poses": poses}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "leak.feature_id" and "known: nut_a_tube" in r.text
    r = client.post("/api/simulate/pass", json={"sensor": "nope", "leak": leak, "poses": poses}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "sensor"
    r = client.post("/api/simulate/pass", json={"leak": {**HOLE_ON_A_PIPE, "outflow": [0, 0, 2]}, "poses": poses}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "leak.outflow"
    backwards = [{"t_s": 1.0, "position_m": [0, 0, 0.1]}, {"t_s": 0.0, "position_m": [0, 0, 0.1]}]
    r = client.post("/api/simulate/pass", json={"leak": HOLE_ON_A_PIPE, "poses": backwards}, headers=EDITOR)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "poses"


def test_stream_gives_the_delayed_lagged_reading(make_api_client: Callable[..., Any]) -> None:
    client = make_api_client()
    with client.websocket_connect("/api/simulate/stream") as ws:
        ws.send_json({"sensor": "ASM-310", "leak": HOLE_ON_A_PIPE})
        ready = ws.receive_json()
        assert ready["ready"] is True and ready["delay_s"] == pytest.approx(1.1)
        answers = []
        for k in range(100):  # hold the probe 4 mm above the hole for 5 s at 20 Hz
            ws.send_json({"t_s": k * 0.05, "position_m": [0.0, 0.0, 0.0072]})
            answers.append(ws.receive_json())
        tip = answers[0]["c_tip_ppm"]
        assert tip > 50
        assert answers[10]["reading_ppm"] == 0.0  # 0.5 s: still in the sampling line
        assert answers[-1]["reading_ppm"] == pytest.approx(tip, rel=0.05) and answers[-1]["detected"] is True
        ws.send_json({"t_s": 4.0, "position_m": [0, 0, 0]})
        assert ws.receive_json()["detail"][0]["path"] == "t_s"  # time went backwards; the stream stays open
        ws.send_json({"t_s": 6.0, "position_m": [0.0, 0.0, 0.0072], "bogus": 1})
        assert ws.receive_json()["detail"][0]["path"] == "bogus"
        ws.send_json({"reset": True})
        assert ws.receive_json() == {"reset": True}
    with client.websocket_connect("/api/simulate/stream") as ws:
        ws.send_json({"sensor": "nope"})
        assert ws.receive_json()["detail"][0]["path"] == "sensor"

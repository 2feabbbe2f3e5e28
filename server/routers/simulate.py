"""The simulator as a service: ``POST /api/simulate/pass`` and the ``WS /api/simulate/stream`` live reading.

Both work in metres and seconds in the layout's world frame, concentrations in ppm
H2, leak rates in mln/min of forming gas (5 % H2).

``WS /api/simulate/stream`` — what the viewer uses, and what an AR headset or a
robot reporting its probe pose would use. Send first
``{"sensor": "XXS-H2", "leak": {...}}`` (the leak as in the pass endpoint; none:
clean air); the answer is ``{"ready": true, "threshold_ppm", "t90_s", "delay_s"}``.
Then send ``{"t_s": 0.0, "position_m": [x, y, z], "direction": [dx, dy, dz]?}``
per pose, times not decreasing; each is answered with
``{"t_s", "c_tip_ppm", "reading_ppm", "detected", "speed_m_s"}`` (the registered,
delayed and lagged reading of a sensor that lives as long as the connection).
``{"reset": true}`` restarts the sensor. A bad message is answered with
``{"detail": [{"path", "message"}]}`` and the stream stays open; a bad first
message closes it (code 1008) after that answer.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from pydantic import ValidationError

from db.engine import Database
from planner.errors import InputError, Problem, problems_from_validation_error
from server.deps import DatabaseDep
from server.schemas.common import ERROR_RESPONSES
from server.schemas.simulate import PassIn, PassPublic, StreamPose, StreamStart
from simulator.fields import AnalyticLeakField
from simulator.passes import simulate_pass
from web.catalog import catalog_of
from web.live import LiveReading
from web.placing import leak_from, sensor_named

router = APIRouter(prefix="/simulate", tags=["simulator"], responses=ERROR_RESPONSES)


@router.post("/pass")
def simulate_one_pass(body: PassIn, db: DatabaseDep) -> PassPublic:
    """Simulate one pass: the tip concentration and the registered reading along the poses, its peak, detected or not."""
    catalog = catalog_of(db)
    sensor = sensor_named(catalog, body.sensor)
    leak = leak_from(body.leak, db, catalog)
    positions = np.array([p.position_m for p in body.poses])
    t = np.array([p.t_s for p in body.poses])
    if np.any(np.diff(t) < 0):
        raise InputError([Problem("poses", "t_s must not decrease from one pose to the next")])
    axes = None
    if any(p.direction is not None for p in body.poses):
        if not all(p.direction is not None for p in body.poses):
            raise InputError([Problem("poses", "give a direction on every pose or on none")])
        axes = np.array([p.direction for p in body.poses])
        axes /= np.maximum(np.linalg.norm(axes, axis=1), 1e-12)[:, None]
    try:
        result = simulate_pass(
            positions, t, AnalyticLeakField(leak, sensor), sensor, body.dt_s, probe_axes_world=axes, tail_s=body.tail_s
        )
    except ValueError as exc:
        raise InputError([Problem("poses", str(exc))]) from None
    n = len(result.t_s)
    stride = max(1, -(-n // body.max_samples))

    def series(a: np.ndarray) -> list[float]:
        return [round(float(x), 6) for x in a[::stride]]

    return PassPublic(
        sensor=sensor.name,
        threshold_ppm=sensor.threshold_ppm,
        peak_ppm=result.peak_ppm,
        peak_t_s=result.peak_t_s,
        detected=result.peak_ppm >= sensor.threshold_ppm,
        sm_kons=result.peak_ppm / sensor.threshold_ppm,
        peak_position_m=[float(x) for x in result.peak_position_world_m],
        source_position_m=[float(x) for x in result.source_position_world_m],
        dt_s=body.dt_s,
        stride=stride,
        t_s=series(result.t_s),
        c_tip_ppm=series(result.c_tip_ppm),
        reading_ppm=series(result.reading_ppm),
    )


def _problems(exc: Exception) -> list[dict[str, str]]:
    if isinstance(exc, InputError):
        return exc.as_dicts()
    if isinstance(exc, ValidationError):
        return [{"path": p.path, "message": p.message} for p in problems_from_validation_error(exc)]
    if isinstance(exc, json.JSONDecodeError):
        return [{"path": "", "message": f"malformed JSON at character {exc.pos}: {exc.msg}"}]
    path, sep, message = str(exc).partition(": ")
    if sep and path.isidentifier():
        return [{"path": path, "message": message}]
    return [{"path": "", "message": str(exc)}]


def _start(message: Any, db: Database) -> LiveReading:
    start = StreamStart.model_validate(message)
    catalog = catalog_of(db)
    sensor = sensor_named(catalog, start.sensor)
    leak = leak_from(start.leak, db, catalog) if start.leak is not None else None
    return LiveReading(sensor, leak)


@router.websocket("/stream")
async def stream(websocket: WebSocket) -> None:
    """Timestamped probe poses in, the registered reading out (see the module docstring)."""
    await websocket.accept()
    db: Database = websocket.app.state.database
    try:
        try:
            live = _start(json.loads(await websocket.receive_text()), db)
        except (InputError, ValidationError, json.JSONDecodeError, ValueError) as exc:
            await websocket.send_json({"detail": _problems(exc)})
            await websocket.close(code=1008)
            return
        s = live.sensor
        await websocket.send_json(
            {"ready": True, "sensor": s.name, "threshold_ppm": s.threshold_ppm, "t90_s": s.t90_s, "delay_s": s.delay_s}
        )
        while True:
            text = await websocket.receive_text()
            try:
                data = json.loads(text)
                if isinstance(data, dict) and data.get("reset") is True:
                    live.reset()
                    await websocket.send_json({"reset": True})
                    continue
                pose = StreamPose.model_validate(data)
                direction = None if pose.direction is None else np.array(pose.direction)
                sample = live.step(pose.t_s, np.array(pose.position_m), direction)
            except (InputError, ValidationError, json.JSONDecodeError, ValueError) as exc:
                await websocket.send_json({"detail": _problems(exc)})
                continue
            await websocket.send_json(sample.to_dict())
    except WebSocketDisconnect:
        return

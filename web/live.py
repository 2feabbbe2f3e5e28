"""The live simulated reading: a streaming sensor fed with the concentration at the probe tip.

:class:`LiveReading` is what the viewer and the ``/api/simulate/stream`` WebSocket
use, one per browser or connection: each :meth:`LiveReading.step` takes a
timestamped probe position (metres, world frame) and optionally the probe axis,
evaluates the leak field there and advances :class:`simulator.dynamics.SensorState`
(transport delay + first-order lag) by the time since the previous sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from simulator.dynamics import SensorState
from simulator.fields import AnalyticLeakField
from simulator.leaks import Leak
from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray

MAX_STEP_S = 5.0
"""A gap in the stream longer than this is fed in steps of at most this (the sensor keeps its meaning)."""


@dataclass(frozen=True)
class Sample:
    """One answer: tip concentration and registered reading (ppm), probe speed since the last sample (m/s)."""

    t_s: float
    c_tip_ppm: float
    reading_ppm: float
    detected: bool
    speed_m_s: float

    def to_dict(self) -> dict[str, float | bool]:
        return {
            "t_s": round(self.t_s, 6),
            "c_tip_ppm": round(self.c_tip_ppm, 4),
            "reading_ppm": round(self.reading_ppm, 4),
            "detected": self.detected,
            "speed_m_s": round(self.speed_m_s, 6),
        }


class LiveReading:
    """A sensor following a moving probe near one virtual leak (or none: clean air)."""

    def __init__(self, sensor: SensorProfile, leak: Leak | None = None) -> None:
        self.sensor = sensor
        self.state = SensorState(sensor)
        self.field = AnalyticLeakField(leak, sensor) if leak is not None else None
        self._last_t: float | None = None
        self._last_p: FloatArray | None = None
        self.peak_ppm = 0.0

    def set_leak(self, leak: Leak | None) -> None:
        """Move the virtual leak (the reading carries on from where it is)."""
        self.field = AnalyticLeakField(leak, self.sensor) if leak is not None else None

    def reset(self) -> None:
        self.state.reset()
        self._last_t = None
        self._last_p = None
        self.peak_ppm = 0.0

    def concentration(self, position_world_m: FloatArray, probe_axis_world: FloatArray | None = None) -> float:
        """Mean concentration (ppm) at the tip; 0 without a leak."""
        if self.field is None:
            return 0.0
        p = np.asarray(position_world_m, dtype=np.float64).reshape(1, 3)
        axes = None if probe_axis_world is None else np.asarray(probe_axis_world, dtype=np.float64).reshape(1, 3)
        return float(self.field.concentration_with_axes(p, axes)[0])

    def step(self, t_s: float, position_world_m: FloatArray, probe_axis_world: FloatArray | None = None) -> Sample:
        """Advance to time ``t_s`` with the probe at ``position_world_m`` ``(3,)``; the first sample only starts the clock.

        ValueError if time goes backwards.
        """
        p = np.asarray(position_world_m, dtype=np.float64)
        c = self.concentration(p, probe_axis_world)
        speed = 0.0
        if self._last_t is not None and self._last_p is not None:
            dt = t_s - self._last_t
            if dt < 0 or not math.isfinite(dt):
                raise ValueError(f"t_s: must not go backwards, got {t_s} after {self._last_t}")
            if dt > 0:
                speed = float(np.linalg.norm(p - self._last_p)) / dt
                remaining = dt
                while remaining > 1e-12:
                    h = min(remaining, MAX_STEP_S)
                    self.state.step(c, h)
                    remaining -= h
        self._last_t, self._last_p = float(t_s), p
        reading = self.state.reading_ppm
        self.peak_ppm = max(self.peak_ppm, reading)
        return Sample(float(t_s), c, reading, reading >= self.sensor.threshold_ppm, speed)

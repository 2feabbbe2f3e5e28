"""Sensor dynamics: pure transport delay D, then a first-order lag (exact discretisation).

Batch form (:func:`register`) for whole passes and a streaming form
(:class:`SensorState`) for the viewer, which feeds one sample at a time.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import ArrayLike

from simulator.sensor import SensorProfile
from sniffpath.conventions import FloatArray


def delay_samples(delay_s: float, dt_s: float) -> int:
    """The transport delay rounded to whole steps (error <= dt/2 in time, none in peak height)."""
    return max(round(float(delay_s) / float(dt_s)), 0)


def lag_coefficient(t90_s: float, dt_s: float) -> float:
    """``a = exp(-dt / tau)`` with ``tau = T90 / ln 10``; 0 for an instantaneous sensor."""
    tau = t90_s / math.log(10.0)
    return math.exp(-dt_s / tau) if tau > 0 else 0.0


def register(c_tip_ppm: ArrayLike, dt_s: float, sensor: SensorProfile) -> FloatArray:
    """Registered reading ``(..., N)`` ppm for tip concentrations ``(..., N)`` sampled every ``dt_s``.

    ``y[k] = a y[k-1] + (1 - a) u[k - nD]`` with ``nD = round(D / dt)``; the reading is
    0 before the first delayed sample arrives (the probe starts in clean air).
    Works along the last axis, so a batch of passes is one call.
    """
    u = np.asarray(c_tip_ppm, dtype=np.float64)
    if dt_s <= 0 or not math.isfinite(dt_s):
        raise ValueError(f"dt_s: must be > 0, got {dt_s!r}")
    n_d = delay_samples(sensor.delay_s, dt_s)
    if n_d:
        shifted = np.zeros_like(u)
        if n_d < u.shape[-1]:
            shifted[..., n_d:] = u[..., :-n_d]
        u = shifted
    a = lag_coefficient(sensor.t90_s, dt_s)
    if a == 0.0:
        return u.copy()
    from scipy.signal import lfilter  # on first use: scipy.signal costs ~0.35 s at start-up, and planning never filters

    return np.asarray(lfilter([1.0 - a], [1.0, -a], u, axis=-1), dtype=np.float64)


class SensorState:
    """Streaming sensor: feed the tip concentration one step at a time, read the display.

    ``step(c_ppm, dt_s)`` costs a few microseconds (a deque push/pop and one
    multiply-add), so the viewer can call it at 30 Hz per browser. The delay
    line holds ``(time, concentration)`` pairs; steps may vary in length.
    """

    def __init__(self, sensor: SensorProfile, reading_ppm: float = 0.0) -> None:
        self.sensor = sensor
        self.tau_s = sensor.tau_s
        self.reading_ppm = float(reading_ppm)
        self.t_s = 0.0
        self._line: deque[tuple[float, float]] = deque()
        self._delayed_ppm = 0.0  # the concentration now leaving the sampling line

    def reset(self, reading_ppm: float = 0.0) -> None:
        self.reading_ppm = float(reading_ppm)
        self.t_s = 0.0
        self._line.clear()
        self._delayed_ppm = 0.0

    def step(self, c_ppm: float, dt_s: float) -> float:
        """Advance by ``dt_s`` with ``c_ppm`` at the tip during the step; return the new reading (ppm)."""
        if not dt_s > 0:
            raise ValueError(f"dt_s: must be > 0, got {dt_s!r}")
        self.t_s += dt_s
        self._line.append((self.t_s, float(c_ppm)))
        # Whatever entered at least D ago has reached the cell.
        arrival = self.t_s - self.sensor.delay_s
        while self._line and self._line[0][0] <= arrival + 1e-12:
            self._delayed_ppm = self._line.popleft()[1]
        a = math.exp(-dt_s / self.tau_s) if self.tau_s > 0 else 0.0
        self.reading_ppm = a * self.reading_ppm + (1.0 - a) * self._delayed_ppm
        return self.reading_ppm

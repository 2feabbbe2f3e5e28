"""Pass-to-pass scatter: a seeded, time-correlated, log-normal fluctuation of the plume.

The concentration met at the tip is ``c(t) * exp(I(t) eta(t) - I(t)^2 / 2)`` (mean
preserving), with ``eta`` a stationary AR(1) Gaussian process of correlation time
``T_c`` and ``I`` the local intensity of the field (low in wall-attached gas, high
in the free, meandering plume). A slow sensor averages the fluctuation over its
time constant; a fast one registers its peaks — which is why the mass
spectrometer's scatter grows with speed while its mean does not fall.
"""

from __future__ import annotations

import math

import numpy as np

from sniffpath.conventions import FloatArray


def ar1_noise(rng: np.random.Generator, shape: tuple[int, ...], dt_s: float, correlation_time_s: float) -> FloatArray:
    """Stationary unit-variance AR(1) samples of ``shape`` (..., N) along the last axis."""
    w = rng.standard_normal(shape)
    if correlation_time_s <= 0:
        return w
    phi = math.exp(-dt_s / correlation_time_s)
    eta0 = rng.standard_normal((*shape[:-1], 1))
    from scipy.signal import lfilter  # on first use: scipy.signal costs ~0.35 s at start-up, and planning never filters

    y, _ = lfilter([math.sqrt(1 - phi * phi)], [1.0, -phi], w, axis=-1, zi=phi * eta0)
    return np.asarray(y, dtype=np.float64)


def fluctuate(
    c_ppm: FloatArray, intensity: FloatArray, repetitions: int, rng: np.random.Generator, dt_s: float, correlation_time_s: float
) -> FloatArray:
    """``repetitions`` fluctuating realisations ``(..., R, N)`` of a mean tip concentration ``(..., N)``."""
    c = np.asarray(c_ppm, dtype=np.float64)
    inten = np.asarray(intensity, dtype=np.float64)
    eta = ar1_noise(rng, (*c.shape[:-1], repetitions, c.shape[-1]), dt_s, correlation_time_s)
    i = inten[..., None, :]
    return np.asarray(c[..., None, :] * np.exp(i * eta - 0.5 * i * i), dtype=np.float64)

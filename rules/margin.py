"""Conservative safety margin SM_kons (paper Eq. res:sm)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

DEFAULT_K = 1.0
"""The paper's k = 1, justified by its five repetitions."""


def sm_kons(peaks_ppm: ArrayLike, lod_ppm: float, k: float = DEFAULT_K, ddof: int = 1) -> float:
    """``(mean(peaks) - k * sigma(peaks)) / LOD``; 1 just meets the threshold, < 1 is a failed detection.

    ``peaks_ppm`` ``(R,)`` registered peaks of R repetitions; ``sigma`` is the sample
    standard deviation (``ddof=1``; a single repetition has sigma 0).
    """
    p = np.asarray(peaks_ppm, dtype=np.float64).ravel()
    if p.size == 0:
        raise ValueError("peaks_ppm: needs at least one peak")
    if not math.isfinite(lod_ppm) or lod_ppm <= 0:
        raise ValueError(f"lod_ppm: must be > 0, got {lod_ppm!r}")
    sigma = float(np.std(p, ddof=ddof)) if p.size > ddof else 0.0
    return (float(np.mean(p)) - k * sigma) / float(lod_ppm)


def sm_kons_from_stats(mean_ppm: float, sigma_ppm: float, lod_ppm: float, k: float = DEFAULT_K) -> float:
    """SM_kons from a reported mean and scatter (as the paper's table gives them)."""
    if not math.isfinite(lod_ppm) or lod_ppm <= 0:
        raise ValueError(f"lod_ppm: must be > 0, got {lod_ppm!r}")
    return (float(mean_ppm) - k * float(sigma_ppm)) / float(lod_ppm)

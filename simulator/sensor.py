"""Sensor profiles: what a sniffer instrument is, as data (paper Table sensor_specs).

The registered signal is a pure transport delay ``delay_s`` followed by a
first-order lag with ``tau = T90 / ln 10`` (paper Eq. rules:ode writes 2.3).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace

from simulator.calibration import CALIBRATION_FILE


@dataclass(frozen=True)
class SensorProfile:
    """One instrument.

    ``aspirated_flow_sccm`` is the probe's intake (mln/min); ``threshold_ppm`` the
    detection threshold (LOD) the study used; ``output_unit`` what the instrument
    displays natively (the simulator always works in ppm H2).
    """

    name: str
    t90_s: float
    delay_s: float
    aspirated_flow_sccm: float
    threshold_ppm: float
    output_unit: str = "ppm"

    def __post_init__(self) -> None:
        for attr in ("t90_s", "delay_s", "aspirated_flow_sccm", "threshold_ppm"):
            value = getattr(self, attr)
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{attr}: must be a finite number >= 0, got {value!r}")
        if self.threshold_ppm <= 0:
            raise ValueError(f"threshold_ppm: must be > 0, got {self.threshold_ppm!r}")
        if not self.name:
            raise ValueError("name: must not be empty")

    @property
    def tau_s(self) -> float:
        """First-order time constant: T90 = tau * ln 10."""
        return self.t90_s / math.log(10.0)


XXS_H2 = SensorProfile(
    name="XXS-H2",
    t90_s=7.9,
    delay_s=9.4,
    aspirated_flow_sccm=500.0,
    threshold_ppm=100.0,
    output_unit="ppm",
)
"""Dräger X-am 8000 with the XXS-H2 electrochemical cell (measured T90 and D)."""

ASM_310_STATED = SensorProfile(
    name="ASM-310",
    t90_s=1.0,
    delay_s=1.1,
    aspirated_flow_sccm=60.0,
    threshold_ppm=50.0,
    output_unit="mbar l/s",
)
"""Pfeiffer ASM 310 as the paper's Table sensor_specs states it: T90 < 1 s, taken at the 1 s bound."""


def _effective_t90_s(name: str, default: float) -> float:
    """An instrument's effective T90 from ``calibration.json`` (``sensors.NAME.effective_t90_s``), else ``default``."""
    p = CALIBRATION_FILE
    if not p.exists():
        return default
    entry = json.loads(p.read_text(encoding="utf-8")).get("sensors", {}).get(name, {})
    return float(entry.get("effective_t90_s", default))


ASM_310 = replace(ASM_310_STATED, t90_s=_effective_t90_s("ASM-310", ASM_310_STATED.t90_s))
"""Pfeiffer ASM 310 mass spectrometer in sniffing mode, with its *effective* T90.

The paper measures only T90 < 1 s, but states (Sec. rules:model) that the model
predicts negligible loss up to at least 200 mm/s; ``calibration.json`` records the
T90 inferred from that statement (``sensors.ASM-310``) and how. 1 s is only the
upper bound (:data:`ASM_310_STATED`).
"""

PAPER_SENSORS: tuple[SensorProfile, ...] = (XXS_H2, ASM_310)


def sensor_profile(
    name: str,
    t90_s: float,
    delay_s: float,
    aspirated_flow_sccm: float,
    threshold_ppm: float,
    output_unit: str = "ppm",
) -> SensorProfile:
    """Any other instrument, from its measured T90, delay D, aspirated flow and threshold.

    Velocity limits for it follow from the reduction model; its spatial field
    follows from the analytic model's aspiration term (an extrapolation: the study
    characterised only two aspiration rates).
    """
    return SensorProfile(name, t90_s, delay_s, aspirated_flow_sccm, threshold_ppm, output_unit)


PAPER_SENSORS_BY_NAME: dict[str, SensorProfile] = {s.name: s for s in PAPER_SENSORS}

"""The analytic field's free parameters, loaded from ``calibration.json`` (one file, fitted by ``calibrate.py``).

Each parameter carries what it was fitted to (or why it is fixed) in the JSON.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Final

CALIBRATION_FILE: Final = Path(__file__).with_name("calibration.json")


@dataclass(frozen=True)
class FieldParams:
    """Free parameters of the near-field model (SI units); see ``calibration.json`` for provenance."""

    sigma0_m: float = 0.0015
    """Puff width at the orifice."""
    spread: float = 0.15
    """Growth of the puff width per metre of plume path (d sigma / d s)."""
    rise_speed_m_s: float = 0.03
    """Buoyant transport speed of the diluted plume."""
    jet_length_coeff: float = 1.0
    """Momentum length = coeff * d * Fr (real densities)."""
    cling_strength: float = 1.0
    """Pull toward a nearby surface, across gravity (wall attachment)."""
    cling_length_m: float = 0.004
    """Distance over which the wall pull decays."""
    clearance_factor: float = 0.6
    """The plume centre keeps this many puff widths off a surface."""
    capture_velocity_m_s: float = 0.05
    """Aspiration: capture radius r = sqrt(Q / (4 pi u)) of a point sink of flow Q."""
    gap_unevenness: float = 0.7
    """Gap outflow share round the circle proportional to 1 + e cos(angle from the dominant direction)."""
    wall_layer_m: float = 0.0015
    """Width across the wall of the attached layer the source cloud collapses to."""
    wall_layer_spread: float = 0.0
    """Growth of the wall layer's width per metre of plume path (entrainment)."""
    wall_layer_length_m: float = 0.015
    """Plume path over which the source cloud collapses to the wall layer."""
    intensity_attached: float = 0.1
    """Log-amplitude of concentration fluctuation in wall-attached gas."""
    intensity_free: float = 0.4
    """Log-amplitude of fluctuation in the free, meandering plume."""
    correlation_time_s: float = 2.0
    """Correlation time of the fluctuation (AR(1))."""
    max_path_m: float = 0.16
    """Plume path followed from the orifice; beyond it the plume is below any threshold of interest."""
    coanda_froude: float = 0.0
    """Wall attachment of the jet: a share ``1 / (1 + (Fr / coanda_froude)^4)`` of each sub-source leaves along the
    surface without jet momentum (the slow, buoyancy-dominated outflow clings: the cloud-like spread of the hole at
    20 mln/min), the rest as the jet (directed at 100 mln/min). 0: no attached share."""
    sample_offset_fraction: float = 1.0
    """The probe samples this many capture radii ahead of its tip along its axis (never into the body)."""
    wrap_m: float = 0.0
    """The wrap: extra width round the pipe (arc) of the wall-attached gas at the orifice, where the slow outflow
    spreads round the component before it rises; 0: the attached gas is as wide round the pipe as along it."""
    wrap_length_m: float = 0.01
    """Plume path over which the wrap decays (the rising layer narrows to its own spread)."""
    lazy_cloud: float = 0.0
    """The lazy source cloud: across the wall, the wall-attached (momentum-free) source cloud is
    ``sqrt(sigma_t^2 + lazy_cloud Q_b / (2 pi w))`` wide (``Q_b`` the branch's forming-gas volume flux, ``w`` the
    rise speed) before it collapses to the wall layer: the outflow, diluted ``lazy_cloud``-fold by the air it
    entrains at the orifice, must leave through a cloud rising at ``w``, so the cloud thickens with the flux.
    0: its width does not depend on the rate."""
    jet_pool_froude: float = 0.0
    """A directed jet leaves at the nozzle's width: the jet branch starts at ``d/2 + (sigma_start - d/2) /
    (1 + (Fr / jet_pool_froude)^4)`` (a slow outflow stalls and pools in the source cloud; a fast one has left
    the orifice before it stalls). 0: every jet starts in the source cloud."""
    tilt_loss_75deg: float = 0.0
    """Tilt-dependent capture: the share of the reading lost when the probe axis is 75° off the inward surface
    normal (the aspirated inlet draws from the half-space it faces); with ``tilt_loss_90deg`` it sets the law
    ``1 - k max(0, cos a0 - cos a)`` (:func:`tilt_law`). 0 and 0: no orientation effect."""
    tilt_loss_90deg: float = 0.0
    """Share of the reading lost with the probe axis 90° off the inward surface normal (probe parallel to the wall)."""

    def with_values(self, **values: float) -> FieldParams:
        return replace(self, **values)


def tilt_law(loss_75deg: float, loss_90deg: float) -> tuple[float, float]:
    """``(cos a0, k)`` of the tilt capture ``1 - k max(0, cos a0 - cos a)`` through the two losses (a: tilt angle).

    Linear in ``cos a`` beyond the onset angle ``a0``: the inlet faces a growing share of the gas-poor half-space
    as its axis turns away from the surface. No effect (``k = 0``) unless the loss grows from 75° to 90°.
    """
    k = (loss_90deg - loss_75deg) / math.cos(math.radians(75.0))
    if k <= 0.0 or loss_90deg <= 0.0:
        return 1.0, 0.0
    return min(loss_90deg / k, 1.0), k


def params_from_dict(data: dict[str, Any]) -> FieldParams:
    """Build from ``{"name": {"value": ...}}`` or ``{"name": value}``; unknown names are refused."""
    known = {f.name for f in fields(FieldParams)}
    values: dict[str, float] = {}
    for name, entry in data.items():
        if name not in known:
            raise ValueError(f"calibration: unknown parameter {name!r}; known: {', '.join(sorted(known))}")
        values[name] = float(entry["value"] if isinstance(entry, dict) else entry)
    return FieldParams(**values)


def load_calibration(path: Path | str = CALIBRATION_FILE) -> FieldParams:
    """The fitted parameters; defaults if the file is missing (before the first calibration)."""
    p = Path(path)
    if not p.exists():
        return FieldParams()
    data = json.loads(p.read_text(encoding="utf-8"))
    return params_from_dict(data["parameters"])


CALIBRATION: Final = load_calibration()
"""The product's parameters (from :data:`CALIBRATION_FILE`)."""

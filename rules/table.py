"""The rule set as data (paper Table rules:summary, Secs. rules:kinematic and rules:topology).

The speeds here are the paper's, valid for the electrochemical XXS-H2 cell only.
For any other instrument the admissible speed must come from the reduction model
(:mod:`rules.velocity`) run over the field being traversed, not from this table.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final, Literal

from sniffpath.conventions import m_s_from_mm_s

Topology = Literal["horizontal_pipe", "vertical_pipe", "horizontal_fitting", "vertical_fitting", "transition"]
PathKind = Literal["straight", "plunging", "loop"]
ProbeOrientation = Literal["surface_normal_vertical", "surface_normal_to_axis", "horizontal"]

TABLE_SENSOR: Final = "XXS-H2"
"""The instrument the table's speeds belong to."""

TOPOLOGIES: Final[tuple[str, ...]] = ("horizontal_pipe", "vertical_pipe", "horizontal_fitting", "vertical_fitting", "transition")


@dataclass(frozen=True)
class TopologyRule:
    """One row of the rule table.

    ``v_max_m_s`` is the table's speed for the preferred path with the XXS-H2 cell;
    ``alternatives`` lists admissible ``(path, probe, v_max_m_s)`` besides it;
    ``complexity`` the paper's qualitative rating.
    """

    topology: str
    preferred_path: PathKind
    probe_orientation: ProbeOrientation
    v_max_m_s: float
    complexity: Literal["low", "medium"]
    alternatives: tuple[tuple[PathKind, ProbeOrientation, float], ...]
    velocity_guidance: str
    rationale: str


def _v(mm_s: float) -> float:
    return float(m_s_from_mm_s(mm_s))


TOPOLOGY_RULES: Final[dict[str, TopologyRule]] = {
    "horizontal_pipe": TopologyRule(
        topology="horizontal_pipe",
        preferred_path="straight",
        probe_orientation="surface_normal_vertical",
        v_max_m_s=_v(20.0),
        complexity="low",
        alternatives=(("straight", "horizontal", _v(10.0)),),
        velocity_guidance="<= 20 mm/s with a vertical probe; 10 mm/s with a horizontal probe",
        rationale=(
            "Buoyancy lifts the gas into a band above the pipe; the upper zenith is the only line that "
            "meets a detectable concentration for every outflow direction (paper Sec. res:static:orientation). "
            "A horizontal probe is admissible only at 10 mm/s; intermediate tilts at correspondingly reduced speed."
        ),
    ),
    "vertical_pipe": TopologyRule(
        topology="vertical_pipe",
        preferred_path="plunging",
        probe_orientation="surface_normal_to_axis",
        v_max_m_s=_v(30.0),
        complexity="medium",
        alternatives=(),
        velocity_guidance="<= 30 mm/s, weak speed dependence",
        rationale=(
            "The straight axial line fails at 30 mm/s with the leak on the far side; the lateral plunging "
            "path repeatedly enters the near-surface zone, keeps a high, speed-tolerant margin and, at 30 mm/s, "
            "finishes the pipe sooner despite being about 13 % longer."
        ),
    ),
    "horizontal_fitting": TopologyRule(
        topology="horizontal_fitting",
        preferred_path="straight",
        probe_orientation="surface_normal_vertical",
        v_max_m_s=_v(20.0),
        complexity="low",
        alternatives=(("loop", "surface_normal_to_axis", _v(30.0)), ("straight", "horizontal", _v(10.0))),
        velocity_guidance="<= 20 mm/s with a vertical probe; 10 mm/s with a horizontal probe",
        rationale=(
            "A layer of high readings forms above a horizontal fitting along nearly its whole length, so a "
            "straight pass above the union nut suffices; the plunging loop (about 90 mm per sealing point "
            "against 20 mm, roughly fivefold time) raises the margin and is reserved for what the straight "
            "pass cannot cover."
        ),
    ),
    "vertical_fitting": TopologyRule(
        topology="vertical_fitting",
        preferred_path="loop",
        probe_orientation="surface_normal_to_axis",
        v_max_m_s=_v(30.0),
        complexity="medium",
        alternatives=(),
        velocity_guidance="<= 30 mm/s, the loop covers uneven outflow",
        rationale=(
            "The outflow of a vertical fitting is distributed unevenly around the nut, so a straight line "
            "risks lying on a non-detecting side; only a loop that intersects every radial escape vector "
            "guarantees detection for an unknown direction."
        ),
    ),
    "transition": TopologyRule(
        topology="transition",
        preferred_path="plunging",
        probe_orientation="surface_normal_to_axis",
        v_max_m_s=_v(10.0),
        complexity="medium",
        alternatives=(),
        velocity_guidance="<= 10 mm/s (the slowest validated speed); plunging path",
        rationale=(
            "The paper flags bends and inclined segments as neither horizontal nor vertical and gives no rule. "
            "We take the conservative choice: the plunging path, which was robust on the vertical pipe and does "
            "not rely on buoyancy carrying the gas to one known line (on an inclined or bent segment the rise "
            "may leave the zenith and cling to the surface), at the slowest speed validated for any straight "
            "path (10 mm/s). A planner may raise the speed only by simulating the segment's field (F_v)."
        ),
    ),
}


def table_speed_m_s(topology: str, path: str, probe: str) -> float | None:
    """The table's XXS-H2 speed limit for ``(topology, path, probe)``, or None if the table does not admit it.

    ``probe`` may be a :data:`ProbeOrientation` or one of the paper's short labels
    (``vertical``, ``axial``, ``lateral``, ``horizontal``). ``plunging`` and ``loop`` are synonyms on fittings.
    """
    rule = TOPOLOGY_RULES.get(topology)
    if rule is None:
        known = ", ".join(TOPOLOGIES)
        raise ValueError(f"unknown topology {topology!r}; known: {known}")
    probe_n = normalise_probe(probe)
    for p, o, v in ((rule.preferred_path, rule.probe_orientation, rule.v_max_m_s), *rule.alternatives):
        if _same_path(p, path) and o == probe_n:
            return v
    return None


def normalise_probe(probe: str) -> str:
    """Map the paper's short probe labels to :data:`ProbeOrientation` values."""
    aliases = {
        "vertical": "surface_normal_vertical",
        "vert": "surface_normal_vertical",
        "axial": "surface_normal_to_axis",
        "lateral": "surface_normal_to_axis",
        "surface_normal": "surface_normal_to_axis",
        "horizontal": "horizontal",
        "horiz": "horizontal",
    }
    return aliases.get(probe, probe)


def _same_path(a: str, b: str) -> bool:
    loops = {"plunging", "loop"}
    return a == b or (a in loops and b in loops)

"""The pursuit domain: state snapshot, formations, tactics, evaders and the pursuit GUT.

What users call is exported here; the building blocks behind it (the vectorised CB kernel,
the evader's direction rules, slot assignment, ...) stay in their modules.

- :class:`PursuitState`: validated snapshot (poses, evader velocity estimate, speeds, box).
- Decision: :func:`decide_pursuit`, :func:`build_pursuit_gut` on the payoff model
  :class:`PursuitUtilityModel` / :class:`PursuitUtilityCoefficients` (:mod:`.payoffs`).
- Formations (:mod:`.formations`): :func:`plan_formation` -> :class:`FormationSlots` (slots
  per pursuer, with hysteresis), the geometries :func:`circle` and :func:`semicircle`,
  :class:`FormationSettings`.
- Tactics (:mod:`.tactics`): :func:`tactic_command`, :func:`pure_pursuit`,
  :func:`constant_bearing` -> :class:`TacticCommand` (reference points, headings, predicted
  capture times, a :class:`TacticStatus` per pursuer).
- Evaders (:mod:`.evaders`): :class:`SwitchingEvader` (default), :class:`ReactiveEvader`,
  :class:`RandomWaypointEvader`, all following :class:`EvaderPolicy`, with their settings.
- Voronoi partitions (:mod:`.voronoi`): :func:`voronoi_references` (the cooperative baseline
  of Zhou et al. 2016), :func:`evader_cell` -> :class:`EvaderCell`.
- Strategy labels of the two levels: :data:`FORMATIONS` x :data:`APPROACHES`,
  :data:`TACTICS` x :data:`PERTURBATIONS`.

Units: metres, seconds, radians throughout.
"""

from __future__ import annotations

from gutopt.pursuit.evaders import (
    APPROACHES,
    PERTURBATIONS,
    EscapeSettings,
    EvaderMode,
    EvaderPolicy,
    EvaderSettings,
    InfiltrateSettings,
    PerturbationSettings,
    RandomWaypointEvader,
    RandomWaypointSettings,
    ReactiveEvader,
    SwitchingEvader,
)
from gutopt.pursuit.formations import (
    FORMATIONS,
    FormationSettings,
    FormationSlots,
    circle,
    plan_formation,
    semicircle,
)
from gutopt.pursuit.gut import build_pursuit_gut, decide_pursuit
from gutopt.pursuit.payoffs import PursuitUtilityCoefficients, PursuitUtilityModel
from gutopt.pursuit.state import PursuitState
from gutopt.pursuit.tactics import (
    TACTICS,
    TacticCommand,
    TacticStatus,
    constant_bearing,
    pure_pursuit,
    tactic_command,
)
from gutopt.pursuit.voronoi import EvaderCell, evader_cell, voronoi_references

__all__ = [
    "APPROACHES",
    "FORMATIONS",
    "PERTURBATIONS",
    "TACTICS",
    "EscapeSettings",
    "EvaderCell",
    "EvaderMode",
    "EvaderPolicy",
    "EvaderSettings",
    "FormationSettings",
    "FormationSlots",
    "InfiltrateSettings",
    "PerturbationSettings",
    "PursuitState",
    "PursuitUtilityCoefficients",
    "PursuitUtilityModel",
    "RandomWaypointEvader",
    "RandomWaypointSettings",
    "ReactiveEvader",
    "SwitchingEvader",
    "TacticCommand",
    "TacticStatus",
    "build_pursuit_gut",
    "circle",
    "constant_bearing",
    "decide_pursuit",
    "evader_cell",
    "plan_formation",
    "pure_pursuit",
    "semicircle",
    "tactic_command",
    "voronoi_references",
]

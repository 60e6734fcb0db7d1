"""The pursuit domain: state snapshot, formations, tactics, evaders and the pursuit GUT.

- :class:`PursuitState`: validated snapshot (poses, evader velocity estimate, speeds, box).
- Formations: :func:`circle`, :func:`semicircle`, :func:`assign_slots`,
  :func:`plan_formation` -> :class:`FormationSlots` (slots per pursuer, with hysteresis).
- Tactics: :func:`pure_pursuit`, :func:`constant_bearing` -> :class:`TacticCommand`
  (reference points, headings, predicted capture times, fallback reasons).
- Evaders: :class:`SwitchingEvader` (default), :class:`ReactiveEvader`,
  :class:`RandomWaypointEvader`, all following :class:`EvaderPolicy`.
- Voronoi partitions: :func:`evader_cell` -> :class:`EvaderCell`, :func:`voronoi_references`
  (the cooperative baseline of Zhou et al. 2016), :func:`evader_cell_area_gradient`.
- Decision: :func:`build_pursuit_gut`, :func:`decide_pursuit` on
  :class:`PursuitUtilityModel` / :class:`PursuitUtilityCoefficients`.

Units: metres, seconds, radians throughout.
"""

from __future__ import annotations

from gutopt.pursuit.evaders import (
    APPROACHES,
    AUTHORS_WAYPOINT_SETTINGS,
    DEFAULT_EVADER_SPEED,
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
    angular_gaps,
    escape_direction,
    infiltrate_direction,
    slide_off_walls,
    widest_gap_direction,
)
from gutopt.pursuit.formations import (
    DEFAULT_FORMATION_SETTINGS,
    FORMATIONS,
    FormationGeometry,
    FormationSettings,
    FormationSlots,
    SlotAssignment,
    assign_slots,
    circle,
    formation_radius,
    nearest_wall,
    plan_formation,
    plan_formations,
    radius_floor,
    semicircle,
)
from gutopt.pursuit.gut import LEVEL1_NODE, build_pursuit_gut, decide_pursuit, level2_node_name
from gutopt.pursuit.payoffs import (
    AGGREGATES,
    FormationCosts,
    PursuitUtilityCoefficients,
    PursuitUtilityModel,
    TacticCosts,
)
from gutopt.pursuit.state import BOX_TOLERANCE, PursuitState
from gutopt.pursuit.tactics import (
    STATIC_SPEED,
    TACTICS,
    InterceptSolution,
    TacticCommand,
    TacticStatus,
    constant_bearing,
    constant_bearing_solution,
    is_fallback,
    pure_pursuit,
    pure_pursuit_capture_time,
    tactic_command,
)
from gutopt.pursuit.voronoi import (
    EvaderCell,
    evader_cell,
    evader_cell_area_gradient,
    voronoi_references,
)

__all__ = [
    "AGGREGATES",
    "APPROACHES",
    "AUTHORS_WAYPOINT_SETTINGS",
    "BOX_TOLERANCE",
    "DEFAULT_EVADER_SPEED",
    "DEFAULT_FORMATION_SETTINGS",
    "FORMATIONS",
    "LEVEL1_NODE",
    "PERTURBATIONS",
    "STATIC_SPEED",
    "TACTICS",
    "EscapeSettings",
    "EvaderCell",
    "EvaderMode",
    "EvaderPolicy",
    "EvaderSettings",
    "FormationCosts",
    "FormationGeometry",
    "FormationSettings",
    "FormationSlots",
    "InfiltrateSettings",
    "InterceptSolution",
    "PerturbationSettings",
    "PursuitState",
    "PursuitUtilityCoefficients",
    "PursuitUtilityModel",
    "RandomWaypointEvader",
    "RandomWaypointSettings",
    "ReactiveEvader",
    "SlotAssignment",
    "SwitchingEvader",
    "TacticCommand",
    "TacticCosts",
    "TacticStatus",
    "angular_gaps",
    "assign_slots",
    "build_pursuit_gut",
    "circle",
    "constant_bearing",
    "constant_bearing_solution",
    "decide_pursuit",
    "escape_direction",
    "evader_cell",
    "evader_cell_area_gradient",
    "formation_radius",
    "infiltrate_direction",
    "is_fallback",
    "level2_node_name",
    "nearest_wall",
    "plan_formation",
    "plan_formations",
    "pure_pursuit",
    "pure_pursuit_capture_time",
    "radius_floor",
    "semicircle",
    "slide_off_walls",
    "tactic_command",
    "voronoi_references",
    "widest_gap_direction",
]

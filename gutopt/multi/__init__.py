"""Multi-evader pursuit: P pursuers against E evaders (P + E <= 20), and a third GUT level.

``run_multi_episode(MultiConfig(...)) -> MultiResult`` runs one seeded episode through the
same chain as the single-evader loop (decision -> references -> MPC -> barrier certificate
-> arena -> metrics), with every evader its own seeded policy and every captured evader a
static obstacle. Methods (:data:`MULTI_METHODS`):

- ``gut``: the three-level GUT. Level 0, the grouping game (:mod:`gutopt.multi.grouping`):
  the team's split (balanced, proximity, threat, focus) against the evaders' joint approach
  (scatter, together), solved as an LP equilibrium; levels 1-2 per group: the paper's
  formation and tactic games (:class:`MultiGUTPursuit`, :class:`MultiDecision`);
- ``greedy-cb``, ``greedy-pp``: every pursuer chases its nearest free evader;
- ``hungarian-pp``: balanced groups by the Hungarian method;
- ``voronoi``: Pierson, Wang and Schwager (RA-L 2017).

The decision layer (everything but :class:`MultiEpisode`, imported lazily) runs on numpy
and scipy alone. Units: metres, seconds, radians.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gutopt.multi.capture import CaptureBook
from gutopt.multi.config import MAX_GROUP, MAX_ROBOTS, MULTI_METHODS, MultiConfig
from gutopt.multi.controllers import (
    GreedyPursuit,
    HungarianPursuit,
    MultiCommand,
    MultiController,
    MultiGUTPursuit,
    MultiVoronoiPursuit,
)
from gutopt.multi.decision import GroupDecision, GroupingRecord, MultiDecision
from gutopt.multi.factory import make_multi_controller
from gutopt.multi.grouping import (
    JOINT_APPROACHES,
    SPLITS,
    GroupingModel,
    GroupingSettings,
    build_grouping_tree,
    capture_time,
    split_assignment,
)
from gutopt.multi.result import MultiResult
from gutopt.multi.scenario import initial_poses
from gutopt.multi.state import MultiState

if TYPE_CHECKING:
    from gutopt.multi.episode import MultiEpisode, run_multi_episode


def __getattr__(name: str) -> object:
    # The closed loop needs the OSQP safety filter and (by default) the CasADi MPC: imported
    # on first use, so that the decision layer runs on numpy and scipy alone (the Robotarium).
    if name in ("MultiEpisode", "run_multi_episode"):
        from gutopt.multi import episode

        return getattr(episode, name)
    raise AttributeError(f"module 'gutopt.multi' has no attribute {name!r}")


__all__ = [
    "JOINT_APPROACHES",
    "MAX_GROUP",
    "MAX_ROBOTS",
    "MULTI_METHODS",
    "SPLITS",
    "CaptureBook",
    "GreedyPursuit",
    "GroupDecision",
    "GroupingModel",
    "GroupingRecord",
    "GroupingSettings",
    "HungarianPursuit",
    "MultiCommand",
    "MultiConfig",
    "MultiController",
    "MultiDecision",
    "MultiEpisode",
    "MultiGUTPursuit",
    "MultiResult",
    "MultiState",
    "MultiVoronoiPursuit",
    "build_grouping_tree",
    "capture_time",
    "initial_poses",
    "make_multi_controller",
    "run_multi_episode",
    "split_assignment",
]

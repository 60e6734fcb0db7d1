"""The decision stage of the loop: a pursuit state in, one reference point per pursuer out.

A :class:`~gutopt.pursuit.PursuitState` becomes a :class:`PursuitCommand`:

- :class:`GUTPursuit`: the Game-theoretic Utility Tree chooses a formation and a tactic;
- :class:`CBPursuit`, :class:`PPPursuit`: the paper's baselines, every pursuer chasing the
  evader itself by constant bearing or pure pursuit;
- :class:`VoronoiPursuit`: the cooperative Voronoi-partition baseline (Zhou et al. 2016).

All of them follow :class:`PursuitController` and run on numpy and scipy alone.
"""

from __future__ import annotations

from gutopt.control.controllers.base import PursuitCommand, PursuitController
from gutopt.control.controllers.baselines import CBPursuit, PPPursuit
from gutopt.control.controllers.gut import GUTPursuit
from gutopt.control.controllers.records import DecisionFailure, DecisionFallback, DecisionRecord
from gutopt.control.controllers.voronoi import VoronoiPursuit

__all__ = [
    "CBPursuit",
    "DecisionFailure",
    "DecisionFallback",
    "DecisionRecord",
    "GUTPursuit",
    "PPPursuit",
    "PursuitCommand",
    "PursuitController",
    "VoronoiPursuit",
]

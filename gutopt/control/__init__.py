"""The two stages between a pursuit state and the robots' commands.

- :mod:`gutopt.control.controllers` (decision -> references): :class:`GUTPursuit`,
  :class:`CBPursuit`, :class:`PPPursuit`, :class:`VoronoiPursuit`, each a
  :class:`PursuitController` turning a :class:`~gutopt.pursuit.PursuitState` into one
  reference point per pursuer (:class:`PursuitCommand`);
- :mod:`gutopt.control.tracking` (references -> commands): :class:`MPCTracker` (per-robot
  CasADi MPC, the default; imported lazily) and :class:`ProportionalTracker` (the
  Robotarium's go-to-point law), each a :class:`Tracker`;
- :class:`VelocityEstimator` (:mod:`gutopt.control.estimation`): the evader-velocity
  estimate the state carries.

Every name is re-exported here, the import path to use. Everything but
:class:`MPCTracker` runs on numpy and scipy alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gutopt.control.controllers import (
    CBPursuit,
    DecisionFailure,
    DecisionFallback,
    DecisionRecord,
    GUTPursuit,
    PPPursuit,
    PursuitCommand,
    PursuitController,
    VoronoiPursuit,
)
from gutopt.control.estimation import VelocityEstimator
from gutopt.control.tracking import ProportionalTracker, Tracker

if TYPE_CHECKING:
    from gutopt.control.tracking.mpc_tracker import MPCTracker


def __getattr__(name: str) -> object:
    # MPCTracker needs CasADi: imported on first use, so that the controllers, the estimator
    # and the proportional tracker run where only numpy and scipy exist (the Robotarium).
    if name == "MPCTracker":
        from gutopt.control.tracking.mpc_tracker import MPCTracker

        return MPCTracker
    raise AttributeError(f"module 'gutopt.control' has no attribute {name!r}")


__all__ = [
    "CBPursuit",
    "DecisionFailure",
    "DecisionFallback",
    "DecisionRecord",
    "GUTPursuit",
    "MPCTracker",
    "PPPursuit",
    "ProportionalTracker",
    "PursuitCommand",
    "PursuitController",
    "Tracker",
    "VelocityEstimator",
    "VoronoiPursuit",
]

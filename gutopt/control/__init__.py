"""Pursuit controllers and tracking layers of the closed loop.

- Controllers turn a :class:`~gutopt.pursuit.PursuitState` into one reference point per
  pursuer (:class:`PursuitCommand`): :class:`CBPursuit` and :class:`PPPursuit` (the
  baselines, every pursuer chasing the evader itself) and :class:`GUTPursuit` (the
  Game-theoretic Utility Tree choosing a formation and a tactic) and :class:`VoronoiPursuit`
  (the cooperative Voronoi-partition baseline).
- Trackers turn reference points into unicycle commands: :class:`MPCTracker` (per-robot
  CasADi MPC, the default; imported lazily) or :class:`ProportionalTracker` (the
  Robotarium's plain single-integrator-to-unicycle mapping, for ablations and hardware).

Everything but :class:`MPCTracker` runs on numpy and scipy alone.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gutopt.control.base import PursuitCommand, PursuitController
from gutopt.control.baselines import CBPursuit, PPPursuit
from gutopt.control.estimation import VelocityEstimator
from gutopt.control.gut_controller import DecisionFailure, DecisionRecord, GUTPursuit
from gutopt.control.tracking import ProportionalTracker, Tracker
from gutopt.control.voronoi import VoronoiPursuit

if TYPE_CHECKING:
    from gutopt.control.mpc_tracker import MPCTracker


def __getattr__(name: str) -> object:
    # MPCTracker needs CasADi: imported on first use, so that the controllers, the estimator
    # and the proportional tracker run where only numpy and scipy exist (the Robotarium).
    if name == "MPCTracker":
        from gutopt.control.mpc_tracker import MPCTracker

        return MPCTracker
    raise AttributeError(f"module 'gutopt.control' has no attribute {name!r}")


__all__ = [
    "CBPursuit",
    "DecisionFailure",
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

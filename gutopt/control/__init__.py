"""Pursuit controllers and tracking layers of the closed loop.

- Controllers turn a :class:`~gutopt.pursuit.PursuitState` into one reference point per
  pursuer (:class:`PursuitCommand`): :class:`CBPursuit` and :class:`PPPursuit` (the
  baselines, every pursuer chasing the evader itself) and :class:`GUTPursuit` (the
  Game-theoretic Utility Tree choosing a formation and a tactic).
- Trackers turn reference points into unicycle commands: :class:`MPCTracker` (per-robot
  CasADi MPC, the default) or :class:`ProportionalTracker` (the Robotarium's plain
  single-integrator-to-unicycle mapping, for ablations).
"""

from __future__ import annotations

from gutopt.control.base import PursuitCommand, PursuitController
from gutopt.control.baselines import CBPursuit, PPPursuit
from gutopt.control.estimation import VelocityEstimator
from gutopt.control.gut_controller import DecisionFailure, DecisionRecord, GUTPursuit
from gutopt.control.mpc_tracker import MPCTracker
from gutopt.control.tracking import ProportionalTracker, Tracker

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
]

"""Typed results of one pursuit episode."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from gutopt.control import DecisionFailure, DecisionRecord
from gutopt.episode.config import EpisodeConfig
from gutopt.metrics import RobotEnergy
from gutopt.pursuit import EvaderMode

__all__ = ["EpisodeResult", "StageTimings", "TeamSummary"]


@dataclass(frozen=True)
class StageTimings:
    """Wall time spent per stage of the loop over a whole episode [s]."""

    decision: float
    tracking: float
    safety: float
    arena: float
    other: float

    #: The stages, in field order: the decision (controller), the tracking layer, the
    #: safety filter, the arena step, and the rest (evader policy, metrics, capture test).
    STAGES: ClassVar[tuple[str, ...]] = ("decision", "tracking", "safety", "arena", "other")

    @property
    def total(self) -> float:
        """Sum of the stages [s]."""
        return self.decision + self.tracking + self.safety + self.arena + self.other


class TeamSummary:
    """The pursuers' averages and the loop's rate, shared by the single- and multi-evader results.

    Mixed into frozen result dataclasses that have ``steps``, ``wall_time`` [s] and
    ``pursuer_energy`` (one :class:`~gutopt.metrics.RobotEnergy` per pursuer).
    """

    steps: int
    wall_time: float
    pursuer_energy: tuple[RobotEnergy, ...]

    @property
    def mean_path_length(self) -> float:
        """Pursuers' average path length [m]: the paper's energy per round, in metres."""
        return float(np.mean([e.path_length for e in self.pursuer_energy]))

    @property
    def mean_actuation_energy(self) -> float:
        """Pursuers' average actuation energy [m^2/s]."""
        return float(np.mean([e.actuation_energy for e in self.pursuer_energy]))

    @property
    def steps_per_second(self) -> float:
        """Control steps per second of wall time."""
        return self.steps / self.wall_time if self.wall_time > 0 else math.inf


@dataclass(frozen=True)
class EpisodeResult(TeamSummary):
    """Everything measured in one episode.

    Attributes
    ----------
    config : EpisodeConfig
        The configuration that produced it.
    captured : bool
        Whether the capture rule held before the step limit.
    capture_time : float or None
        Simulated time of capture [s]; ``None`` if not captured.
    steps : int
        Control steps taken.
    pursuer_energy : tuple of RobotEnergy
        Per pursuer: path length [m] and actuation energy [m^2/s].
    evader_energy : RobotEnergy
        The evader's.
    min_pair_distance : float
        Smallest centre-to-centre distance between any two robots over the episode [m].
    collisions, boundary_violations, actuator_violations : int
        The arena's violation counts (Robotarium v2 rules), summed over steps.
    safety_fallbacks : int
        Steps in which the barrier certificate had to use its fallback.
    tracking_failures : int
        Robot-steps in which the tracker reported a failed or inexact solve.
    final_distances : tuple of float
        Pursuer-to-evader distances at the end [m].
    decisions : tuple of DecisionRecord
        The GUT's decisions over time (empty for CB and PP).
    evader_modes : tuple of (float, EvaderMode)
        The evader's strategy changes: (time in s, new mode).
    timings : StageTimings
        Wall time per stage of the loop [s].
    wall_time : float
        Wall time of the whole episode [s].
    trajectory : numpy.ndarray or None
        Poses per step, shape (steps + 1, 3, n_pursuers + 1), evader last, if recorded.
    decision_failures : tuple of DecisionFailure
        GUT decisions whose games could not be solved, each with the fallback used (the
        decision in force kept, or the CB baseline); empty for CB and PP.  Their count is
        :meth:`summary`'s ``decision_failures`` (as in the multi-evader rows).
    """

    config: EpisodeConfig
    captured: bool
    capture_time: float | None
    steps: int
    pursuer_energy: tuple[RobotEnergy, ...]
    evader_energy: RobotEnergy
    min_pair_distance: float
    collisions: int
    boundary_violations: int
    actuator_violations: int
    safety_fallbacks: int
    tracking_failures: int
    final_distances: tuple[float, ...]
    decisions: tuple[DecisionRecord, ...]
    evader_modes: tuple[tuple[float, EvaderMode], ...]
    timings: StageTimings
    wall_time: float
    trajectory: NDArray[np.float64] | None = None
    decision_failures: tuple[DecisionFailure, ...] = ()

    def decision_counts(self) -> dict[str, int]:
        """How many GUT decisions chose each ``formation/tactic`` path."""
        counts: dict[str, int] = {}
        for record in self.decisions:
            key = f"{record.formation}/{record.tactic}"
            counts[key] = counts.get(key, 0) + 1
        return counts

    def summary(self) -> dict[str, float | int | str | bool]:
        """One flat row of scalars: the configuration and every metric (for CSV files).

        ``capture_time`` is the empty string when not captured (never NaN).
        """
        row: dict[str, float | int | str | bool] = {
            k: v for k, v in self.config.as_dict().items() if isinstance(v, int | float | str)
        }
        row.update(
            captured=self.captured,
            capture_time="" if self.capture_time is None else self.capture_time,
            steps=self.steps,
            mean_path_length=self.mean_path_length,
            mean_actuation_energy=self.mean_actuation_energy,
            max_path_length=max(e.path_length for e in self.pursuer_energy),
            evader_path_length=self.evader_energy.path_length,
            min_pair_distance=self.min_pair_distance,
            collisions=self.collisions,
            boundary_violations=self.boundary_violations,
            actuator_violations=self.actuator_violations,
            safety_fallbacks=self.safety_fallbacks,
            tracking_failures=self.tracking_failures,
            decision_failures=len(self.decision_failures),
            final_max_distance=max(self.final_distances),
            n_decisions=len(self.decisions),
            decision_paths=";".join(f"{k}:{v}" for k, v in sorted(self.decision_counts().items())),
            wall_time=self.wall_time,
        )
        return row

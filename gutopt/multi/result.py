"""Typed result of one multi-evader episode."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from gutopt.control import DecisionFailure
from gutopt.episode.result import StageTimings, TeamSummary
from gutopt.metrics import RobotEnergy
from gutopt.multi.config import MultiConfig
from gutopt.multi.decision import GroupingRecord

__all__ = ["MultiResult"]


def _joined(values: tuple[float | None, ...] | list[float]) -> str:
    return ";".join("" if v is None else repr(float(v)) for v in values)


@dataclass(frozen=True)
class MultiResult(TeamSummary):
    """Everything measured in one multi-evader episode.

    Attributes
    ----------
    config : MultiConfig
        What was run.
    capture_times : tuple of (float or None)
        Per evader: simulated time of its capture [s], ``None`` if never captured.
    steps : int
        Control steps taken.
    pursuer_energy, evader_energy : tuple of RobotEnergy
        Per robot: path length [m] and actuation energy [m^2/s].
    min_pair_distance : float
        Smallest centre distance between any two robots over the episode [m].
    min_obstacle_distance : float
        Smallest centre distance between a captured evader and any other robot after its
        capture [m] (``inf`` if none was captured).
    collisions, boundary_violations, actuator_violations : int
        The arena's violation counts (Robotarium v2 rules), summed over steps.
    safety_fallbacks : int
        Steps in which the barrier used its fallback.
    tracking_failures : int
        Robot-steps with a failed or inexact tracking solve.
    regroupings : int
        Grouping decisions that changed the groups (GUT; 0 for the baselines).
    decisions : tuple of GroupingRecord
        The grouping decisions (GUT; empty for the baselines).
    decision_failures : tuple of DecisionFailure
        Decisions that failed, with their fallback.
    n_group_decisions : int
        Formation/tactic decisions of all groups (GUT).
    timings : StageTimings
        Wall time per stage of the loop [s].
    wall_time : float
        Wall time of the episode [s].
    trajectory : numpy.ndarray or None
        Poses per step, shape (steps + 1, 3, P + E), pursuers first, if recorded.
    """

    config: MultiConfig
    capture_times: tuple[float | None, ...]
    steps: int
    pursuer_energy: tuple[RobotEnergy, ...]
    evader_energy: tuple[RobotEnergy, ...]
    min_pair_distance: float
    min_obstacle_distance: float
    collisions: int
    boundary_violations: int
    actuator_violations: int
    safety_fallbacks: int
    tracking_failures: int
    regroupings: int
    decisions: tuple[GroupingRecord, ...]
    decision_failures: tuple[DecisionFailure, ...]
    n_group_decisions: int
    timings: StageTimings
    wall_time: float
    trajectory: NDArray[np.float64] | None = None

    @property
    def n_captured(self) -> int:
        """Evaders captured."""
        return sum(t is not None for t in self.capture_times)

    @property
    def captured(self) -> bool:
        """Whether every evader was captured."""
        return self.n_captured == len(self.capture_times)

    @property
    def capture_time(self) -> float | None:
        """Time until every evader was captured [s] (``None`` if one escaped)."""
        if not self.captured:
            return None
        return max(t for t in self.capture_times if t is not None)

    def split_counts(self) -> dict[str, int]:
        """How many grouping decisions chose each split."""
        counts: dict[str, int] = {}
        for record in self.decisions:
            counts[record.split] = counts.get(record.split, 0) + 1
        return counts

    def summary(self) -> dict[str, float | int | str | bool]:
        """One flat row of scalars: the configuration and every metric (CSV).

        ``capture_time`` (all captured) is the empty string when an evader escaped;
        ``capture_times`` joins the per-evader times with ``;`` (empty entries: escaped).
        """
        row: dict[str, float | int | str | bool] = {
            k: v for k, v in self.config.as_dict().items() if isinstance(v, int | float | str)
        }
        timings = self.timings
        row.update(
            captured=self.captured,
            n_captured=self.n_captured,
            capture_time="" if self.capture_time is None else self.capture_time,
            capture_times=_joined(self.capture_times),
            steps=self.steps,
            mean_path_length=self.mean_path_length,
            mean_actuation_energy=self.mean_actuation_energy,
            max_path_length=max(e.path_length for e in self.pursuer_energy),
            evader_path_lengths=_joined([e.path_length for e in self.evader_energy]),
            min_pair_distance=self.min_pair_distance,
            min_obstacle_distance=self.min_obstacle_distance,
            collisions=self.collisions,
            boundary_violations=self.boundary_violations,
            actuator_violations=self.actuator_violations,
            safety_fallbacks=self.safety_fallbacks,
            tracking_failures=self.tracking_failures,
            regroupings=self.regroupings,
            n_decisions=len(self.decisions),
            n_group_decisions=self.n_group_decisions,
            decision_failures=len(self.decision_failures),
            splits=";".join(f"{k}:{v}" for k, v in sorted(self.split_counts().items())),
            time_decision=timings.decision,
            time_tracking=timings.tracking,
            time_safety=timings.safety,
            time_arena=timings.arena,
            time_other=timings.other,
            wall_time=self.wall_time,
        )
        return row

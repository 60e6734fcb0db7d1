"""The GUT pursuit controller: formation and tactic from the Game-theoretic Utility Tree."""

from __future__ import annotations

import math
from dataclasses import dataclass

from gutopt import constants
from gutopt.control.base import TACTIC_BOX, PursuitCommand
from gutopt.geometry import Box
from gutopt.pursuit import (
    DEFAULT_FORMATION_SETTINGS,
    FormationSettings,
    FormationSlots,
    PursuitState,
    build_pursuit_gut,
    plan_formation,
    tactic_command,
)
from gutopt.tree import Decision, UtilityTree

__all__ = ["DecisionRecord", "GUTPursuit"]


@dataclass(frozen=True)
class DecisionRecord:
    """One logged GUT decision.

    Attributes
    ----------
    time : float
        Episode time of the decision (s).
    formation, tactic : str
        The team's most probable strategy path.
    probability : float
        Its probability under the levels' equilibria.
    adversary_path : tuple of str
        The evader's most probable (approach, perturbation) along that path.
    decision : Decision
        The full decision (path table, every level's equilibrium; ``explain()``).
    """

    time: float
    formation: str
    tactic: str
    probability: float
    adversary_path: tuple[str, ...]
    decision: Decision


class GUTPursuit:
    """Pursuers following the most probable strategy path of the pursuit GUT.

    The tree is evaluated every ``decision_period`` seconds (the paper's Algorithm 1
    loop); between decisions the chosen formation's slots move with the evader every
    step and the chosen tactic steers each pursuer at its own slot.

    Parameters
    ----------
    tree : UtilityTree, optional
        A tree whose ``decide(state)`` returns ``team_path == (formation, tactic)``;
        by default :func:`~gutopt.pursuit.build_pursuit_gut` with ``formation_settings``.
    decision_period : float
        Time between decisions (s), at least one control period.
    formation_settings : FormationSettings
        Geometry of the formations (radius schedule, margins, hysteresis).
    tactic_box : Box
        Intercept points outside this box (m) fall back to pure pursuit.
    name : str
        The method's name in results (``"gut"``; the ablations ``"gut-greedy"`` and
        ``"gut-maximin-pure"`` run this controller on trees with other decision rules).
    """

    name = "gut"

    def __init__(
        self,
        tree: UtilityTree | None = None,
        decision_period: float = 1.0,
        formation_settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
        tactic_box: Box = TACTIC_BOX,
        name: str = "gut",
    ) -> None:
        if not math.isfinite(decision_period) or decision_period < constants.DT:
            raise ValueError(
                f"decision_period must be at least one control period ({constants.DT} s), "
                f"got {decision_period}"
            )
        self.tree = (
            tree if tree is not None else build_pursuit_gut(formation_settings=formation_settings)
        )
        self.decision_period = float(decision_period)
        self.formation_settings = formation_settings
        self.tactic_box = tactic_box
        self.name = name
        self.reset()

    def reset(self) -> None:
        """Forget decisions and slot assignments before a new episode."""
        self.decisions: list[DecisionRecord] = []
        self._next_decision = -math.inf
        self._slots: FormationSlots | None = None

    @property
    def current(self) -> DecisionRecord | None:
        """The decision in force, or ``None`` before the first."""
        return self.decisions[-1] if self.decisions else None

    def _decide(self, state: PursuitState) -> DecisionRecord:
        decision = self.tree.decide(state)
        formation, tactic = decision.team_path
        record = DecisionRecord(
            time=state.time,
            formation=formation,
            tactic=tactic,
            probability=decision.probability,
            adversary_path=decision.adversary_path,
            decision=decision,
        )
        self.decisions.append(record)
        # Tolerance: a period that is a whole number of steps must not slip a step.
        self._next_decision = state.time + self.decision_period - 1e-9
        return record

    def command(self, state: PursuitState) -> PursuitCommand:
        """Re-decide if due, then steer each pursuer at its formation slot by the tactic.

        Parameters
        ----------
        state : PursuitState
            Current snapshot.

        Returns
        -------
        PursuitCommand
        """
        record = self.current
        if record is None or state.time >= self._next_decision:
            record = self._decide(state)
        self._slots = plan_formation(
            record.formation,
            state.pursuer_positions,
            state.evader_position,
            elapsed=state.time,
            settings=self.formation_settings,
            box=state.box,
            previous=self._slots,
        )
        cmd = tactic_command(
            record.tactic,
            state.pursuer_positions,
            self._slots.positions,
            self._slots.target_velocities(state.evader_velocity),
            state.pursuer_speed,
            box=self.tactic_box,
        )
        return PursuitCommand(cmd.reference_points, cmd, record.formation)

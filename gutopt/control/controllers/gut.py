"""The GUT pursuit controller: formation and tactic from the Game-theoretic Utility Tree."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt._validation import check_number
from gutopt.control.controllers.base import TACTIC_BOX, PursuitCommand, fast_tactic
from gutopt.control.controllers.records import DecisionFailure, DecisionRecord
from gutopt.games import SolverError
from gutopt.geometry import Box, check_box
from gutopt.pursuit import (
    FormationSettings,
    FormationSlots,
    PursuitState,
    build_pursuit_gut,
)
from gutopt.pursuit.formations import DEFAULT_FORMATION_SETTINGS, FormationPlanner
from gutopt.pursuit.tactics import tactic_points
from gutopt.tree import UtilityTree

__all__ = ["GUTPursuit", "check_decision_period"]

#: What the GUT controller does when a decision fails and no earlier decision exists.
BASELINE_TACTIC = "cb"


def check_decision_period(value: float) -> float:
    """Return ``value`` as a float if it is a decision period of at least one control step [s]."""
    return check_number(value, "decision_period", "s", minimum=constants.DT)


class GUTPursuit:
    """Pursuers following the most probable strategy path of the pursuit GUT.

    The tree is evaluated every ``decision_period`` seconds (the paper's Algorithm 1
    loop); between decisions the chosen formation's slots move with the evader every
    step and the chosen tactic steers each pursuer at its own slot.

    A decision whose games cannot be solved (``gutopt.games.SolverError``: a HiGHS error
    status, a failed certificate) never stops the pursuers: the decision in force stays in
    force, or, before the first decision, every pursuer steers at the evader by constant
    bearing (the CB baseline); the failure is logged in :attr:`failures` and the tree is
    tried again one ``decision_period`` later.

    Parameters
    ----------
    tree : UtilityTree, optional
        A tree whose ``decide(state)`` returns ``team_path == (formation, tactic)``;
        by default :func:`~gutopt.pursuit.build_pursuit_gut` with ``formation_settings``.
    decision_period : float
        Time between decisions [s], at least one control period.
    formation_settings : FormationSettings
        Geometry of the formations (radius schedule, margins, hysteresis).
    tactic_box : Box
        Intercept points outside this box [m] fall back to pure pursuit.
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
        self.decision_period = check_decision_period(decision_period)
        self.tree = (
            tree if tree is not None else build_pursuit_gut(formation_settings=formation_settings)
        )
        self.formation_settings = formation_settings
        self.tactic_box = check_box(tactic_box, "tactic_box")
        self.name = name
        self._planner: FormationPlanner | None = None
        self.reset()

    def reset(self) -> None:
        """Forget decisions, failures and slot assignments before a new episode."""
        self.decisions: list[DecisionRecord] = []
        self.failures: list[DecisionFailure] = []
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

    def _try_decide(self, state: PursuitState) -> DecisionRecord | None:
        """Decide; on a solver failure keep the decision in force (None if there is none)."""
        try:
            return self._decide(state)
        except SolverError as exc:
            current = self.current
            failure = (
                DecisionFailure.baseline(state.time, str(exc))
                if current is None
                else DecisionFailure.keeping(state.time, str(exc), current)
            )
            self.failures.append(failure)
            self._next_decision = state.time + self.decision_period - 1e-9
            return current

    def command(self, state: PursuitState) -> PursuitCommand:
        """Re-decide if due, then steer each pursuer at its formation slot by the tactic.

        Parameters
        ----------
        state : PursuitState
            Current snapshot.

        Returns
        -------
        PursuitCommand
            Before any decision could be made (the first one failed), the CB baseline's
            command (``formation`` None).
        """
        tactic, p, targets, velocities, formation = self.targets(state)
        cmd = fast_tactic(tactic, p, targets, velocities, state.pursuer_speed, self.tactic_box)
        return PursuitCommand(tactic=cmd, formation=formation)

    def reference_points(self, state: PursuitState) -> NDArray[np.float64]:
        """``command(state).references`` alone [m], shape (2, N), with the same side effects.

        For loops that use only the references (the multi-evader GUT's groups): the same
        decisions, slots and reference points as :meth:`command` to the last bit (tested),
        without the tactic's headings, capture times and statuses.
        """
        tactic, p, targets, velocities, _ = self.targets(state)
        return tactic_points(tactic, p, targets, velocities, state.pursuer_speed, self.tactic_box)

    def targets(
        self, state: PursuitState
    ) -> tuple[str, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], str | None]:
        """Re-decide if due and plan the slots: what the tactic is then applied to.

        :meth:`command` is ``fast_tactic(tactic, positions, targets, velocities,
        state.pursuer_speed, self.tactic_box)`` of this answer, so a caller may apply the
        tactic to several teams' targets at once (the multi-evader GUT's groups).

        Returns
        -------
        tactic : str
            ``"cb"`` or ``"pp"``.
        positions, targets, velocities : numpy.ndarray, shape (2, N)
            The pursuers' positions [m], their slots [m] and the slots' velocities [m/s].
        formation : str or None
            The formation in force; None: the CB baseline at the evader (no decision could
            be made yet).
        """
        record = self.current
        if state.time >= self._next_decision:  # -inf before the first decision
            record = self._try_decide(state)
        p = state.pursuer_positions
        if record is None:
            n = p.shape[1]
            targets = np.repeat(state.evader_position[:, None], n, axis=1)
            velocities = np.repeat(state.evader_velocity[:, None], n, axis=1)
            return BASELINE_TACTIC, p, targets, velocities, None
        planner = self._planner
        if (
            planner is None
            or planner.n_pursuers != p.shape[1]
            or (planner.box is not state.box and planner.box != state.box)
        ):
            planner = self._planner = FormationPlanner(
                p.shape[1], self.formation_settings, state.box
            )
        # plan_formation(record.formation, p, evader, elapsed=state.time, settings, box,
        # previous=self._slots), with the constants of the episode computed once.
        self._slots = slots = planner.plan(
            record.formation, p, state.evader_position, state.time, self._slots
        )
        velocities = slots.trusted_target_velocities(state.evader_velocity)
        return record.tactic, p, slots.positions, velocities, record.formation

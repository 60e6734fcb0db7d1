"""What the multi-evader GUT logs: grouping decisions and the three-level explanation."""

from __future__ import annotations

from dataclasses import dataclass

from gutopt.control import DecisionRecord
from gutopt.tree import Decision

__all__ = ["GroupDecision", "GroupingRecord", "MultiDecision"]


@dataclass(frozen=True)
class GroupingRecord:
    """One decision of the grouping level (level 0 of the multi-evader GUT).

    Attributes
    ----------
    time : float
        Episode time [s].
    split : str
        The split the game chose (its most probable team strategy).
    probability : float
        Its equilibrium probability.
    approach : str
        The evaders' most probable joint approach.
    assignment : tuple of int
        The evader each pursuer chases after this decision (the groups in force; equal to
        the previous groups when ``regrouped`` is false).
    regrouped : bool
        Whether the groups changed.
    reason : str
        ``"first"``, ``"capture"`` (an evader of a group was caught), ``"better"`` (the new
        split beat the groups in force by more than the hysteresis) or ``"kept"``.
    predicted_cost : float
        The game's value as a cost: expected capture distance of the chosen split [m].
    current_cost : float or None
        Expected cost of the groups in force against the evaders' equilibrium mix [m]
        (``None`` when there were none or one of their evaders was caught).
    decision : Decision
        The solved grouping game (``explain()``).
    """

    time: float
    split: str
    probability: float
    approach: str
    assignment: tuple[int, ...]
    regrouped: bool
    reason: str
    predicted_cost: float
    current_cost: float | None
    decision: Decision


@dataclass(frozen=True)
class GroupDecision:
    """One group under the grouping level: its evader, its pursuers, its latest GUT decision."""

    evader: int
    pursuers: tuple[int, ...]
    record: DecisionRecord | None


@dataclass(frozen=True)
class MultiDecision:
    """The three levels in force: the grouping decision and each group's formation and tactic."""

    grouping: GroupingRecord
    groups: tuple[GroupDecision, ...]

    def explain(self, max_paths: int = 4) -> str:
        """Human-readable explanation of all three levels.

        Level 0 is the grouping game (its table, equilibrium and the groups it gave); under
        each group, levels 1 and 2 are the paper's formation and tactic games of that group
        (:meth:`gutopt.tree.Decision.explain`).
        """
        g = self.grouping
        lines = [
            f"Multi-evader GUT at t = {g.time:.2f} s: split {g.split!r} "
            f"(P = {g.probability:.3f}, evaders most likely {g.approach!r}); groups "
            f"{'re-formed' if g.regrouped else 'kept'} ({g.reason}); predicted capture "
            f"distance {g.predicted_cost:.3f} m"
            + ("" if g.current_cost is None else f", groups in force {g.current_cost:.3f} m"),
            "Level 0 (grouping):",
            *("  " + line for line in g.decision.explain(max_paths).splitlines()),
        ]
        for group in self.groups:
            head = f"Group on evader {group.evader}: pursuers {list(group.pursuers)}"
            if group.record is None:
                lines.append(head + " (no formation decision yet)")
                continue
            r = group.record
            lines.append(
                head + f": {r.formation} -> {r.tactic} (decided at group time {r.time:.2f} s)"
            )
            lines.append("  Levels 1-2 (formation, tactic):")
            lines.extend("    " + line for line in r.decision.explain(max_paths).splitlines())
        return "\n".join(lines)

"""What a pursuit controller logs: its decisions, and the decisions that failed."""

from __future__ import annotations

import enum
from dataclasses import dataclass

from gutopt.tree import Decision

__all__ = ["DecisionFailure", "DecisionFallback", "DecisionRecord"]


@dataclass(frozen=True)
class DecisionRecord:
    """One logged GUT decision.

    Attributes
    ----------
    time : float
        Episode time of the decision [s].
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


class DecisionFallback(str, enum.Enum):
    """What :class:`GUTPursuit` did when a decision failed."""

    #: The decision in force stayed in force.
    KEPT = "kept"
    #: No decision yet: every pursuer steered at the evader by constant bearing, as the CB
    #: baseline does.
    CB_BASELINE = "cb baseline"


@dataclass(frozen=True)
class DecisionFailure:
    """A GUT decision that failed (a game solver's error), and what was done instead.

    Attributes
    ----------
    time : float
        Episode time of the failed decision [s].
    error : str
        The solver's error (``gutopt.games.SolverError`` message).
    fallback : DecisionFallback
        What the pursuers did instead.
    kept : tuple of str or None
        The ``(formation, tactic)`` kept in force (``fallback`` ``KEPT``), else ``None``.
    """

    time: float
    error: str
    fallback: DecisionFallback
    kept: tuple[str, str] | None = None

    @classmethod
    def keeping(cls, time: float, error: str, record: DecisionRecord) -> DecisionFailure:
        """Log a failure after which the decision ``record`` in force stayed in force."""
        kept = (record.formation, record.tactic)
        return cls(time=time, error=error, fallback=DecisionFallback.KEPT, kept=kept)

    @classmethod
    def baseline(cls, time: float, error: str) -> DecisionFailure:
        """Log a failure before any decision: the pursuers got the CB baseline's command."""
        return cls(time=time, error=error, fallback=DecisionFallback.CB_BASELINE)

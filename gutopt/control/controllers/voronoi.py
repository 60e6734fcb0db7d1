"""The cooperative baseline: Voronoi-partition pursuit (Zhou et al., Automatica 72, 2016).

Every control step, each pursuer whose Voronoi cell shares an edge with the evader's (cells
of all robots, bounded by the arena) steers at the midpoint of that edge, the negative
gradient of the evader's cell area; the others steer at the evader itself
(:func:`gutopt.pursuit.voronoi_references`). With one pursuer the law degenerates to pure
pursuit. The references go through the same tracking and safety layers as every other
method's.
"""

from __future__ import annotations

from gutopt.control.controllers.base import PursuitCommand
from gutopt.control.controllers.records import DecisionFailure, DecisionRecord
from gutopt.pursuit import EvaderCell, PursuitState, pure_pursuit, voronoi_references

__all__ = ["VoronoiPursuit"]


class VoronoiPursuit:
    """Pursuers shrinking the evader's Voronoi cell.

    Attributes
    ----------
    last_cell : EvaderCell or None
        The evader's cell at the last command (``None`` with one pursuer, or before the first).
    fallbacks : int
        Commands since :meth:`reset` in which the cell's clipping failed and every pursuer
        fell back to pure pursuit (:attr:`EvaderCell.fallback`).
    """

    name = "voronoi"
    decisions: tuple[DecisionRecord, ...] = ()
    failures: tuple[DecisionFailure, ...] = ()

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget the last cell and the fallback count."""
        self.last_cell: EvaderCell | None = None
        self.fallbacks = 0

    def command(self, state: PursuitState) -> PursuitCommand:
        """Steer each pursuer at its Voronoi reference (pure pursuit with one pursuer).

        Parameters
        ----------
        state : PursuitState
            Current snapshot.

        Returns
        -------
        PursuitCommand
            ``tactic`` is pure pursuit of each pursuer's reference point (the law moves at
            full speed straight at it); ``formation`` is ``None``.
        """
        p = state.pursuer_positions
        targets = state.evader_position  # one pursuer: pure pursuit of the evader
        if p.shape[1] > 1:
            targets, cell = voronoi_references(p, state.evader_position, state.box)
            self.last_cell = cell
            self.fallbacks += int(cell.fallback)
        cmd = pure_pursuit(p, targets, state.evader_velocity, state.pursuer_speed)
        return PursuitCommand(tactic=cmd)

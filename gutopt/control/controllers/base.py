"""The controller protocol and the command it hands to the tracking layer."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from gutopt.control.controllers.records import DecisionFailure, DecisionRecord
from gutopt.geometry import ARENA, Box
from gutopt.pursuit import PursuitState, TacticCommand
from gutopt.pursuit.tactics import STATIC_SPEED, constant_bearing_command, pure_pursuit_command

__all__ = ["TACTIC_BOX", "PursuitCommand", "PursuitController", "fast_tactic"]

#: Default box for CB intercept points [m]: the arena shrunk by 0.1 m; an intercept outside
#: it falls back to pure pursuit, so no pursuer is sent into a wall.
TACTIC_BOX = ARENA.shrink(0.1)


@dataclass(frozen=True)
class PursuitCommand:
    """One control step's references for the pursuers.

    Attributes
    ----------
    tactic : TacticCommand
        The tactic law's output: reference points, headings, predicted capture times and
        what the law did per pursuer.
    formation : str or None
        ``"circle"`` / ``"semicircle"`` for the GUT, ``None`` for the baselines.
    """

    tactic: TacticCommand
    formation: str | None = None

    @property
    def references(self) -> NDArray[np.float64]:
        """Point each pursuer's tracker steers at [m], shape (2, N): the tactic's."""
        return self.tactic.reference_points


class PursuitController(Protocol):
    """What the closed loop needs from a pursuit controller.

    Attributes
    ----------
    name : str
        The method's name in results.
    decisions : sequence of DecisionRecord
        The decisions taken since :meth:`reset`, oldest first (empty for a controller that
        takes none, such as the CB, PP and Voronoi baselines); the episode result keeps them.
    failures : sequence of DecisionFailure
        Decisions that failed since :meth:`reset`, each with its fallback (empty for the
        baselines).
    """

    name: str
    decisions: Sequence[DecisionRecord]
    failures: Sequence[DecisionFailure]

    def reset(self) -> None:
        """Forget all state (decisions, failures) before a new episode."""
        ...

    def command(self, state: PursuitState) -> PursuitCommand:
        """Return the pursuers' references for the current state."""
        ...


def fast_tactic(
    tactic: str,
    pursuer_positions: NDArray[np.float64],
    targets: NDArray[np.float64],
    target_velocities: NDArray[np.float64],
    pursuer_speed: float,
    box: Box,
) -> TacticCommand:
    """``tactic_command(tactic, ...)`` on a controller's validated (2, N) arrays.

    The controllers' per-step path: the same numbers as
    :func:`gutopt.pursuit.tactic_command`, without re-validating arrays taken from a
    :class:`PursuitState` or a formation plan (``targets`` and ``target_velocities`` have
    one column per pursuer). ``tactic`` is ``"cb"`` or ``"pp"``.
    """
    if tactic == "cb":
        return constant_bearing_command(
            pursuer_positions, targets, target_velocities, pursuer_speed, box, STATIC_SPEED
        )
    return pure_pursuit_command(pursuer_positions, targets, target_velocities, pursuer_speed)

"""The controller protocol and the command it hands to the tracking layer."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from gutopt.geometry import ARENA
from gutopt.pursuit import PursuitState, TacticCommand

__all__ = ["TACTIC_BOX", "PursuitCommand", "PursuitController"]

#: Default box for CB intercept points (m): the arena shrunk by 0.1 m; an intercept outside
#: it falls back to pure pursuit, so no pursuer is sent into a wall.
TACTIC_BOX = ARENA.shrink(0.1)


@dataclass(frozen=True)
class PursuitCommand:
    """One control step's references for the pursuers.

    Attributes
    ----------
    references : numpy.ndarray, shape (2, N)
        Point each pursuer's tracker steers at (m).
    tactic : TacticCommand
        The tactic law's full output (headings, predicted capture times, fallbacks).
    formation : str or None
        ``"circle"`` / ``"semicircle"`` for the GUT, ``None`` for the baselines.
    """

    references: NDArray[np.float64]
    tactic: TacticCommand
    formation: str | None


class PursuitController(Protocol):
    """What the closed loop needs from a pursuit controller."""

    name: str

    def reset(self) -> None:
        """Forget all state before a new episode."""
        ...

    def command(self, state: PursuitState) -> PursuitCommand:
        """Return the pursuers' references for the current state."""
        ...

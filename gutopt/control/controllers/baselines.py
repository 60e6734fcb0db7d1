"""The paper's baselines: every pursuer runs constant bearing (CB) or pure pursuit (PP).

Each pursuer targets the evader itself, independently (no consensus graph, no shared
state, unlike the authors' scripts). The references go through the same tracking and
safety layers as the GUT's, so a comparison isolates the decision layer.
"""

from __future__ import annotations

import numpy as np

from gutopt.control.controllers.base import TACTIC_BOX, PursuitCommand, fast_tactic
from gutopt.control.controllers.records import DecisionFailure, DecisionRecord
from gutopt.geometry import Box, check_box
from gutopt.pursuit import PursuitState

__all__ = ["CBPursuit", "PPPursuit"]


class _EvaderChase:
    """Every pursuer applies one tactic with the evader as its target; nothing is decided."""

    name = ""
    tactic = ""
    tactic_box: Box = TACTIC_BOX
    decisions: tuple[DecisionRecord, ...] = ()
    failures: tuple[DecisionFailure, ...] = ()

    def reset(self) -> None:
        """Nothing to forget: the baselines are memoryless."""

    def command(self, state: PursuitState) -> PursuitCommand:
        """Steer every pursuer at the evader by this controller's tactic.

        Parameters
        ----------
        state : PursuitState
            Current snapshot.

        Returns
        -------
        PursuitCommand
        """
        p = state.pursuer_positions
        n = p.shape[1]
        cmd = fast_tactic(  # the evader is every pursuer's target
            self.tactic,
            p,
            np.repeat(state.evader_position[:, None], n, axis=1),
            np.repeat(state.evader_velocity[:, None], n, axis=1),
            state.pursuer_speed,
            self.tactic_box,
        )
        return PursuitCommand(tactic=cmd)


class CBPursuit(_EvaderChase):
    """Constant bearing: each pursuer steers at its intercept point with the evader.

    Parameters
    ----------
    tactic_box : Box
        Intercept points outside this box [m] fall back to pure pursuit.
    """

    name = "cb"
    tactic = "cb"

    def __init__(self, tactic_box: Box = TACTIC_BOX) -> None:
        self.tactic_box = check_box(tactic_box, "tactic_box")


class PPPursuit(_EvaderChase):
    """Pure pursuit: each pursuer steers at the evader along the line of sight."""

    name = "pp"
    tactic = "pp"

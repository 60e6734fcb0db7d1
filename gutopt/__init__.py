"""gutopt: multi-robot cooperative pursuit with a Game-theoretic Utility Tree.

The decision layer (:mod:`gutopt.games`, :mod:`gutopt.tree`), the pursuit domain
(:mod:`gutopt.pursuit`), the Robotarium-faithful arena (:mod:`gutopt.arena`), the
controllers and tracking layers (:mod:`gutopt.control`) and the closed loop
(:mod:`gutopt.episode`). Tracking and safety live in the stand-alone packages
:mod:`mpc` and :mod:`safety`. Units: metres, seconds, radians.
"""

from __future__ import annotations

__version__ = "0.1.0"

from typing import TYPE_CHECKING

from gutopt.arena import Arena, ArenaReport
from gutopt.games import (
    CorrelatedEquilibrium,
    Equilibrium,
    MatrixGame,
    SolverError,
    correlated_equilibrium,
    is_nash,
    nash_equilibria,
    solve_zero_sum,
)
from gutopt.geometry import ARENA, Box
from gutopt.tree import Decision, GameNode, UtilityTree

if TYPE_CHECKING:
    from gutopt.episode import (
        EpisodeBatch,
        EpisodeConfig,
        EpisodeResult,
        PursuitEpisode,
        run_episode,
    )

# The closed loop needs CasADi and OSQP; import it on first use only, so that the decision
# layer, the pursuit domain and the arena also import where only numpy and scipy exist
# (the Robotarium's hardware allow-list).
_LAZY = {"EpisodeBatch", "EpisodeConfig", "EpisodeResult", "PursuitEpisode", "run_episode"}


def __getattr__(name: str) -> object:
    if name in _LAZY:
        from gutopt import episode

        return getattr(episode, name)
    raise AttributeError(f"module 'gutopt' has no attribute {name!r}")


__all__ = [
    "ARENA",
    "Arena",
    "ArenaReport",
    "Box",
    "CorrelatedEquilibrium",
    "Decision",
    "EpisodeBatch",
    "EpisodeConfig",
    "EpisodeResult",
    "Equilibrium",
    "GameNode",
    "MatrixGame",
    "PursuitEpisode",
    "SolverError",
    "UtilityTree",
    "__version__",
    "correlated_equilibrium",
    "is_nash",
    "nash_equilibria",
    "run_episode",
    "solve_zero_sum",
]

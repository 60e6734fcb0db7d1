"""Episodes of the pursuit game: configuration, the closed loop, and typed results.

``run_episode(EpisodeConfig(...)) -> EpisodeResult`` runs one seeded episode through the
whole chain: arena pose -> decision (GUT, CB, PP, Voronoi) -> references -> tracking (MPC) ->
barrier-certificate safety filter -> arena step -> metrics.
"""

from __future__ import annotations

from gutopt.episode.batch import EpisodeBatch
from gutopt.episode.config import CAPTURE_RULES, EVADERS, METHODS, TRACKERS, EpisodeConfig
from gutopt.episode.loop import PursuitEpisode, run_episode
from gutopt.episode.result import EpisodeResult, StageTimings

__all__ = [
    "CAPTURE_RULES",
    "EVADERS",
    "METHODS",
    "TRACKERS",
    "EpisodeBatch",
    "EpisodeConfig",
    "EpisodeResult",
    "PursuitEpisode",
    "StageTimings",
    "run_episode",
]

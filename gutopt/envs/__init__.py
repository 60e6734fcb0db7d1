"""Learning environments: PettingZoo pursuit-evasion and the Gymnasium team decision.

Needs the ``envs`` extra (``pip install 'gutopt[envs]'``: pettingzoo, gymnasium); nothing
else in gutopt imports this package.

* :mod:`gutopt.envs.pursuit_v0`: ``parallel_env(n_pursuers=3, ...)`` (a PettingZoo
  ``ParallelEnv``: pursuers, and optionally the evader, as agents on the Robotarium arena,
  velocity or MPC-waypoint actions, every command through the barrier certificate) and
  ``env(...)`` (its AEC form). Settings: :class:`PursuitEnvConfig`.
* ``gymnasium.make("gutopt/GUTTeam-v0", ...)`` (registered on import): every decision period
  the agent picks the team's strategy path of the GUT (formation x tactic); the rest runs as
  in :func:`gutopt.run_episode`. :func:`gut_policy` is the equilibrium's own choice.
* :class:`PursuitVectorEnv`: several pursuit environments stepped together as arrays: the
  arenas, the scripted evaders, the barrier filters (one joint QP) and the waypoint MPC
  batched over all of them.
"""

from __future__ import annotations

import gymnasium

from gutopt.envs import pursuit_v0
from gutopt.envs.config import ACTION_MODES, PursuitEnvConfig
from gutopt.envs.pursuit import PursuitParallelEnv
from gutopt.envs.team import TEAM_ENV_ID, GUTTeamEnv, gut_policy, team_paths
from gutopt.envs.vector import PursuitVectorEnv

__all__ = [
    "ACTION_MODES",
    "TEAM_ENV_ID",
    "GUTTeamEnv",
    "PursuitEnvConfig",
    "PursuitParallelEnv",
    "PursuitVectorEnv",
    "gut_policy",
    "pursuit_v0",
    "team_paths",
]

if TEAM_ENV_ID not in gymnasium.registry:
    gymnasium.register(id=TEAM_ENV_ID, entry_point="gutopt.envs.team:GUTTeamEnv")

"""PettingZoo's layout for the pursuit-evasion environment: ``parallel_env``, ``env``, ``raw_env``.

``parallel_env(**fields)`` is the :class:`~gutopt.envs.pursuit.PursuitParallelEnv` of
``PursuitEnvConfig(**fields)``; ``env(**fields)`` its agent-by-agent (AEC) form, made by
PettingZoo's own ``parallel_to_aec`` conversion (which adds the order-enforcing wrapper).
"""

from __future__ import annotations

from typing import Any

from pettingzoo import AECEnv
from pettingzoo.utils.conversions import parallel_to_aec

from gutopt.envs.pursuit import PursuitParallelEnv

__all__ = ["env", "parallel_env", "raw_env"]


def parallel_env(render_mode: str | None = None, **fields: Any) -> PursuitParallelEnv:
    """Return the parallel environment of :class:`~gutopt.envs.PursuitEnvConfig` ``(**fields)``."""
    return PursuitParallelEnv(render_mode=render_mode, **fields)


def raw_env(render_mode: str | None = None, **fields: Any) -> AECEnv:
    """Return the AEC form of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``)."""
    return parallel_to_aec(parallel_env(render_mode=render_mode, **fields))


#: The AEC environment (PettingZoo's name for it).
env = raw_env

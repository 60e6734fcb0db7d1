"""The observation of the team-decision environment: what the GUT's payoffs are made of.

Every entry comes from :class:`~gutopt.pursuit.PursuitUtilityModel` at the decision's
:class:`~gutopt.pursuit.PursuitState` (see :mod:`gutopt.pursuit.payoffs` for what each
distance means). Distances and costs are divided by the arena's diagonal
``L = 3.77 m``, speeds and velocities by the robots' top speed 0.2 m/s, positions by the
arena's half extents; float32. In order (``F`` formations, ``A`` approaches, ``T`` tactics,
``B`` perturbations, ``n`` pursuers, ``P`` team paths):

=================================  ==========  ==============================================
name                               count       what
=================================  ==========  ==============================================
``travel/{f}/{a}``                 F A = 4     level 1: formation travel ``d_s(a)`` / L
``capture/{f}/{t}/{b}``            F T B = 8   level 2: distance to capture ``d_t(b)`` / L
``cost1/{f}/{a}``                  4           level-1 expected energy ``alpha_a d_s(a)`` / L
``cost2/{f}/{t}/{b}``              8           level-2 expected distance ``beta_b d_t(b)`` / L
``pursuer_speed``, ``evader_speed``  2         v_p, v_e / 0.2 m/s
``evader_vx``, ``evader_vy``       2           the loop's estimate of the evader's velocity
``evader_x``, ``evader_y``         2           the evader's position
``distance/{i}``                   n           pursuer-to-evader distances / L
``time``                           1           elapsed time / the step limit's time
``path/{k}``                       P           one-hot of the team path in force (0 before
                                               the first decision)
=================================  ==========  ==============================================

The team payoffs of the GUT's games are minus the costs, so the costs and the tree's rule
determine the equilibrium's choice. Entries are clipped into the observation's bounds
(:func:`feature_bounds`: distances and costs in [0, 1000], velocities and positions in
[-2, 2], the rest in [0, 1]), which only a far-out setting reaches.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.geometry import ARENA
from gutopt.pursuit import APPROACHES, FORMATIONS, PERTURBATIONS, TACTICS
from gutopt.pursuit.payoffs import PursuitUtilityModel
from gutopt.pursuit.state import PursuitState

__all__ = ["DIAGONAL", "feature_bounds", "feature_names", "team_features"]

#: Distance scale of the features [m]: the arena's diagonal.
DIAGONAL: float = math.hypot(ARENA.width, ARENA.height)
_HALF = np.array([ARENA.width / 2.0, ARENA.height / 2.0])
_CENTRE = np.array([(ARENA.xmin + ARENA.xmax) / 2.0, (ARENA.ymin + ARENA.ymax) / 2.0])


def feature_names(n_pursuers: int, n_paths: int) -> tuple[str, ...]:
    """Names of the observation's entries, in order (module notes)."""
    level1 = [f"{f}/{a}" for f in FORMATIONS for a in APPROACHES]
    level2 = [f"{f}/{t}/{b}" for f in FORMATIONS for t in TACTICS for b in PERTURBATIONS]
    return (
        *(f"travel/{x}" for x in level1),
        *(f"capture/{x}" for x in level2),
        *(f"cost1/{x}" for x in level1),
        *(f"cost2/{x}" for x in level2),
        "pursuer_speed",
        "evader_speed",
        "evader_vx",
        "evader_vy",
        "evader_x",
        "evader_y",
        *(f"distance/{i}" for i in range(n_pursuers)),
        "time",
        *(f"path/{k}" for k in range(n_paths)),
    )


#: Upper bound of the distance and cost entries (in arena diagonals).
_FAR = 1000.0


def feature_bounds(
    n_pursuers: int, n_paths: int
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Return ``(low, high)`` of the observation (module notes)."""
    payoff = [_FAR] * 24
    high = np.array(
        [*payoff, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0, *[_FAR] * n_pursuers, 1.0, *[1.0] * n_paths],
        dtype=np.float32,
    )
    low = np.zeros_like(high)
    low[26:30] = -2.0
    return low, high


def team_features(
    model: PursuitUtilityModel,
    state: PursuitState,
    time_limit: float,
    path_in_force: int | None,
    n_paths: int,
) -> NDArray[np.float32]:
    """Return the observation at ``state`` (module notes).

    Parameters
    ----------
    model : PursuitUtilityModel
        The GUT's payoff model (its per-state cache is shared with the tree's decision).
    state : PursuitState
        The decision's snapshot.
    time_limit : float
        The episode's step limit in seconds [s].
    path_in_force : int or None
        Index of the team path in force, or None before the first decision.
    n_paths : int
        Team paths of the tree.
    """
    level1 = model.formation_costs(state)
    level2 = [model.tactic_costs(state, f) for f in FORMATIONS]
    one_hot = np.zeros(n_paths)
    if path_in_force is not None:
        one_hot[path_in_force] = 1.0
    parts = (
        level1.distances.ravel() / DIAGONAL,
        np.concatenate([c.distances.ravel() for c in level2]) / DIAGONAL,
        level1.costs.ravel() / DIAGONAL,
        np.concatenate([c.costs.ravel() for c in level2]) / DIAGONAL,
        np.array([state.pursuer_speed, state.evader_speed]) / constants.MAX_LINEAR_SPEED,
        np.asarray(state.evader_velocity) / constants.MAX_LINEAR_SPEED,
        (state.evader_position - _CENTRE) / _HALF,
        state.distances / DIAGONAL,
        np.array([min(state.time / time_limit, 1.0)]),
        one_hot,
    )
    low, high = feature_bounds(state.n_pursuers, n_paths)
    return np.clip(np.concatenate(parts), low, high).astype(np.float32)

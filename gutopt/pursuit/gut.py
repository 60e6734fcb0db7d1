"""The paper's two-level pursuit GUT on :mod:`gutopt.tree`.

Level 1 (node ``"formation"``): team ``circle`` / ``semicircle`` against evader
``infiltrate`` / ``escape``, team payoff ``-alpha_a d_s(a)`` (expected energy). Level 2 (one
node per formation, ``"tactic|circle"`` and ``"tactic|semicircle"``, hanging under the team
strategy whatever the evader does): team ``pp`` / ``cb`` against evader
``change_direction`` / ``change_speed``, team payoff ``-beta_b d_t(b)`` (expected distance).
All games are zero-sum (one LP each). The payoffs come from
:class:`~gutopt.pursuit.payoffs.PursuitUtilityModel`.

The decision's ``team_path`` is ``(formation, tactic)``, e.g. ``("circle", "cb")``. Exact
ties go to the first strategy in :data:`~gutopt.pursuit.formations.FORMATIONS` (circle) /
:data:`~gutopt.pursuit.tactics.TACTICS` (pp) order, by the tree's tie rule: when CB falls
back to PP for every pursuer its rows equal PP's and the decision reads ``pp``.
"""

from __future__ import annotations

import functools

import numpy as np

from gutopt._validation import check_instance, fail
from gutopt.pursuit.evaders import APPROACHES, PERTURBATIONS, EvaderSettings
from gutopt.pursuit.formations import FORMATIONS, FormationSettings
from gutopt.pursuit.payoffs import PursuitUtilityCoefficients, PursuitUtilityModel
from gutopt.pursuit.state import PursuitState
from gutopt.pursuit.tactics import TACTICS
from gutopt.tree import Decision, GameNode, UtilityTree

#: Name of the level-1 node.
LEVEL1_NODE = "formation"


def level2_node_name(formation: str) -> str:
    """Return the name of the level-2 node under ``formation``."""
    return f"tactic|{formation}"


def build_pursuit_gut(
    coefficients: PursuitUtilityCoefficients | None = None,
    formation_settings: FormationSettings | None = None,
    evader_model: EvaderSettings | None = None,
    rng: np.random.Generator | None = None,
    *,
    model: PursuitUtilityModel | None = None,
    rule: str = "path",
) -> UtilityTree:
    """Build the two-level pursuit GUT.

    Parameters
    ----------
    coefficients : PursuitUtilityCoefficients, optional
        Payoff coefficients.
    formation_settings : FormationSettings, optional
        Formation geometry (use the closed loop's).
    evader_model : EvaderSettings, optional
        The team's model of the evader.
    rng : numpy.random.Generator, optional
        Needed for Monte Carlo coefficients (``beta_samples > 0``).
    model : PursuitUtilityModel, optional
        A ready model; if given, the four arguments above must be left out.
    rule : str
        Decision rule of :class:`~gutopt.tree.UtilityTree` (one of :data:`~gutopt.tree.RULES`).

    Returns
    -------
    UtilityTree
        Its ``decide(state)`` takes a :class:`~gutopt.pursuit.state.PursuitState`.
    """
    if model is None:
        model = PursuitUtilityModel(coefficients, formation_settings, evader_model, rng)
    elif any(x is not None for x in (coefficients, formation_settings, evader_model, rng)):
        fail("model", "None when its parts (coefficients, settings, rng) are given", model)
    check_instance(model, "model", PursuitUtilityModel)
    children = {
        kind: GameNode(
            level2_node_name(kind),
            TACTICS,
            PERTURBATIONS,
            functools.partial(_level2, model, kind),
        )
        for kind in FORMATIONS
    }
    root = GameNode(LEVEL1_NODE, FORMATIONS, APPROACHES, model.level1_payoff, children)
    return UtilityTree(root, rule=rule)


def _level2(model: PursuitUtilityModel, formation: str, state: PursuitState) -> np.ndarray:
    return model.level2_payoff(state, formation)


@functools.lru_cache(maxsize=8)
def _default_tree(
    coefficients: PursuitUtilityCoefficients | None,
    formation_settings: FormationSettings | None,
    evader_model: EvaderSettings | None,
) -> UtilityTree:
    return build_pursuit_gut(coefficients, formation_settings, evader_model)


def decide_pursuit(
    state: PursuitState,
    coefficients: PursuitUtilityCoefficients | None = None,
    formation_settings: FormationSettings | None = None,
    evader_model: EvaderSettings | None = None,
    rng: np.random.Generator | None = None,
) -> Decision:
    """Take one pursuit GUT decision.

    Parameters
    ----------
    state : PursuitState
        The snapshot to decide on.
    coefficients, formation_settings, evader_model, rng :
        As for :func:`build_pursuit_gut`. Without ``rng`` the tree is built once per distinct
        configuration and reused; with ``rng`` (Monte Carlo) a tree is built for the call.

    Returns
    -------
    Decision
        ``team_path == (formation, tactic)``; ``explain()`` gives the tables and equilibria.
    """
    check_instance(state, "state", PursuitState)
    if rng is None:
        tree = _default_tree(coefficients, formation_settings, evader_model)
    else:
        tree = build_pursuit_gut(coefficients, formation_settings, evader_model, rng)
    return tree.decide(state)

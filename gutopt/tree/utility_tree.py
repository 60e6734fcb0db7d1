"""The Game-theoretic Utility Tree (GUT): level-wise equilibria and conditional probabilities."""

from __future__ import annotations

import time
from typing import Any

from gutopt._validation import check_choice, check_instance, check_number
from gutopt.games import Equilibrium, MatrixGame
from gutopt.games.lp import resolve_backend
from gutopt.games.matrix_game import SELECTIONS
from gutopt.tree.decision import Decision, LevelEquilibrium, Outcome, PathProbability
from gutopt.tree.node import GameNode
from gutopt.tree.rules import first_max, level_by_level

#: Decision rules of :class:`UtilityTree`.
RULES = ("path", "greedy", "uniform", "maximin")


class UtilityTree:
    """A GUT of any depth and branching, rooted at ``root``.

    Each node is a matrix game between the team (rows) and its adversary (columns), solved
    for an equilibrium (zero-sum: the LP of :func:`~gutopt.games.solve_zero_sum`; general-sum:
    :meth:`~gutopt.games.MatrixGame.solve` with ``selection``). The conditional-probability
    module gives every root-to-leaf path ``P(path) = prod_k p_team_k(s_k) * p_adv_k(a_k)``,
    the level-``k`` strategies being those of the node hanging under the level-``k-1``
    outcome, so the path probabilities sum to 1.

    Parameters
    ----------
    root : GameNode
        The level-0 game.
    rule : str
        ``"path"`` (default): choose the team path with the highest marginal probability
        (summed over the adversary's choices). ``"greedy"``: the paper's Algorithm 1, level by
        level the team's most probable strategy, descending under the adversary's most
        probable response where children depend on it. ``"uniform"`` and ``"maximin"``: the
        ablations without an equilibrium (:mod:`gutopt.tree.rules`): level by level the team
        strategy with the best payoff averaged over a uniform adversary, or with the best
        pure worst case. Every rule still solves and reports every node's equilibrium.
    tie_tol : float
        Probabilities within ``tie_tol`` count as tied (absorbs LP round-off). Ties go to the
        first candidate in depth-first label order: earlier team strategy first, then earlier
        adversary strategy, at the shallowest level where the candidates differ. Within a
        node, exactly equal payoff rows (columns) never split their probability: the first
        label gets all of it (see :func:`~gutopt.games.solve_zero_sum`), so an indifferent
        team also picks its first label.
    selection : str
        Equilibrium selection for general-sum nodes (see :meth:`MatrixGame.solve`).
    backend : str
        LP backend: ``"auto"``, ``"highspy"`` or ``"scipy"``.

    Raises
    ------
    ValueError
        If ``root`` is not a ``GameNode`` or an option is invalid. Node labels and child
        keys are validated by :class:`GameNode` itself.

    Notes
    -----
    Every node reachable under some outcome is evaluated once per :meth:`decide` call (a node
    object shared by several outcomes is solved once), including nodes under outcomes of
    probability 0, so the full path table is always available.
    """

    def __init__(
        self,
        root: GameNode,
        *,
        rule: str = "path",
        tie_tol: float = 1e-9,
        selection: str = "row",
        backend: str = "auto",
    ) -> None:
        self._root = check_instance(root, "root", GameNode)
        self._rule = check_choice(rule, "rule", RULES)
        self._tie_tol = check_number(
            tie_tol, "tie_tol", minimum=0.0, maximum=1.0, open_maximum=True
        )
        self._selection = check_choice(selection, "selection", SELECTIONS)
        self._backend = resolve_backend(backend)
        self._nodes = _collect(root)
        self._depth = _depth(root)

    @property
    def root(self) -> GameNode:
        """The level-0 node."""
        return self._root

    @property
    def nodes(self) -> tuple[GameNode, ...]:
        """Distinct nodes of the tree, breadth-first from the root."""
        return self._nodes

    @property
    def depth(self) -> int:
        """Number of levels on the longest root-to-leaf path."""
        return self._depth

    @property
    def rule(self) -> str:
        """Decision rule (one of :data:`RULES`)."""
        return self._rule

    def decide(self, state: Any = None) -> Decision:
        """Evaluate every node at ``state``, build the path table and choose the team path.

        Parameters
        ----------
        state : Any
            Passed to every callable payoff (e.g. a pose snapshot); unused by fixed payoffs.

        Returns
        -------
        Decision
            The chosen team path, its marginal probability, the most probable adversary
            response along it, the full path table and each evaluated node's equilibrium.

        Raises
        ------
        ValueError
            If a callable payoff returns an invalid game (names the node).
        SolverError
            If an equilibrium LP fails.
        """
        start = time.perf_counter()
        levels, paths = self._path_table(state)
        team_path, marginals = self._choose(levels, paths)
        along = [p for p in paths if p.team == team_path]
        best = first_max(along, [p.probability for p in along], self._tie_tol)
        return Decision(
            team_path=team_path,
            probability=marginals[team_path],
            adversary_path=best.adversary,
            paths=tuple(paths),
            equilibria=tuple(levels.values()),
            team_marginals=marginals,
            chosen=_levels_along(self._root, best, levels),
            rule=self._rule,
            solve_time=time.perf_counter() - start,
        )

    def _path_table(
        self, state: Any
    ) -> tuple[dict[tuple[Outcome, ...], LevelEquilibrium], list[PathProbability]]:
        """Solve every reachable node at ``state``; list every root-to-leaf path.

        Returns the level equilibria by context (the outcomes above each node) and the paths
        in depth-first label order, each with ``prod_k p_team_k * p_adv_k``.
        """
        solved: dict[int, tuple[MatrixGame, Equilibrium]] = {}
        levels: dict[tuple[Outcome, ...], LevelEquilibrium] = {}
        paths: list[PathProbability] = []

        def evaluate(node: GameNode, context: tuple[Outcome, ...]) -> LevelEquilibrium:
            level = levels.get(context)
            if level is None:
                if id(node) not in solved:  # a node shared by several outcomes: solved once
                    game = node.game(state)
                    solved[id(node)] = (game, game.solve(self._selection, backend=self._backend))
                game, eq = solved[id(node)]
                level = LevelEquilibrium(
                    node=node.name, depth=len(context), context=context, game=game, equilibrium=eq
                )
                levels[context] = level
            return level

        def visit(
            node: GameNode,
            context: tuple[Outcome, ...],
            prefix: tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]],
            prob: float,
        ) -> None:
            level = evaluate(node, context)
            x, y = level.equilibrium.row_strategy, level.equilibrium.col_strategy
            team, adv, names = prefix
            for i, s in enumerate(node.team_strategies):
                for j, a in enumerate(node.adversary_strategies):
                    p = prob * float(x[i]) * float(y[j])
                    child, key = node.child(s, a)
                    step = ((*team, s), (*adv, a), (*names, node.name))
                    if child is None:
                        leaf = PathProbability(
                            team=step[0], adversary=step[1], nodes=step[2], probability=p
                        )
                        paths.append(leaf)
                    else:
                        outcome: Outcome = (s, a) if isinstance(key, tuple) else (s, None)
                        visit(child, (*context, outcome), step, p)

        visit(self._root, (), ((), (), ()), 1.0)
        return levels, paths

    def _choose(
        self,
        levels: dict[tuple[Outcome, ...], LevelEquilibrium],
        paths: list[PathProbability],
    ) -> tuple[tuple[str, ...], dict[tuple[str, ...], float]]:
        """Return the team path the rule chooses and every team path's marginal probability."""
        marginals: dict[tuple[str, ...], float] = {}
        for p in paths:
            marginals[p.team] = marginals.get(p.team, 0.0) + p.probability
        if self._rule == "path":
            team_path = first_max(list(marginals), list(marginals.values()), self._tie_tol)
        else:
            team_path = level_by_level(levels, self._rule, self._tie_tol)
        return team_path, marginals

    def __repr__(self) -> str:
        return (
            f"UtilityTree(root={self._root.name!r}, nodes={len(self._nodes)}, depth={self._depth}, "
            f"rule={self._rule!r})"
        )


def _levels_along(
    root: GameNode, path: PathProbability, levels: dict[tuple[Outcome, ...], LevelEquilibrium]
) -> tuple[LevelEquilibrium, ...]:
    out = []
    node: GameNode | None = root
    context: tuple[Outcome, ...] = ()
    for s, a in zip(path.team, path.adversary, strict=True):
        assert node is not None
        out.append(levels[context])
        node, key = node.child(s, a)
        context = (*context, (s, a) if isinstance(key, tuple) else (s, None))
    return tuple(out)


def _collect(root: GameNode) -> tuple[GameNode, ...]:
    seen: dict[int, GameNode] = {id(root): root}
    queue = [root]
    while queue:
        node = queue.pop(0)
        for child in node.children.values():
            if id(child) not in seen:
                seen[id(child)] = child
                queue.append(child)
    return tuple(seen.values())


def _depth(node: GameNode) -> int:
    return 1 + max((_depth(c) for c in node.children.values()), default=0)

"""Result objects of :meth:`gutopt.tree.UtilityTree.decide`: paths, level equilibria, decision."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from gutopt.games import Equilibrium, MatrixGame

#: One step of a node's context: ``(team, adversary)``, or ``(team, None)`` when the node
#: hangs under a team-strategy key (it applies whatever the adversary did).
Outcome = tuple[str, str | None]


@dataclass(frozen=True)
class PathProbability:
    """One root-to-leaf path of the tree and its probability.

    Attributes
    ----------
    team : tuple of str
        Team strategy at each level, root first.
    adversary : tuple of str
        Adversary strategy at each level, root first.
    nodes : tuple of str
        Names of the nodes along the path, root first.
    probability : float
        ``prod_k p_team_k(team[k]) * p_adv_k(adversary[k])``, each level's equilibrium
        strategies given the parent's outcome (dimensionless, in ``[0, 1]``).
    """

    team: tuple[str, ...]
    adversary: tuple[str, ...]
    nodes: tuple[str, ...]
    probability: float

    @property
    def depth(self) -> int:
        """Number of levels on the path."""
        return len(self.team)


@dataclass(frozen=True, eq=False)
class LevelEquilibrium:
    """The solved game of one evaluated node.

    Attributes
    ----------
    node : str
        Node name.
    depth : int
        Level of the node (0 = root).
    context : tuple of (str, str or None)
        Outcomes from the root down to the node's parent, each ``(team, adversary)`` or
        ``(team, None)`` for a team-strategy key; ``()`` for the root.
    game : MatrixGame
        The game evaluated at the decision's state (team rows, adversary columns).
    equilibrium : Equilibrium
        Its verified equilibrium (team = row player).
    """

    node: str
    depth: int
    context: tuple[Outcome, ...]
    game: MatrixGame
    equilibrium: Equilibrium

    @property
    def outcome(self) -> Outcome | None:
        """The parent's outcome this node hangs under (``None`` for the root)."""
        return self.context[-1] if self.context else None

    @property
    def payoff(self) -> np.ndarray:
        """Team payoff matrix, shape ``(m, n)`` (payoff units)."""
        return self.game.row_payoff

    @property
    def team_strategies(self) -> tuple[str, ...]:
        """Team strategy labels (rows)."""
        return self.game.row_labels

    @property
    def adversary_strategies(self) -> tuple[str, ...]:
        """Adversary strategy labels (columns)."""
        return self.game.col_labels

    @property
    def team_distribution(self) -> dict[str, float]:
        """Team mixed strategy by label."""
        return dict(
            zip(self.team_strategies, map(float, self.equilibrium.row_strategy), strict=True)
        )

    @property
    def adversary_distribution(self) -> dict[str, float]:
        """Adversary mixed strategy by label."""
        return dict(
            zip(self.adversary_strategies, map(float, self.equilibrium.col_strategy), strict=True)
        )

    @property
    def value(self) -> float:
        """Team's expected payoff at the equilibrium (payoff units)."""
        return self.equilibrium.row_value


@dataclass(frozen=True, eq=False)
class Decision:
    """A GUT decision with everything needed to explain and log it.

    Attributes
    ----------
    team_path : tuple of str
        The chosen team strategy path, one label per level, root first.
    probability : float
        Its probability, marginal over the adversary's choices [dimensionless].
    adversary_path : tuple of str
        The most probable adversary response along ``team_path``.
    paths : tuple of PathProbability
        Every root-to-leaf ``(team, adversary)`` path in depth-first order (team strategies,
        then adversary strategies, in label order); probabilities sum to 1.
    equilibria : tuple of LevelEquilibrium
        Every evaluated node, in depth-first (pre-order) order.
    team_marginals : Mapping
        Team path -> marginal probability, in depth-first order of first appearance.
    chosen : tuple of LevelEquilibrium
        The evaluated nodes along ``(team_path, adversary_path)``, root first.
    rule : str
        ``"path"`` (most probable team path), ``"greedy"`` (level by level), or an ablation
        without equilibrium, ``"uniform"`` / ``"maximin"`` (see :mod:`gutopt.tree.rules`).
    solve_time : float
        Wall-clock time of :meth:`~gutopt.tree.UtilityTree.decide` [s].
    """

    team_path: tuple[str, ...]
    probability: float
    adversary_path: tuple[str, ...]
    paths: tuple[PathProbability, ...]
    equilibria: tuple[LevelEquilibrium, ...]
    team_marginals: Mapping[tuple[str, ...], float]
    chosen: tuple[LevelEquilibrium, ...]
    rule: str
    solve_time: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "team_marginals", MappingProxyType(dict(self.team_marginals)))

    def explain(self, max_paths: int = 10) -> str:
        """Human-readable multi-line explanation for logs.

        Parameters
        ----------
        max_paths : int
            Number of most probable paths to list (all if fewer).

        Returns
        -------
        str
            The decision, each evaluated node's payoff table and equilibrium, every team
            path's marginal probability, and the most probable full paths.
        """
        rule = {
            "path": "most probable team path",
            "greedy": "greedy, level by level",
            "uniform": "best payoff against a uniform adversary, level by level",
            "maximin": "best pure worst case, level by level",
        }.get(self.rule, self.rule)
        lines = [
            f"GUT decision ({rule}): {' -> '.join(self.team_path)}",
            f"  P(team path) = {self.probability:.4f}; most likely adversary response: "
            f"{' -> '.join(self.adversary_path)}",
            f"  {len(self.equilibria)} game(s) solved, {len(self.paths)} path(s), "
            f"{1e3 * self.solve_time:.2f} ms",
        ]
        for lev in self.equilibria:
            lines.extend(_explain_level(lev))
        lines.append("Team paths, marginal over the adversary:")
        marginals = list(self.team_marginals.items())
        order = sorted(range(len(marginals)), key=lambda k: (-round(marginals[k][1], 9), k))
        for k in order:
            team, prob = marginals[k]
            mark = "  <- chosen" if team == self.team_path else ""
            lines.append(f"  {prob:.4f}  {' > '.join(team)}{mark}")
        probs = [round(p.probability, 9) for p in self.paths]
        ranked = sorted(range(len(self.paths)), key=lambda k: (-probs[k], k))
        shown = ranked[: max(0, max_paths)]
        lines.append(f"Paths, most probable first ({len(shown)} of {len(self.paths)}):")
        for k in shown:
            p = self.paths[k]
            lines.append(
                f"  {p.probability:.4f}  team {' > '.join(p.team)} | "
                f"adversary {' > '.join(p.adversary)}"
            )
        return "\n".join(lines)


def _explain_level(lev: LevelEquilibrium) -> list[str]:
    where = (
        "root"
        if not lev.context
        else "under " + " > ".join(f"{t}/{'*' if a is None else a}" for t, a in lev.context)
    )
    eq = lev.equilibrium
    kind = "zero-sum" if lev.game.is_zero_sum else "general-sum"
    lines = [f"Level {lev.depth} node {lev.node!r} ({where}), {kind}, team payoff:"]
    width = max(10, *(len(s) for s in lev.adversary_strategies))
    lwidth = max(len(s) for s in lev.team_strategies)
    lines.append(
        "    " + " " * lwidth + "".join(f" {s:>{width}}" for s in lev.adversary_strategies)
    )
    for label, row in zip(lev.team_strategies, lev.payoff, strict=True):
        lines.append(f"    {label:<{lwidth}}" + "".join(f" {v:>{width}.4g}" for v in row))
    team = ", ".join(f"{s} {p:.3f}" for s, p in lev.team_distribution.items())
    adv = ", ".join(f"{s} {p:.3f}" for s, p in lev.adversary_distribution.items())
    lines.append(f"  team:      {team}")
    lines.append(f"  adversary: {adv}")
    lines.append(
        f"  team value {eq.row_value:.6g} ({eq.method}, {eq.backend}"
        + (", degenerate" if eq.degenerate else "")
        + ")"
    )
    return lines

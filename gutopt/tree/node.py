"""A node of the Game-theoretic Utility Tree: one game-theoretic utility computation unit."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from gutopt.games import MatrixGame
from gutopt.games._validation import as_labels, as_payoff_matrix
from gutopt.games.matrix_game import COL_PREFIX, ROW_PREFIX

#: A child key: a team strategy (the child applies whatever the adversary did) or a
#: ``(team strategy, adversary strategy)`` outcome.
ChildKey = str | tuple[str, str]
#: What a node's payoff may be: a game, a team payoff matrix (zero-sum), or a callable of the
#: decision-time state returning either.
Payoff = MatrixGame | np.ndarray | Callable[[Any], MatrixGame | np.ndarray]


@dataclass(frozen=True, eq=False)
class GameNode:
    """A matrix game between the team (rows) and its adversary (columns) with labelled strategies.

    Attributes
    ----------
    name : str
        Node name, used in explanations and logs.
    team_strategies : tuple of str
        Team strategy labels, in row order (unique, non-empty).
    adversary_strategies : tuple of str
        Adversary strategy labels, in column order (unique, non-empty).
    payoff : MatrixGame, numpy.ndarray or callable
        A :class:`~gutopt.games.MatrixGame`; or an ``m x n`` array of team payoffs (zero-sum,
        stored as a ``MatrixGame``); or a callable ``payoff(state)`` returning either, evaluated
        at decision time. A game's labels must equal the node's strategies, or be the defaults
        (``r0, ...``/``c0, ...``), which are replaced by the node's labels.
    children : Mapping
        Sub-games keyed by a team strategy (the child hangs under every outcome with that team
        strategy) or by a ``(team, adversary)`` outcome. A missing key is a leaf below that
        outcome. A team strategy may not have both kinds of key. Stored read-only.

    Raises
    ------
    ValueError
        On an empty name, bad labels, a fixed payoff of the wrong shape or non-finite, an
        unknown child key, a key given both ways, or a child that is not a ``GameNode``.
    """

    name: str
    team_strategies: tuple[str, ...]
    adversary_strategies: tuple[str, ...]
    payoff: Payoff
    children: Mapping[ChildKey, GameNode] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"GameNode name must be a non-empty string, got {self.name!r}")
        team = self._labels(self.team_strategies, "team_strategies")
        adv = self._labels(self.adversary_strategies, "adversary_strategies")
        if not team or not adv:
            raise ValueError(f"{self}: team and adversary need at least one strategy each")
        object.__setattr__(self, "team_strategies", team)
        object.__setattr__(self, "adversary_strategies", adv)
        if not callable(self.payoff) or isinstance(self.payoff, MatrixGame):
            object.__setattr__(self, "payoff", self._as_game(self.payoff))
        object.__setattr__(self, "children", MappingProxyType(self._checked_children()))

    def __str__(self) -> str:
        return f"GameNode {self.name!r}"

    @property
    def shape(self) -> tuple[int, int]:
        """``(m, n)``: numbers of team and adversary strategies."""
        return len(self.team_strategies), len(self.adversary_strategies)

    @property
    def is_leaf(self) -> bool:
        """Whether the node has no children."""
        return not self.children

    def game(self, state: Any = None) -> MatrixGame:
        """Return the node's game at ``state``, labelled with the node's strategies.

        Parameters
        ----------
        state : Any
            Decision-time state passed to a callable payoff (ignored for fixed payoffs).

        Returns
        -------
        MatrixGame
            The validated game (``m x n``).

        Raises
        ------
        ValueError
            If a callable payoff returns something of the wrong type, shape or non-finite.
        """
        if isinstance(self.payoff, MatrixGame):
            return self.payoff
        return self._as_game(self.payoff(state))

    def child(self, team: str, adversary: str) -> tuple[GameNode | None, ChildKey | None]:
        """Return the child under the outcome ``(team, adversary)`` and the key it hangs on.

        The outcome key ``(team, adversary)`` wins over the team key ``team`` (both cannot
        exist for one team strategy). Returns ``(None, None)`` for a leaf outcome.
        """
        key: ChildKey = (team, adversary)
        node = self.children.get(key)
        if node is not None:
            return node, key
        node = self.children.get(team)
        if node is not None:
            return node, team
        return None, None

    def _labels(self, value: object, what: str) -> tuple[str, ...]:
        if isinstance(value, str) or not hasattr(value, "__iter__"):
            raise ValueError(f"{self}: {what} must be a sequence of strings, got {value!r}")
        labels = tuple(value)  # type: ignore[call-overload]
        return as_labels(labels, len(labels), "", f"{self}: {what}")

    def _as_game(self, value: object) -> MatrixGame:
        m, n = self.shape
        if isinstance(value, MatrixGame):
            game = value
        else:
            try:
                matrix = as_payoff_matrix(value, f"{self} payoff")  # type: ignore[arg-type]
            except ValueError as exc:
                raise ValueError(
                    f"{self}: payoff must be a MatrixGame or an {m}x{n} array of team payoffs "
                    f"(or a callable returning one); {exc}"
                ) from None
            if matrix.shape == (m, n):  # labelled at once: the game the relabelling gives
                return MatrixGame(matrix, None, self.team_strategies, self.adversary_strategies)
            game = MatrixGame(matrix)
        if game.shape != (m, n):
            raise ValueError(
                f"{self}: payoff must be {m}x{n} (team strategies {self.team_strategies} x "
                f"adversary strategies {self.adversary_strategies}), got {game.shape}"
            )
        defaults = (
            tuple(f"{ROW_PREFIX}{i}" for i in range(m)),
            tuple(f"{COL_PREFIX}{j}" for j in range(n)),
        )
        labels = (game.row_labels, game.col_labels)
        if labels == (self.team_strategies, self.adversary_strategies):
            return game
        if labels != defaults:
            raise ValueError(
                f"{self}: payoff labels {labels} differ from the node's strategies "
                f"{(self.team_strategies, self.adversary_strategies)}"
            )
        return MatrixGame(
            game.row_payoff,
            None if game.is_zero_sum else game.col_payoff,
            self.team_strategies,
            self.adversary_strategies,
        )

    def _checked_children(self) -> dict[ChildKey, GameNode]:
        if not isinstance(self.children, Mapping):
            raise ValueError(f"{self}: children must be a mapping, got {type(self.children)}")
        out: dict[ChildKey, GameNode] = {}
        team_keyed: set[str] = set()
        outcome_keyed: set[str] = set()
        for key, child in self.children.items():
            if not isinstance(child, GameNode):
                raise ValueError(f"{self}: child under {key!r} must be a GameNode, got {child!r}")
            if isinstance(key, str):
                if key not in self.team_strategies:
                    raise ValueError(
                        f"{self}: child key {key!r} is not a team strategy {self.team_strategies}"
                    )
                team_keyed.add(key)
            elif isinstance(key, tuple) and len(key) == 2:
                team, adv = key
                if team not in self.team_strategies or adv not in self.adversary_strategies:
                    raise ValueError(
                        f"{self}: child key {key!r} is not a (team, adversary) outcome of "
                        f"{self.team_strategies} x {self.adversary_strategies}"
                    )
                outcome_keyed.add(team)
            else:
                raise ValueError(
                    f"{self}: child key must be a team strategy or a (team, adversary) tuple, "
                    f"got {key!r}"
                )
            out[key] = child
        both = team_keyed & outcome_keyed
        if both:
            raise ValueError(
                f"{self}: team strategies {sorted(both)} have both a team key and outcome keys"
            )
        return out

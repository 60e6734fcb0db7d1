"""The game statistics of GUT episodes, recounted independently."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.game_stats import decision_statistics, games_markdown, summarize_games
from gutopt.episode import EpisodeConfig, run_episode
from gutopt.games import nash_equilibria

CONFIG = EpisodeConfig(
    n_pursuers=3, speed_ratio=0.8, method="gut", max_steps=400, tracking="proportional", seed=6
)


def _pure(a):
    return any(
        np.count_nonzero(e.row_strategy > 1e-12) == 1
        and np.count_nonzero(e.col_strategy > 1e-12) == 1
        for e in nash_equilibria(a, -a)
    )


def _level_choice(payoff, rule):
    score = payoff.mean(axis=1) if rule == "uniform" else payoff.min(axis=1)
    return int(np.flatnonzero(score >= score.max() - 1e-9 * (1 + np.abs(payoff).max()))[0])


def test_counts_match_an_independent_recount():
    counts = decision_statistics(CONFIG)
    decisions = run_episode(CONFIG).decisions
    assert counts["decisions"] == len(decisions) > 0
    # this seed has mixed games and decisions where the uniform rule differs (3 and 4 of 13)
    assert counts["mixed_games"] > 0 and counts["uniform_differs"] > 0
    assert counts["games"] == 3 * len(decisions)  # level 1 and both level-2 nodes
    mixed = sum(not _pure(e.game.row_payoff) for r in decisions for e in r.decision.equilibria)
    assert counts["mixed_games"] == mixed
    assert counts["mixed_path_decisions"] == sum(r.probability < 1 - 1e-9 for r in decisions)
    for rule, column in (("uniform", "uniform_differs"), ("maximin", "maximin_differs")):
        differs = 0
        for r in decisions:
            root, *children = r.decision.equilibria
            formation = root.team_strategies[_level_choice(root.payoff, rule)]
            child = next(c for c in children if c.context[-1][0] == formation)
            tactic = child.team_strategies[_level_choice(child.payoff, rule)]
            differs += (formation, tactic) != (r.formation, r.tactic)
        assert counts[column] == differs


def test_summary_rows_and_table():
    rows = [
        {
            "n_pursuers": 3,
            "speed_ratio": 0.8,
            "episodes": 1,
            "decisions": 10,
            "games": 30,
            "mixed_games": 3,
            "mixed_path_decisions": 2,
            "uniform_differs": 1,
            "maximin_differs": 0,
        },
        {
            "n_pursuers": 3,
            "speed_ratio": 0.8,
            "episodes": 1,
            "decisions": 10,
            "games": 30,
            "mixed_games": 0,
            "mixed_path_decisions": 0,
            "uniform_differs": 0,
            "maximin_differs": 0,
        },
    ]
    cells = summarize_games(rows)
    assert cells[0]["decisions"] == 20 and cells[0]["mixed_games"] == 3
    assert cells[-1]["n_pursuers"] == 0 and cells[-1]["games"] == 60
    text = games_markdown(cells)
    assert "| 3v1 | 0.8 | 2 | 20 | 60 | 5.0 % | 10.0 % | 5.0 % | 0.0 % |" in text
    with pytest.raises(ValueError, match="method"):
        decision_statistics(EpisodeConfig(method="pp"))

"""What does the game add? Mixed equilibria and the ablations' choices along GUT episodes.

For every GUT decision of an episode (re-run from its configuration; episodes are
deterministic) this counts the level games solved, the games without a pure saddle point
(their every equilibrium is mixed, :func:`gutopt.tree.has_pure_saddle_point`), the decisions
whose chosen team path has probability below 1 under the levels' equilibria, and the
decisions in which the ablations ``gut-greedy`` (rule ``uniform``) and ``gut-maximin-pure``
(rule ``maximin``) would have chosen another path from the same games
(:func:`gutopt.tree.team_path_by_rule`). The ablations' own episodes then follow their own
trajectories; these counts are about the GUT's.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace

from experiments.worker import cached_tracker
from gutopt._validation import fail
from gutopt.episode import EpisodeConfig, run_episode
from gutopt.tree import has_pure_saddle_point, team_path_by_rule

__all__ = [
    "GAMES_CSV",
    "GAMES_MD",
    "GAME_COLUMNS",
    "GAME_EPISODE_COLUMNS",
    "decision_statistics",
    "games_csv",
    "games_markdown",
    "summarize_games",
]

GAMES_CSV = "games.csv"
GAMES_MD = "games.md"

#: Counts per episode, summed per (team size, ratio).
GAME_COLUMNS: tuple[str, ...] = (
    "decisions",
    "games",
    "mixed_games",
    "mixed_path_decisions",
    "uniform_differs",
    "maximin_differs",
)

#: A chosen path's probability counts as 1 above this.
_SURE = 1.0 - 1e-9


#: The columns of a game-statistics episode row (``robustness``'s ``game-episodes.csv``): the
#: episode's key and version, then :func:`decision_statistics`' answer.
GAME_EPISODE_COLUMNS: tuple[str, ...] = (
    "episode_key",
    "gutopt_version",
    "n_pursuers",
    "speed_ratio",
    "seed",
    "episodes",
    *GAME_COLUMNS,
)


def decision_statistics(config: EpisodeConfig) -> dict[str, object]:
    """Run one GUT episode and count what its decisions' games were like.

    Parameters
    ----------
    config : EpisodeConfig
        A ``method="gut"`` episode.

    Returns
    -------
    dict
        ``n_pursuers``, ``speed_ratio``, ``seed`` and the :data:`GAME_COLUMNS` counts.

    Raises
    ------
    ValueError
        If ``config.method`` is not ``"gut"``.
    """
    if config.method != "gut":
        fail("config.method", "'gut'", config.method)
    config = replace(config, record_trajectory=False)
    result = run_episode(config, tracker=cached_tracker(config))
    counts = dict.fromkeys(GAME_COLUMNS, 0)
    for record in result.decisions:
        d = record.decision
        counts["decisions"] += 1
        counts["games"] += len(d.equilibria)
        counts["mixed_games"] += sum(not has_pure_saddle_point(e.game) for e in d.equilibria)
        counts["mixed_path_decisions"] += int(d.probability < _SURE)
        counts["uniform_differs"] += int(team_path_by_rule(d, "uniform") != d.team_path)
        counts["maximin_differs"] += int(team_path_by_rule(d, "maximin") != d.team_path)
    return {
        "n_pursuers": config.n_pursuers,
        "speed_ratio": config.speed_ratio,
        "seed": config.seed,
        "episodes": 1,
        **counts,
    }


def summarize_games(
    episodes: Iterable[Mapping[str, object]],
) -> list[dict[str, float | int]]:
    """Sum the per-episode counts per (team size, ratio), ascending; add a total row (0, 0)."""
    cells: dict[tuple[int, float], dict[str, int]] = {}
    for row in episodes:
        key = (int(str(row["n_pursuers"])), float(str(row["speed_ratio"])))
        cell = cells.setdefault(key, dict.fromkeys(("episodes", *GAME_COLUMNS), 0))
        for column in ("episodes", *GAME_COLUMNS):
            cell[column] += int(str(row[column]))
    out: list[dict[str, float | int]] = []
    total = dict.fromkeys(("episodes", *GAME_COLUMNS), 0)
    for (n, r), cell in sorted(cells.items()):
        out.append({"n_pursuers": n, "speed_ratio": r, **cell})
        for column in total:
            total[column] += cell[column]
    if out:
        out.append({"n_pursuers": 0, "speed_ratio": 0.0, **total})
    return out


def _share(k: int, n: int) -> str:
    return "n/a" if n == 0 else f"{100.0 * k / n:.1f} %"


def games_csv(cells: Sequence[Mapping[str, float | int]]) -> str:
    """CSV of :func:`summarize_games` (team size 0 = every cell)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    columns = ["n_pursuers", "speed_ratio", "episodes", *GAME_COLUMNS]
    writer.writerow(columns)
    for cell in cells:
        writer.writerow([cell[c] for c in columns])
    return buffer.getvalue()


def games_markdown(cells: Sequence[Mapping[str, float | int]]) -> str:
    """Markdown table of :func:`summarize_games` with the shares in percent."""
    lines = [
        "| team | Vp:Ve | GUT episodes | decisions | level games | games without a pure saddle "
        "point | decisions with P(chosen path) < 1 | gut-greedy would choose otherwise | "
        "gut-maximin-pure would choose otherwise |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cells:
        n, d, g = int(c["n_pursuers"]), int(c["decisions"]), int(c["games"])
        team, ratio = ("all", "all") if n == 0 else (f"{n}v1", f"{float(c['speed_ratio']):g}")
        mixed = _share(int(c["mixed_games"]), g)
        lines.append(
            f"| {team} | {ratio} | {c['episodes']} | {d} | {g} | {mixed} "
            f"| {_share(int(c['mixed_path_decisions']), d)} "
            f"| {_share(int(c['uniform_differs']), d)} | {_share(int(c['maximin_differs']), d)} |"
        )
    return "\n".join(lines) + "\n"

"""The tiny grid shared by the experiments tests: proportional tracking, short episodes."""

from __future__ import annotations

from experiments import TIMING_COLUMNS, SweepConfig

#: 2 team sizes x 1 ratio x 3 methods x 2 trials = 12 episodes of at most 150 steps.
TINY = SweepConfig(
    team_sizes=(1, 3),
    speed_ratios=(1.05,),
    trials=2,
    max_steps=150,
    tracking="proportional",
    base_seed=7,
)
#: The same grid as command-line arguments of ``paper``.
TINY_ARGS = [
    "paper",
    "--pursuers",
    "1",
    "3",
    "--ratios",
    "1.05",
    "--trials",
    "2",
    "--max-steps",
    "150",
    "--tracking",
    "proportional",
    "--seed",
    "7",
    "--methods",
    "cb",
    "pp",
    "gut",
    "--no-progress",
]


def deterministic(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    """Rows without the wall-time columns (the only ones that differ between runs)."""
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]

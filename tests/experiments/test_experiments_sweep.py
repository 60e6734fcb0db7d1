"""Sweep grid, per-trial seeds (common random numbers), episode keys, row round trip."""

from __future__ import annotations

import numpy as np
import pytest

from experiments import PAPER_SWEEP, QUICK_SWEEP, SweepConfig, trial_seed
from experiments.sweep import RATIO_RESOLUTION, config_from_row, episode_key
from gutopt.episode import EpisodeConfig


def test_trial_seed_is_the_documented_seed_sequence():
    expected = np.random.SeedSequence(11, spawn_key=(3, round(1.05 / RATIO_RESOLUTION), 4))
    state = int(expected.generate_state(1, dtype=np.uint64)[0]) >> 1
    assert trial_seed(11, 3, 1.05, 4) == state
    assert 0 <= state < 2**63


def test_trial_seeds_differ_across_every_coordinate():
    seeds = {
        trial_seed(b, n, r, k)
        for b in (0, 1)
        for n in (1, 3, 5)
        for r in (0.8, 1.05, 1.5)
        for k in range(10)
    }
    assert len(seeds) == 2 * 3 * 3 * 10


def test_methods_share_the_seed_of_a_trial_and_grids_extend_without_reseeding():
    sweep = SweepConfig(team_sizes=(3,), speed_ratios=(0.8, 1.5), trials=3, tracking="proportional")
    by_cell: dict[tuple[int, float, int], set[int]] = {}
    for spec in sweep.specs():
        c = spec.config
        by_cell.setdefault((c.n_pursuers, c.speed_ratio, spec.trial), set()).add(c.seed)
    assert all(len(seeds) == 1 for seeds in by_cell.values())  # CB, PP, GUT: one seed
    bigger = sweep.with_changes(trials=5, team_sizes=(1, 3))
    old = {s.key for s in sweep.specs()}
    assert old <= {s.key for s in bigger.specs()}


def test_specs_order_count_and_fields():
    specs = QUICK_SWEEP.specs()
    assert len(specs) == QUICK_SWEEP.n_episodes == 3 * 2 * 4 * 2
    assert [s.cell for s in specs[:4]] == [(1, 0.8, "cb")] * 2 + [(1, 0.8, "pp")] * 2
    assert all(s.config.max_steps == QUICK_SWEEP.max_steps for s in specs)
    assert PAPER_SWEEP.n_episodes == 360 and PAPER_SWEEP.tracking == "mpc"
    assert PAPER_SWEEP.methods == ("cb", "pp", "gut", "voronoi")


def test_overrides_reach_every_episode():
    sweep = SweepConfig(
        team_sizes=(2,),
        speed_ratios=(1.0,),
        trials=1,
        overrides=(("initial_poses", "random"), ("evader", "waypoint")),
    )
    assert {s.config.evader for s in sweep.specs()} == {"waypoint"}
    assert {s.config.initial_poses for s in sweep.specs()} == {"random"}


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"methods": ("gut", "xx")}, r"methods must be one of \(.*\), got 'xx'"),
        ({"speed_ratios": (0.0,)}, r"speed_ratios must be a number > 0 \(Vp/Ve\), got 0.0"),
        ({"speed_ratios": (-1.0,)}, "speed_ratios must be a number > 0"),
        ({"speed_ratios": (2.0,)}, "must be at most the robots' 0.2 m/s"),
        ({"team_sizes": (0,)}, "team_sizes must be an integer >= 1, got 0"),
        ({"team_sizes": (2,)}, "initial_poses='random'"),
        ({"team_sizes": ()}, r"team_sizes must be a non-empty sequence .*, got \(\)"),
        ({"methods": ("gut", "gut")}, "methods must be a non-empty sequence that does not repeat"),
        ({"trials": 0}, "trials must be an integer >= 1"),
        ({"tracking": "pid"}, "tracking must be one of"),
        ({"overrides": (("seed", 3),)}, "overrides must be"),
        ({"overrides": (("no_such_field", 3),)}, "overrides must be"),
    ],
)
def test_bad_sweeps_raise_naming_the_problem(changes, match):
    with pytest.raises(ValueError, match=match):
        PAPER_SWEEP.with_changes(**changes)


def test_episode_key_depends_on_config_not_on_recording():
    a = EpisodeConfig(seed=5, tracking="proportional")
    assert episode_key(a) == episode_key(EpisodeConfig(seed=5, tracking="proportional"))
    assert episode_key(a) == episode_key(
        EpisodeConfig(seed=5, tracking="proportional", record_trajectory=True)
    )
    assert episode_key(a) != episode_key(EpisodeConfig(seed=6, tracking="proportional"))
    assert episode_key(a) != episode_key(EpisodeConfig(seed=5, tracking="mpc"))


def test_config_round_trips_through_csv_strings():
    config = EpisodeConfig(
        n_pursuers=5,
        speed_ratio=0.8,
        method="cb",
        seed=2**62 + 3,
        tracking="proportional",
        decision_period=0.5,
    )
    row = {k: str(v) for k, v in config.as_dict().items()}
    assert config_from_row(row) == config
    del row["seed"]
    with pytest.raises(ValueError, match="no 'seed' column"):
        config_from_row(row)

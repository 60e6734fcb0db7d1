"""Worker rows: every metric of the result, and a reused tracker changes nothing."""

from __future__ import annotations

import pytest

import gutopt
from experiments import SweepConfig, run_spec
from experiments.worker import TIMING_COLUMNS, cached_tracker, run_recorded
from gutopt.episode import run_episode


@pytest.mark.parametrize("tracking", ["proportional", "mpc"])
def test_reused_tracker_gives_the_rows_of_fresh_episodes(tracking):
    sweep = SweepConfig(
        team_sizes=(3,),
        speed_ratios=(1.05,),
        methods=("gut", "cb"),
        trials=2,
        max_steps=40,
        tracking=tracking,
    )
    specs = sweep.specs()
    assert cached_tracker(specs[0].config) is cached_tracker(specs[-1].config)
    for spec in specs:  # one process, one tracker, four episodes in a row
        row = run_spec(spec)
        fresh = run_episode(spec.config).summary()
        for key, value in fresh.items():
            if key not in TIMING_COLUMNS:
                assert row[key] == value, key
        assert row["gutopt_version"] == gutopt.__version__ and row["trial"] == spec.trial


def test_row_carries_every_summary_metric_and_per_pursuer_lists():
    spec = SweepConfig(
        team_sizes=(5,),
        speed_ratios=(1.5,),
        methods=("pp",),
        trials=1,
        max_steps=30,
        tracking="proportional",
    ).specs()[0]
    row = run_spec(spec)
    result = run_episode(spec.config)
    assert set(result.summary()) <= set(row)
    assert len(row["pursuer_path_lengths"].split(";")) == 5
    assert [float(x) for x in row["final_distances"].split(";")] == list(result.final_distances)
    assert row["evader_actuation_energy"] == result.evader_energy.actuation_energy
    assert list(row)[-1] == "wall_time" and set(TIMING_COLUMNS) <= set(row)
    recorded = run_recorded(spec.config)
    assert recorded.trajectory.shape == (31, 3, 6) and recorded.steps == row["steps"] == 30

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


def test_batched_specs_give_the_rows_of_specs_run_alone():
    from experiments.worker import batches, run_specs

    sweep = SweepConfig(
        team_sizes=(1, 3), speed_ratios=(1.05,), methods=("gut", "pp"), trials=2, max_steps=60
    )
    specs = sweep.specs()
    tasks = batches(specs, size=3)
    assert [len(t) for t in tasks] == [3, 3, 2] and sum(tasks, ()) == tuple(specs)
    rows = [row for task in tasks for row in run_specs(task)]
    for spec, row in zip(specs, rows, strict=True):
        alone = run_spec(spec)
        assert {k: v for k, v in row.items() if k not in TIMING_COLUMNS} == {
            k: v for k, v in alone.items() if k not in TIMING_COLUMNS
        }
    assert run_specs(()) == []
    with pytest.raises(ValueError, match="size"):
        batches(specs, size=0)


def test_batches_keep_trackers_and_horizons_apart():
    from dataclasses import replace

    from experiments.sweep import EpisodeSpec
    from experiments.worker import batches

    base = SweepConfig(team_sizes=(3,), speed_ratios=(1.05,), methods=("pp",), trials=4)
    specs = base.specs()
    mixed = [
        specs[0],
        EpisodeSpec(replace(specs[1].config, tracking="proportional"), 1),
        EpisodeSpec(replace(specs[2].config, mpc_horizon=12), 2),
        specs[3],
    ]
    assert [len(t) for t in batches(mixed)] == [1, 1, 1, 1]
    assert [len(t) for t in batches(specs)] == [4]

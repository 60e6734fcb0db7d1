"""Trajectories recorded by the sweep for its figures: same numbers, stored, reused, checked."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from experiments import TIMING_COLUMNS
from experiments.artifacts import trajectory_configs
from experiments.cli import main
from experiments.store import load_results
from experiments.trajectories import (
    TRAJECTORIES_DIR,
    figure_ratio,
    figure_trajectory_keys,
    load_trajectory,
    save_trajectory,
    trajectory_path,
)
from experiments.worker import SweepTask, run_recorded, run_specs, run_task
from tests.experiments._grid import TINY, TINY_ARGS


def _untimed(row):
    return {k: v for k, v in row.items() if k not in TIMING_COLUMNS}


def test_a_recorded_task_gives_the_rows_of_an_unrecorded_one_and_the_rerun_trajectory():
    specs = tuple(TINY.with_changes(tracking="mpc", max_steps=80).specs()[:3])
    key = specs[1].key
    result = run_task(SweepTask(specs=specs, record=frozenset({key})))
    plain = run_specs(specs)
    assert [_untimed(r) for r in result.rows] == [_untimed(r) for r in plain]
    assert result.rows[1]["record_trajectory"] is False  # the row says what the sweep asked
    assert set(result.recorded) == {key}
    alone = run_recorded(specs[1].config)
    recorded = result.recorded[key]
    assert (recorded.steps, recorded.captured, recorded.capture_time) == (
        alone.steps,
        alone.captured,
        alone.capture_time,
    )
    assert np.array_equal(recorded.trajectory, alone.trajectory)  # bit for bit
    assert recorded.trajectory.shape == (alone.steps + 1, 3, specs[1].config.n_pursuers + 1)


def test_figure_keys_are_the_episodes_the_figures_choose(reference_dir):
    rows = load_results(reference_dir)
    chosen = {
        row["episode_key"]
        for n in (1, 3)
        for row, _ in trajectory_configs(rows, n, figure_ratio(TINY.speed_ratios))
    }
    keys = figure_trajectory_keys(TINY.specs())
    assert keys == chosen and len(keys) == 2 * len(TINY.methods)
    assert all(s.trial == 0 for s in TINY.specs() if s.key in keys)
    assert figure_trajectory_keys([]) == frozenset()
    assert figure_ratio([0.8, 1.5]) == 0.8 and figure_ratio([0.8, 1.05]) == 1.05
    assert figure_ratio([0.8, 1.05], 0.8) == 0.8


def test_stored_trajectories_load_only_when_they_match_their_row(tmp_path, reference_dir):
    row = next(r for r in load_results(reference_dir) if r["method"] == "gut" and r["trial"] == "0")
    assert load_trajectory(tmp_path, row) is None  # nothing stored
    (_, config), *_ = [pair for pair in trajectory_configs([row], int(row["n_pursuers"]), 1.05)]
    recorded = run_recorded(config)
    path = save_trajectory(tmp_path, row["episode_key"], recorded)
    assert path == trajectory_path(tmp_path, row["episode_key"])
    assert path.parent.name == TRAJECTORIES_DIR
    assert not [p for p in path.parent.iterdir() if p.name.startswith(".")]  # no temporaries
    loaded = load_trajectory(tmp_path, row)
    assert loaded is not None
    assert np.array_equal(loaded.trajectory, recorded.trajectory)
    assert (loaded.steps, loaded.captured, loaded.capture_time) == (
        recorded.steps,
        recorded.captured,
        recorded.capture_time,
    )
    assert loaded.config.record_trajectory and loaded.config.seed == config.seed
    assert load_trajectory(tmp_path, {**row, "steps": str(int(row["steps"]) + 1)}) is None
    flipped = "False" if row["captured"] == "True" else "True"
    assert load_trajectory(tmp_path, {**row, "captured": flipped}) is None
    other = {**row, "episode_key": "0" * len(row["episode_key"])}
    shutil.copy(path, trajectory_path(tmp_path, other["episode_key"]))
    assert load_trajectory(tmp_path, other) is None  # another episode's file
    path.write_bytes(b"not a zip file")
    assert load_trajectory(tmp_path, row) is None  # damaged


def test_the_paper_command_records_its_figures_trajectories_and_plot_reuses_them(
    tmp_path, monkeypatch, capsys
):
    out = tmp_path / "run"
    assert main([*TINY_ARGS, "--jobs", "1", "--out", str(out)]) == 0
    assert "warning" not in capsys.readouterr().err
    stored = sorted(p.stem for p in (out / TRAJECTORIES_DIR).iterdir())
    assert stored == sorted(
        figure_trajectory_keys(TINY.with_changes(methods=("cb", "pp", "gut")).specs())
    )

    def no_rerun(config):
        raise AssertionError(f"re-ran {config}")

    monkeypatch.setattr("experiments.artifacts.run_recorded", no_rerun)
    shutil.rmtree(out / "figures")
    assert main(["plot", str(out), "--jobs", "1"]) == 0  # every trajectory from disk
    assert len(list((out / "figures").iterdir())) == 10


def test_plot_stores_what_it_reruns_and_reruns_a_damaged_file(tmp_path, reference_dir, monkeypatch):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    assert not (target / TRAJECTORIES_DIR).exists()  # the reference sweep recorded nothing
    assert main(["plot", str(target), "--jobs", "1"]) == 0
    files = sorted((target / TRAJECTORIES_DIR).iterdir())
    assert len(files) == 2 * len(TINY.methods)
    files[0].write_bytes(b"damaged")
    calls = []
    real = run_recorded

    def counting(config):
        calls.append(config)
        return real(config)

    monkeypatch.setattr("experiments.artifacts.run_recorded", counting)
    assert main(["plot", str(target), "--jobs", "1"]) == 0
    assert len(calls) == 1  # only the damaged one, which is stored again
    assert load_trajectory(target, _row_of(target, files[0].stem)) is not None


def _row_of(directory, key):
    return next(r for r in load_results(directory) if r["episode_key"] == key)


@pytest.mark.parametrize("data", ["text é\n", b"\x00\x01bytes"])
def test_write_atomic_writes_text_and_bytes(tmp_path, data):
    from experiments.store import write_atomic

    path = tmp_path / "sub" / "file"
    write_atomic(path, data)
    assert path.read_bytes() == (data.encode() if isinstance(data, str) else data)


def test_a_trajectory_that_cannot_be_written_is_reported_and_its_rows_kept(
    tmp_path, monkeypatch, reference_rows
):
    import experiments.runner as runner
    from experiments.backends import LocalBackend
    from experiments.store import ResultsError
    from tests.experiments._grid import deterministic

    def refuse(directory, key, recorded):
        raise ResultsError(f"cannot write {key}: disk full")

    monkeypatch.setattr(runner, "save_trajectory", refuse)
    lines = []
    keys = figure_trajectory_keys(TINY.specs())
    with LocalBackend(1) as backend:
        runner.run_sweep(
            TINY, tmp_path, backend=backend, progress=False, log=lines.append, record=keys
        )
    assert deterministic(load_results(tmp_path)) == reference_rows  # every row kept
    assert sorted(line.split()[4] for line in lines) == sorted(keys)
    assert all("disk full" in line and "re-run" in line for line in lines)
    assert not (tmp_path / TRAJECTORIES_DIR).exists()

"""``gutopt-experiments tune``: the search's pieces, the command, resume after a kill."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from optuna.trial import TrialState

from experiments.cli import main
from experiments.store import results_lock
from experiments.sweep import EpisodeSpec
from experiments.tune import (
    DEFAULT_PARAMS,
    SEARCH_SPACE,
    TuneTask,
    coefficients_of,
    objective_value,
    run_tune_task,
)
from experiments.tune_report import paired_comparisons
from experiments.tune_study import STUDY_NAME, storage_url
from experiments.worker import TIMING_COLUMNS, result_row
from gutopt import EpisodeConfig, run_episode
from gutopt.constants import DT
from gutopt.episode.factory import make_controller
from tests.experiments._lock import lock_held_elsewhere

# A tiny study: one cell, one training episode per trial, two held-out ones per arm.
SMALL = [
    "--train-trials",
    "1",
    "--test-trials",
    "2",
    "--pursuers",
    "3",
    "--ratios",
    "1.5",
    "--max-steps",
    "300",
    "--startup-trials",
    "2",
    "-j",
    "1",
]


def _finished_read_only(path: Path) -> int:
    """Finished trials in a study database, read without touching it (no schema creation)."""
    if not path.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1) as db:
            return db.execute("SELECT count(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]
    except sqlite3.Error:  # not created yet
        return 0


def _study(out: Path) -> optuna.Study:
    return optuna.load_study(study_name=STUDY_NAME, storage=storage_url(out / "study.db"))


def test_the_defaults_are_the_library_s_gut_and_inside_the_search_space():
    config = EpisodeConfig(n_pursuers=3, speed_ratio=1.5, max_steps=400, seed=3)
    row = run_tune_task(
        TuneTask(config=config, trial=0, params=tuple(DEFAULT_PARAMS.items()), arm="gut")
    )
    reference = result_row(EpisodeSpec(config=config, trial=0), run_episode(config))
    for column in TIMING_COLUMNS:
        row.pop(column), reference.pop(column)
    assert row == reference
    tree_coefficients = coefficients_of(
        DEFAULT_PARAMS, config.evader_speed, config.velocity_time_constant
    )
    model = make_controller(config).tree.root.payoff.__self__  # the level-1 bound method's model
    assert model.coefficients == tree_coefficients
    for name, value in DEFAULT_PARAMS.items():
        spec = SEARCH_SPACE[name]
        assert value in spec[1] if spec[0] == "categorical" else spec[1] <= value <= spec[2]


def test_the_objective_counts_an_uncaptured_episode_at_its_cap():
    rows = [
        {
            "n_pursuers": 3,
            "speed_ratio": 1.5,
            "trial": 0,
            "captured": True,
            "capture_time": 10.0,
            "steps": 303,
            "mean_path_length": 1.0,
        },
        {
            "n_pursuers": 3,
            "speed_ratio": 1.5,
            "trial": 1,
            "captured": False,
            "capture_time": "",
            "steps": 2000,
            "mean_path_length": 3.0,
        },
    ]
    assert objective_value(rows, 5.0) == pytest.approx((10.0 + 2000 * DT) / 2 + 5.0 * 2.0)
    assert objective_value(rows, 0.0) == pytest.approx((10.0 + 66.0) / 2)


def test_paired_comparisons_of_a_constant_gain():
    rows = []
    for k in range(4):
        for arm, t in (("gut", 20.0 + k), ("gut-tuned", 19.0 + k)):
            rows.append(
                {
                    "n_pursuers": 5,
                    "speed_ratio": 0.8,
                    "trial": k,
                    "method": arm,
                    "captured": True,
                    "capture_time": t,
                    "steps": 900,
                    "mean_path_length": 1.5,
                }
            )
    paired = {(c.metric, c.n_pursuers): c for c in paired_comparisons(rows, 2.0)}
    time_cell = paired[("time_censored", 5)]
    assert time_cell.difference.effect == pytest.approx(-1.0)
    assert time_cell.difference.p == 0.0 and time_cell.holm_p == 0.0  # no spread: exact
    assert paired[("mean_path_length", None)].difference.effect == 0.0
    assert paired[("objective", None)].tuned_mean == pytest.approx(20.5 + 3.0)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--test-trials", "1"], "test_trials must be an integer >= 2"),
        (["--ratios", "2.0"], "at most the robots' 0.2 m/s"),
        (["--pursuers", "2"], "initial_poses='random'"),
        (["--path-weight", "-1"], "argument --path-weight: must be a number >= 0"),
        (["--trials", "0"], "argument --trials: must be an integer >= 1"),
        (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask"),
    ],
)
def test_bad_arguments_exit_2(argv, message, capsys, tmp_path):
    assert main(["tune", *argv, "--out", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_tune_writes_its_study_best_and_comparison_and_resumes_only_when_asked(tmp_path, capsys):
    out = tmp_path / "tune"
    args = ["tune", *SMALL, "--out", str(out), "--no-progress"]
    assert main([*args, "--trials", "3"]) == 0
    assert {p.name for p in out.iterdir()} >= {
        "study.db",
        "best.json",
        "heldout.csv",
        "comparison.csv",
        "comparison.md",
    }
    best = json.loads((out / "best.json").read_text())
    first = [(t.params, t.value) for t in _study(out).trials]
    assert first[0][0] == DEFAULT_PARAMS  # the defaults are trial 0 ...
    assert best["value"] == min(v for _, v in first) <= best["default_value"] == first[0][1]
    assert best["coefficients"]["alpha_escape"] == best["params"]["alpha_escape"]
    held = (out / "heldout.csv").read_text().splitlines()
    assert len(held) == 1 + 2 * 2  # header, 2 held-out trials x 2 arms
    assert "| all | all | objective (s) |" in (out / "comparison.md").read_text()
    capsys.readouterr()
    # Without --resume an existing study is refused; with other settings too.
    assert main([*args, "--trials", "4"]) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert main([*args, "--trials", "4", "--resume", "--path-weight", "1"]) == 2
    assert "other settings" in capsys.readouterr().err
    assert main([*args, "--trials", "4", "--resume"]) == 0
    again = [(t.params, t.value) for t in _study(out).trials]
    assert again[:3] == first and len(again) == 4


def test_another_run_in_the_same_directory_is_refused(tmp_path, capsys):
    out = tmp_path / "busy"
    with lock_held_elsewhere(out) as pid:
        assert main(["tune", *SMALL, "--trials", "1", "--out", str(out)]) == 2
        assert f"in use by process {pid}" in capsys.readouterr().err
    with results_lock(out):  # released with the process
        pass


def test_a_killed_tune_resumes_with_its_finished_trials(tmp_path):
    out = tmp_path / "killed"
    command = [
        sys.executable,
        "-m",
        "experiments",
        "tune",
        *SMALL,
        "--trials",
        "6",
        "--out",
        str(out),
        "--no-progress",
    ]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    process = subprocess.Popen(
        command, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    try:
        deadline = time.monotonic() + 120
        done = 0
        while time.monotonic() < deadline and done < 2:
            time.sleep(0.2)
            done = _finished_read_only(out / "study.db")
        assert done >= 2, "the study never got going"
        process.send_signal(signal.SIGKILL)
        assert process.wait(timeout=10) == -signal.SIGKILL
    finally:
        if process.poll() is None:
            process.kill()
    kept = {
        t.number: (t.params, t.value) for t in _study(out).get_trials(states=(TrialState.COMPLETE,))
    }
    assert len(kept) < 6 and not (out / "best.json").exists()
    assert (
        main(["tune", *SMALL, "--trials", "6", "--out", str(out), "--resume", "--no-progress"]) == 0
    )
    trials = _study(out).get_trials(states=(TrialState.COMPLETE,))
    assert len(trials) == 6
    assert all(kept[t.number] == (t.params, t.value) for t in trials if t.number in kept)
    assert (out / "comparison.md").exists()


def test_two_workers_share_one_study(tmp_path):
    storage = tmp_path / "shared.db"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    workers = [
        subprocess.Popen(
            [
                sys.executable,
                "-m",
                "experiments",
                "tune",
                *SMALL,
                "--trials",
                "6",
                "--out",
                str(tmp_path / f"worker{i}"),
                "--storage",
                str(storage),
                "--no-progress",
                "--resume",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    for worker in workers:
        _, err = worker.communicate(timeout=180)
        assert worker.returncode == 0, err
    study = optuna.load_study(study_name=STUDY_NAME, storage=storage_url(storage))
    finished = study.get_trials(states=(TrialState.COMPLETE,))
    # Each worker stops once the study holds 6; both may finish a last trial at once.
    assert 6 <= len(finished) <= 7
    assert [t.number for t in study.trials] == list(range(len(study.trials)))
    for i in range(2):
        assert (tmp_path / f"worker{i}" / "comparison.md").exists()

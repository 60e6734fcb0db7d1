"""The tiny grid end to end: CSV, summary, figures; jobs, backends, resume after a kill."""

from __future__ import annotations

import csv
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import gutopt
from experiments import LocalBackend, ResultStore, TaskFailed, load_results, run_sweep
from experiments.cli import main
from experiments.report import SUMMARY_CSV, SUMMARY_MD
from experiments.runner import ResultsExistError
from experiments.worker import TIMING_COLUMNS
from tests.experiments._grid import TINY, TINY_ARGS, deterministic

REPO = Path(__file__).resolve().parents[2]


def test_tiny_grid_writes_a_complete_valid_csv_and_summary(reference_dir, reference_rows):
    rows = load_results(reference_dir)
    assert {r["episode_key"] for r in rows} == {s.key for s in TINY.specs()}
    assert len(rows) == TINY.n_episodes == 12
    for row, spec in zip(rows, TINY.specs(), strict=True):  # grid order once sorted
        assert row["episode_key"] == spec.key and int(row["trial"]) == spec.trial
        assert int(row["seed"]) == spec.config.seed and row["method"] == spec.config.method
        assert row["gutopt_version"] == gutopt.__version__
        steps = int(row["steps"])
        assert 1 <= steps <= 150
        assert (row["captured"] == "True") == (row["capture_time"] != "")
        assert float(row["mean_path_length"]) > 0
        assert all(math.isfinite(float(row[c])) for c in TIMING_COLUMNS)  # present, not timed
        lengths = [float(x) for x in row["pursuer_path_lengths"].split(";")]
        assert len(lengths) == int(row["n_pursuers"])
        assert float(row["mean_path_length"]) == pytest.approx(sum(lengths) / len(lengths))
        # Nobody moves faster than the Robotarium's 0.2 m/s.
        assert max(lengths) <= 0.2 * steps * 0.033 + 1e-9
    seeds = {}
    for r in rows:  # common random numbers: one seed per (team size, ratio, trial)
        seeds.setdefault((r["n_pursuers"], r["speed_ratio"], r["trial"]), set()).add(r["seed"])
    assert all(len(s) == 1 for s in seeds.values())

    assert main(["report", str(reference_dir)]) == 0
    with open(reference_dir / SUMMARY_CSV, newline="") as handle:
        summary = list(csv.DictReader(handle))
    assert len(summary) == 2 * 3 * 5  # cells x (4 metrics + capture rate)
    gut_path = [s for s in summary if s["method"] == "gut" and s["metric"] == "mean_path_length"]
    assert all(s["p_welch_vs_cb"] != "" and s["p_mannwhitney_vs_pp"] != "" for s in gut_path)
    cb_path = next(
        s
        for s in summary
        if s["method"] == "cb" and s["metric"] == "mean_path_length" and s["n_pursuers"] == "3"
    )
    values = [
        float(r["mean_path_length"]) for r in rows if r["method"] == "cb" and r["n_pursuers"] == "3"
    ]
    assert float(cb_path["mean"]) == pytest.approx(sum(values) / 2) and cb_path["n"] == "2"
    assert float(cb_path["ci_low"]) <= float(cb_path["mean"]) <= float(cb_path["ci_high"])
    text = (reference_dir / SUMMARY_MD).read_text()
    assert "## 3 pursuers vs 1 evader" in text and "GUT vs baselines" in text


def test_one_and_two_jobs_give_identical_rows(tmp_path, reference_rows, capsys):
    assert main([*TINY_ARGS, "--jobs", "2", "--out", str(tmp_path), "--no-figures", "-v"]) == 0
    assert deterministic(load_results(tmp_path)) == reference_rows
    err = capsys.readouterr().err
    assert err.count("captured, path") == 6  # one -v line per cell


def test_dask_local_cluster_gives_the_same_rows(tmp_path, reference_rows):
    pytest.importorskip("distributed", reason="dask.distributed is an optional dependency")
    from experiments import DaskBackend

    with DaskBackend(n_workers=1, processes=False) as backend:
        run_sweep(TINY, tmp_path, backend=backend, progress=False)
    assert deterministic(load_results(tmp_path)) == reference_rows


def test_interrupted_run_resumed_has_no_duplicate_and_no_missing_row(
    tmp_path, reference_dir, reference_rows
):
    # A kill after 5 episodes, in the middle of writing the 6th row.
    lines = (reference_dir / "results.csv").read_bytes().splitlines(keepends=True)
    (tmp_path / "results.csv").write_bytes(b"".join(lines[:6]) + lines[6][:40])
    assert main([*TINY_ARGS, "--out", str(tmp_path), "--no-figures"]) == 2  # needs --resume
    assert (
        main([*TINY_ARGS, "--out", str(tmp_path), "--no-figures", "--resume", "--jobs", "1"]) == 0
    )
    assert deterministic(load_results(tmp_path)) == reference_rows
    before = (tmp_path / "results.csv").read_bytes()
    assert main([*TINY_ARGS, "--out", str(tmp_path), "--no-figures", "--resume"]) == 0
    assert (tmp_path / "results.csv").read_bytes() == before  # nothing left to run


def test_failed_episode_keeps_finished_rows_and_resume_completes(
    tmp_path, monkeypatch, reference_rows
):
    import experiments.runner as runner

    real, calls = runner.run_task, []

    def flaky(task):  # the second task (a batch of episodes) fails
        calls.append(task)
        if len(calls) == 2:
            raise RuntimeError("solver exploded")
        return real(task)

    monkeypatch.setattr(runner, "run_task", flaky)
    with LocalBackend(1) as backend, pytest.raises(TaskFailed, match="solver exploded"):
        run_sweep(TINY, tmp_path, backend=backend, progress=False)
    first = len(calls[0].specs)
    assert 0 < first < TINY.n_episodes
    assert len(ResultStore(tmp_path / "results.csv")) == first
    with pytest.raises(ResultsExistError, match="--resume"):
        run_sweep(TINY, tmp_path, backend=LocalBackend(1), progress=False)
    monkeypatch.setattr(runner, "run_task", real)
    summary = run_sweep(TINY, tmp_path, backend=LocalBackend(1), progress=False, resume=True)
    assert (summary.skipped, summary.completed) == (first, TINY.n_episodes - first)
    assert deterministic(load_results(tmp_path)) == reference_rows


def test_killed_process_resumed_gives_every_row_once(tmp_path, reference_rows):
    out = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    command = [
        sys.executable,
        "-m",
        "experiments",
        *TINY_ARGS,
        "--jobs",
        "1",
        "--no-figures",
        "--out",
        str(out),
    ]
    process = subprocess.Popen(
        command, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    results = out / "results.csv"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if results.exists() and results.read_bytes().count(b"\n") >= 4:  # header + 3 rows
            break
        time.sleep(0.005)
    finished_early = process.poll() is not None
    process.send_signal(signal.SIGKILL)
    process.wait()
    if not finished_early:
        assert len(ResultStore(results, writable=False)) < len(reference_rows)
    assert main([*TINY_ARGS, "--jobs", "1", "--no-figures", "--resume", "--out", str(out)]) == 0
    assert deterministic(load_results(out)) == reference_rows


def test_plot_writes_every_figure_and_reruns_match(tmp_path, reference_dir, capsys):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    assert main(["plot", str(target)]) == 0
    assert "warning" not in capsys.readouterr().err  # re-run trajectories match the rows
    names = {p.name for p in (target / "figures").iterdir()}
    stems = [
        "performance_1v1",
        "performance_3v1",
        "capture_rate",
        "trajectories_1v1",
        "trajectories_3v1",
    ]
    assert names == {f"{s}.{ext}" for s in stems for ext in ("png", "pdf")}
    png = (target / "figures" / "performance_3v1.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 10_000
    assert (target / "figures" / "capture_rate.pdf").read_bytes().startswith(b"%PDF")


def test_run_command_with_animation(tmp_path, capsys):
    gif = tmp_path / "episode.gif"
    argv = [
        "run",
        "--pursuers",
        "3",
        "--ratio",
        "1.5",
        "--method",
        "gut",
        "--trials",
        "1",
        "--tracking",
        "proportional",
        "--max-steps",
        "20",
        "--no-progress",
        "--no-figures",
        "--out",
        str(tmp_path / "run"),
        "--animate",
        str(gif),
    ]
    assert main(argv) == 0
    assert "3v1 ratio 1.5 GUT: " in capsys.readouterr().out
    from PIL import Image

    with Image.open(gif) as image:
        assert image.format == "GIF"
        assert image.n_frames == 21, image.n_frames  # every step up to 20, and step 0


def test_resume_with_other_settings_is_refused(tmp_path, reference_dir, capsys):
    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    before = (target / "results.csv").read_bytes()
    argv = [*TINY_ARGS, "--out", str(target), "--resume", "--no-figures"]
    assert main([*argv, "--max-steps", "151"]) == 2  # the later --max-steps wins
    err = capsys.readouterr().err
    assert "max_steps=150 there, 151 now" in err and "another --out" in err
    assert main([*argv, "--evader", "waypoint"]) == 2
    assert (target / "results.csv").read_bytes() == before
    assert main(["report", str(target)]) == 0
    assert "Settings: max_steps = 150" in capsys.readouterr().out


def test_resume_onto_another_builds_columns_is_refused_before_any_episode(
    tmp_path, reference_dir, capsys, monkeypatch
):
    import experiments.runner as runner

    target = tmp_path / "copy"
    shutil.copytree(reference_dir, target)
    path = target / "results.csv"
    with path.open(newline="") as handle:  # a build whose rows lacked one metric column
        rows = list(csv.reader(handle))
    drop = rows[0].index("evader_mode_changes")
    with path.open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(
            [r[:drop] + r[drop + 1 :] for r in rows[:2]]  # its first episode only
        )
    before = path.read_bytes()

    def never(task):
        raise AssertionError("an episode ran before the layout was checked")

    monkeypatch.setattr(runner, "run_task", never)
    argv = [*TINY_ARGS, "--out", str(target), "--resume", "--no-figures", "--jobs", "1"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "columns of another gutopt build" in err and "'evader_mode_changes'" in err
    assert "Traceback" not in err and path.read_bytes() == before


def test_figures_drawn_by_worker_processes_are_the_in_process_ones(tmp_path, reference_dir):
    from experiments.artifacts import write_figures

    alone, pooled = tmp_path / "alone", tmp_path / "pooled"
    shutil.copytree(reference_dir, alone)
    shutil.copytree(reference_dir, pooled)
    first = write_figures(alone)
    with LocalBackend(2) as backend:  # one figure per task, in two worker processes
        second = write_figures(pooled, backend=backend)
    assert [p.relative_to(alone) for p in first.paths] == [
        p.relative_to(pooled) for p in second.paths
    ]
    assert len(first.paths) == 10 and first.mismatches == second.mismatches == ()
    for a, b in zip(first.paths, second.paths, strict=True):
        if a.suffix == ".png":  # PNGs are byte for byte (PDFs carry a creation date)
            assert a.read_bytes() == b.read_bytes(), a.name
        else:
            assert b.read_bytes().startswith(b"%PDF")

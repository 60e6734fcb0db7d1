"""The ``multi`` command: grid, seeds, store/resume, summary and the command line."""

import argparse
import json

import pytest

from experiments.backends import LocalBackend
from experiments.cli import main
from experiments.multi_cli import parse_team
from experiments.multi_report import multi_cells, write_multi_report
from experiments.multi_sweep import (
    MULTI_SWEEP,
    MultiSweep,
    multi_config_from_row,
    multi_key,
    run_multi_sweep,
)
from experiments.platform_info import platform_record
from experiments.runner import ResultsExistError
from experiments.store import RESULTS_FILE, ResultStore

TINY = MultiSweep(
    teams=((2, 1), (3, 2)),
    speed_ratios=(1.5,),
    methods=("greedy-pp", "gut"),
    trials=1,
    max_steps=40,
    tracking="proportional",
)


def test_default_grid_is_the_issues():
    assert MULTI_SWEEP.teams == ((4, 2), (6, 2), (6, 3), (9, 3), (12, 4), (16, 4))
    assert MULTI_SWEEP.speed_ratios == (0.8, 1.05, 1.5)
    assert MULTI_SWEEP.tracking == "mpc"


def test_seeds_are_common_across_methods_and_keys_ignore_recording():
    specs = TINY.specs()
    by_cell = {}
    for s in specs:
        by_cell.setdefault((s.cell[:3], s.trial), set()).add(s.config.seed)
    assert all(len(seeds) == 1 for seeds in by_cell.values())
    assert len({s.config.seed for s in specs}) == 2  # the two teams differ
    from dataclasses import replace

    c = specs[0].config
    assert multi_key(c) == multi_key(replace(c, record_trajectory=True))
    assert multi_key(c) != multi_key(replace(c, seed=c.seed + 1))


def test_parse_team():
    assert parse_team("12x4") == (12, 4)
    for bad in ("12", "0x3", "17x4", "ax2"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_team(bad)


def test_run_resume_and_report(tmp_path):
    with LocalBackend(1) as backend:
        run = run_multi_sweep(TINY, tmp_path, backend=backend, progress=False)
        assert run.completed == 4 and run.skipped == 0
        rows = ResultStore(tmp_path / RESULTS_FILE, writable=False).rows()
        assert len(rows) == 4
        assert multi_config_from_row(rows[0]) in {s.config for s in TINY.specs()}
        with pytest.raises(ResultsExistError, match="--resume"):
            run_multi_sweep(TINY, tmp_path, backend=backend, progress=False)
        again = run_multi_sweep(TINY, tmp_path, backend=backend, resume=True, progress=False)
        assert again.completed == 0 and again.skipped == 4
        meta = json.loads((tmp_path / "sweep.json").read_text())
        assert meta["platforms"] == [platform_record()]  # the machine, once
        bigger = TINY.with_changes(trials=2)
        more = run_multi_sweep(bigger, tmp_path, backend=backend, resume=True, progress=False)
        assert more.completed == 4
        with pytest.raises(ResultsExistError, match="other settings"):
            other = TINY.with_changes(max_steps=41)
            run_multi_sweep(other, tmp_path, backend=backend, resume=True, progress=False)
    assert main(["report", str(tmp_path)]) == 0  # report DIR knows a multi directory
    assert main(["plot", str(tmp_path)]) == 0
    assert (tmp_path / "figures" / "multi_3v2.png").exists()
    cells = write_multi_report(tmp_path, figures=False)
    assert {c.cell for c in cells} == {
        (2, 1, 1.5, "greedy-pp"),
        (2, 1, 1.5, "gut"),
        (3, 2, 1.5, "greedy-pp"),
        (3, 2, 1.5, "gut"),
    }
    assert all(c.episodes == 2 for c in cells)
    table = (tmp_path / "summary.md").read_text()
    assert "| 3v2 | 1.5 | greedy-pp | 2 |" in table
    # Censored time: an episode with an evader left counts at the step limit (40 steps).
    rows = ResultStore(tmp_path / RESULTS_FILE, writable=False).rows()
    for c in multi_cells(rows):
        assert c.time_censored.mean is not None and c.time_censored.mean <= 40 * 0.033 + 1e-9


def test_cli_dry_run_and_team_options(capsys):
    assert main(["multi", "--dry-run", "--pursuers", "4", "6", "--evaders", "2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("144 episodes: 2 teams x 3 ratios x 6 methods x 4 trials")
    assert main(["multi", "--dry-run", "--evaders", "4"]) == 0
    assert capsys.readouterr().out.startswith("144 episodes: 2 teams")
    assert main(["multi", "--dry-run", "--teams", "17x4"]) == 2  # argparse refuses
    assert main(["multi", "--dry-run", "--pursuers", "4"]) == 2  # needs --evaders


def test_paper_and_run_take_evaders(capsys):
    assert main(["run", "--pursuers", "3", "--evaders", "2", "--method", "pp", "--dry-run"]) == 0
    assert capsys.readouterr().out.startswith("1 episodes: 1 teams x 1 ratios x 1 methods")
    assert main(["paper", "--evaders", "2", "--dry-run", "--trials", "2"]) == 0
    assert capsys.readouterr().out.startswith("72 episodes: 3 teams x 3 ratios x 4 methods")
    assert main(["run", "--evaders", "2", "--method", "gut-greedy", "--dry-run"]) == 2
    assert "no multi-evader form" in capsys.readouterr().err
    # One evader: the single-evader command, unchanged.
    assert main(["run", "--pursuers", "3", "--dry-run"]) == 0
    assert "1 team sizes x 1 ratios" in capsys.readouterr().out


def test_run_with_evaders_writes_multi_rows(tmp_path):
    out = tmp_path / "r"
    args = [
        "run",
        "--pursuers",
        "2",
        "--evaders",
        "2",
        "--method",
        "pp",
        "--ratio",
        "1.5",
        "--max-steps",
        "30",
        "--tracking",
        "proportional",
        "-j",
        "1",
        "--no-progress",
        "--no-figures",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    rows = ResultStore(out / RESULTS_FILE, writable=False).rows()
    assert len(rows) == 1 and rows[0]["method"] == "greedy-pp" and rows[0]["n_evaders"] == "2"


def test_paired_comparisons_pair_by_team_ratio_and_trial():
    from scipy import stats

    from experiments.multi_report import paired_comparisons

    def row(method, trial, t, captured=True):
        return {
            "n_pursuers": "4",
            "n_evaders": "2",
            "speed_ratio": "1.05",
            "trial": str(trial),
            "method": method,
            "captured": str(captured),
            "capture_time": str(t) if captured else "",
            "steps": "100",
        }

    gut = [2.0, 3.0, 4.0, 5.0, 6.0]
    pp = [3.0, 3.5, 4.5, 7.0, 9.0]
    rows = [row("gut", k, t) for k, t in enumerate(gut)]
    rows += [row("greedy-pp", k, t) for k, t in enumerate(pp)]
    rows.append(row("greedy-pp", 9, 0.0, captured=False))  # no gut partner: not paired
    (c,) = paired_comparisons(rows)
    assert (c.reference, c.other, c.pairs, c.wins, c.losses) == ("gut", "greedy-pp", 5, 5, 0)
    assert c.mean_difference == pytest.approx(-1.4)
    diffs = [a - b for a, b in zip(gut, pp, strict=True)]
    assert c.p_value == pytest.approx(stats.wilcoxon(diffs).pvalue)


def test_resume_onto_another_builds_columns_is_refused_before_any_episode(tmp_path, monkeypatch):
    import csv

    import experiments.multi_sweep as multi_sweep

    with LocalBackend(1) as backend:
        run_multi_sweep(TINY, tmp_path, backend=backend, progress=False)
        path = tmp_path / RESULTS_FILE
        with path.open(newline="") as handle:  # a build whose rows lacked one column
            rows = list(csv.reader(handle))
        drop = rows[0].index("tracking_failures")
        with path.open("w", newline="") as handle:
            csv.writer(handle, lineterminator="\n").writerows(
                [r[:drop] + r[drop + 1 :] for r in rows[:2]]
            )
        before = path.read_bytes()

        def never(spec):
            raise AssertionError("an episode ran before the layout was checked")

        monkeypatch.setattr(multi_sweep, "run_multi_spec", never)
        with pytest.raises(ResultsExistError, match="columns of another gutopt build"):
            run_multi_sweep(TINY, tmp_path, backend=backend, resume=True, progress=False)
    assert path.read_bytes() == before

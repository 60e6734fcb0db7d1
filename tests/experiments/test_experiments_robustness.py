"""The robustness study: variants, common random numbers, end to end, resume, Dask."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

import gutopt
from experiments import SweepConfig, load_results
from experiments.cli import main
from experiments.platform_info import platform_record
from experiments.robustness import ROBUSTNESS, RobustnessConfig
from experiments.robustness_run import GAME_EPISODES_FILE, PLAN_FILE, run_robustness
from experiments.runner import ResultsExistError
from tests.experiments._grid import deterministic
from tests.experiments._lock import lock_held_elsewhere

#: 2 variants (paper, rule-mean) x 2 team sizes x 2 ratios x 4 methods x 2 trials = 64.
TINY_STUDY = RobustnessConfig(
    team_sizes=(1, 3),
    speed_ratios=(0.8, 1.5),
    methods=("cb", "pp", "gut", "voronoi"),
    trials=2,
    max_steps=120,
    tracking="proportional",
    evaders=("switching",),
    capture_distances=(0.3,),
    authors=False,
    base_seed=5,
)
TINY_STUDY_ARGS = [
    "robustness",
    "--pursuers",
    "1",
    "3",
    "--ratios",
    "0.8",
    "1.5",
    "--methods",
    "cb",
    "pp",
    "gut",
    "voronoi",
    "--trials",
    "2",
    "--max-steps",
    "120",
    "--tracking",
    "proportional",
    "--evaders",
    "switching",
    "--capture-distances",
    "0.3",
    "--no-authors",
    "--seed",
    "5",
    "--jobs",
    "1",
    "--no-progress",
]


def test_default_variants_vary_one_factor_at_a_time_around_the_paper():
    names = [v.name for v in ROBUSTNESS.variants]
    assert names == [
        "paper",
        "rule-mean",
        "evader-escape-dir",
        "evader-authors-wp",
        "distance-0.2",
        "authors",
    ]
    overrides = {v.name: dict(v.overrides) for v in ROBUSTNESS.variants}
    assert overrides["paper"] == {}  # exactly the `paper` command's episodes
    assert overrides["rule-mean"] == {"capture_rule": "mean"}
    assert overrides["evader-escape-dir"] == {"evader": "escape+change_direction"}
    assert overrides["distance-0.2"] == {"capture_distance": 0.2}
    assert overrides["authors"] == {
        "evader": "authors-waypoint",
        "evader_speed": 0.1,
        "capture_rule": "mean",
        "capture_distance": 0.33,
    }
    assert ROBUSTNESS.methods == ("cb", "pp", "gut", "voronoi", "gut-greedy", "gut-maximin-pure")
    assert ROBUSTNESS.n_episodes == 6 * 9 * 6 * ROBUSTNESS.trials
    factorial = ROBUSTNESS.with_changes(factorial=True)
    assert len(factorial.variants) == 2 * 3 * 2 + 1
    assert len({v.name for v in factorial.variants}) == 13
    # the paper variant is the paper sweep's episodes: same keys, same seeds
    paper = SweepConfig(methods=ROBUSTNESS.methods, trials=ROBUSTNESS.trials)
    assert [s.key for s in ROBUSTNESS.centre[1].specs()] == [s.key for s in paper.specs()]


def test_common_random_numbers_across_methods_and_variants():
    seeds: dict[tuple[int, float, int], set[int]] = {}
    for _, sweep in ROBUSTNESS.sweeps:
        for spec in sweep.specs():
            c = spec.config
            seeds.setdefault((c.n_pursuers, c.speed_ratio, spec.trial), set()).add(c.seed)
    assert all(len(s) == 1 for s in seeds.values())


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"capture_rules": ("all", "median")}, "capture_rules"),
        ({"evaders": ("ghost",)}, "evaders"),
        ({"capture_distances": (0.3, 0.0)}, r"capture_distances must be a number > 0 \(m\), got 0"),
        ({"capture_distances": (0.3, 4.0)}, "arena's diagonal"),
        ({"capture_distances": (0.3, 0.3)}, "does not repeat a value, got"),
        ({"methods": ("gut", "bogus")}, "methods must be one of"),
        ({"alpha": 0.0}, "alpha"),
        ({"margin": -0.1}, "margin"),
        ({"game_trials": -1}, "game_trials"),
        ({"trials": 0}, "trials"),
    ],
)
def test_bad_studies_raise(changes, match):
    with pytest.raises(ValueError, match=match):
        ROBUSTNESS.with_changes(**changes)


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("study")
    assert main([*TINY_STUDY_ARGS, "--out", str(out)]) == 0
    return out


def test_the_study_writes_every_table(study_dir):
    for name in ("claims.md", "claims.csv", "claim_verdicts.csv", "games.md", "games.csv"):
        assert (study_dir / name).stat().st_size > 0
    plan = json.loads((study_dir / PLAN_FILE).read_text())
    assert set(plan["robustness"]["variants"]) == {"paper", "rule-mean"}
    assert plan["platforms"] == [platform_record()]
    # the game rows have the columns a resume checks them against
    from experiments.game_stats import GAME_EPISODE_COLUMNS

    header = (study_dir / GAME_EPISODES_FILE).read_text().splitlines()[0].split(",")
    assert header == list(GAME_EPISODE_COLUMNS)
    for variant, sweep in TINY_STUDY.sweeps:
        rows = load_results(study_dir / variant.name)
        assert {r["episode_key"] for r in rows} == {s.key for s in sweep.specs()}
        assert (study_dir / variant.name / "summary.md").exists()
    with open(study_dir / "claims.csv", newline="") as handle:
        tests = list(csv.DictReader(handle))
    assert {t["variant"] for t in tests} == {"paper", "rule-mean"}
    # 1v1 and 3v1 at 0.8 and 1.5: e.g. "3v1 0.8: GUT < CB" is tested, 5v1 claims are not
    assert any(t["hypothesis"] == "3v1 0.8: GUT < CB" for t in tests)
    assert not any(t["n_pursuers"] == "5" for t in tests)
    assert {t["verdict"] for t in tests} <= {"held", "not held", "not significant"}
    with open(study_dir / "games.csv", newline="") as handle:
        games = list(csv.DictReader(handle))
    assert [g["n_pursuers"] for g in games] == ["1", "1", "3", "3", "0"]
    assert int(games[-1]["episodes"]) == 2 * 2 * 2
    assert all(int(g["decisions"]) >= 1 for g in games)
    text = (study_dir / "claims.md").read_text()
    assert "| claim | paper | rule-mean |" in text


def test_a_second_run_needs_resume_and_resume_runs_nothing(study_dir, capsys):
    assert main([*TINY_STUDY_ARGS, "--out", str(study_dir)]) == 2
    assert "pass --resume" in capsys.readouterr().err
    assert main([*TINY_STUDY_ARGS, "--out", str(study_dir), "--resume"]) == 0
    assert "(0 run now, 64 already there; 0 GUT episodes re-run" in capsys.readouterr().out


def test_an_interrupted_study_resumes_to_the_same_rows(study_dir, tmp_path):
    reference = {
        v.name: deterministic(load_results(study_dir / v.name)) for v in TINY_STUDY.variants
    }
    out = tmp_path / "cut"
    for variant in TINY_STUDY.variants:  # as if killed: rows lost, a partial last line
        (out / variant.name).mkdir(parents=True)
        lines = (study_dir / variant.name / "results.csv").read_bytes().splitlines(keepends=True)
        keep = lines[: 1 + 20] if variant.name == "paper" else lines[:1]
        (out / variant.name / "results.csv").write_bytes(b"".join(keep) + b"0123,abc")
    games = (study_dir / GAME_EPISODES_FILE).read_bytes().splitlines(keepends=True)
    (out / GAME_EPISODES_FILE).write_bytes(b"".join(games[:3]))
    with pytest.raises(ResultsExistError):
        run_robustness(TINY_STUDY, out, progress=False)
    from experiments import LocalBackend

    with LocalBackend(1) as backend:
        run = run_robustness(TINY_STUDY, out, backend=backend, resume=True, progress=False)
    assert (run.completed, run.skipped, run.game_episodes) == (64 - 20, 20, 8 - 2)
    for name, rows in reference.items():
        assert deterministic(load_results(out / name)) == rows
    assert (out / "claims.csv").read_text() == (study_dir / "claims.csv").read_text()


def test_dask_backend_gives_the_same_study(study_dir, tmp_path):
    pytest.importorskip("distributed", reason="dask.distributed is an optional dependency")
    from experiments import DaskBackend

    config = TINY_STUDY.with_changes(capture_rules=("all",), game_trials=1)
    with DaskBackend(n_workers=1, processes=False) as backend:
        run_robustness(config, tmp_path, backend=backend, progress=False)
    assert deterministic(load_results(tmp_path / "paper")) == deterministic(
        load_results(study_dir / "paper")
    )


def test_a_second_writer_is_refused_while_a_study_runs(tmp_path, capsys):
    with lock_held_elsewhere(tmp_path) as pid:
        assert main([*TINY_STUDY_ARGS, "--out", str(tmp_path)]) == 2
        assert f"is in use by process {pid}" in capsys.readouterr().err
        assert not (tmp_path / PLAN_FILE).exists()


def test_a_game_statistics_file_of_another_layout_is_refused_before_anything_runs(tmp_path, capsys):
    # An older build's game-episodes.csv (one count fewer): the study refuses to resume into
    # it before any variant's episode runs, rather than failing at its first game row.
    from experiments.game_stats import GAME_EPISODE_COLUMNS

    old = [c for c in GAME_EPISODE_COLUMNS if c != "maximin_differs"]
    row = ["k", gutopt.__version__, "3", "0.8", "1", "1"] + ["0"] * (len(old) - 6)
    text = ",".join(old) + "\n" + ",".join(row) + "\n"
    (tmp_path / GAME_EPISODES_FILE).write_text(text)
    assert main([*TINY_STUDY_ARGS, "--out", str(tmp_path), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "columns of another gutopt build" in err and "'maximin_differs'" in err
    assert "miss []" in err  # this build's rows would add the column, not miss one
    assert (tmp_path / GAME_EPISODES_FILE).read_text() == text  # untouched
    assert not any(p.is_dir() for p in tmp_path.iterdir())  # no variant ran

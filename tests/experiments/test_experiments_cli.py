"""Command-line validation: bad arguments give a clear message and exit code 2."""

from __future__ import annotations

import pytest

from experiments.cli import build_parser, main, sweep_from_args


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "--method", "xx"], "invalid choice: 'xx'"),
        (["paper", "--methods", "gut", "bogus"], "invalid choice: 'bogus'"),
        (["run", "--ratio", "0"], "argument --ratio: must be a number > 0, got '0'"),
        (["run", "--ratio", "-1.5"], "must be a number > 0, got '-1.5'"),
        (["run", "--ratio", "nan"], "must be a number > 0, got 'nan'"),
        (["run", "--ratio", "fast"], "must be a number > 0, got 'fast'"),
        (["paper", "--ratios", "0.8", "-1"], "argument --ratios: must be a number > 0, got '-1'"),
        (["run", "--pursuers", "0"], "argument --pursuers: must be an integer >= 1, got '0'"),
        (["paper", "--pursuers", "-3"], "must be an integer >= 1, got '-3'"),
        (["paper", "--trials", "0"], "argument --trials: must be an integer >= 1"),
        (["paper", "--jobs", "0"], "argument --jobs/-j: must be an integer >= 1"),
        (["paper", "--backend", "slurm"], "invalid choice: 'slurm'"),
        (["paper", "--tracking", "pid"], "invalid choice: 'pid'"),
        (["run", "--ratio", "2.0", "--dry-run"], "at most the robots' 0.2 m/s"),
        (["run", "--pursuers", "2", "--dry-run"], "initial_poses='random'"),
        (["paper", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask"),
        (["run", "--capture-rule", "median"], "invalid choice: 'median'"),
        (["run", "--evader", "ghost"], "invalid choice: 'ghost'"),
        (["paper", "--scenario", "movie"], "invalid choice: 'movie'"),
        (["run", "--capture-distance", "0"], "must be a number > 0, got '0'"),
        (["paper", "--capture-distance", "-0.3"], "must be a number > 0"),
        (["run", "--capture-distance", "4", "--dry-run"], "at most the arena's diagonal"),
        (["robustness", "--methods", "gut", "xx"], "invalid choice: 'xx'"),
        (["robustness", "--capture-rules", "all", "median"], "invalid choice: 'median'"),
        (["robustness", "--evaders", "ghost"], "invalid choice: 'ghost'"),
        (["robustness", "--capture-distances", "0.3", "0"], "must be a number > 0"),
        (["robustness", "--capture-distances", "0.3", "4"], "at most the arena's diagonal"),
        (["robustness", "--capture-distances", "0.3", "0.3"], "does not repeat a value"),
        (["robustness", "--alpha", "1.5"], "alpha must be a number in (0, 1), got 1.5"),
        (["robustness", "--margin", "nan"], "margin must be a number > 0 (fraction of the mean)"),
        (["robustness", "--pursuers", "2"], "initial_poses='random'"),
        (["robustness", "--trials", "0"], "must be an integer >= 1"),
        (["robustness", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask"),
        (["nonsense"], "invalid choice: 'nonsense'"),
        ([], "required: COMMAND"),
    ],
)
def test_bad_arguments_exit_2_with_a_message(argv, message, capsys, tmp_path):
    if argv and argv[0] in ("run", "paper", "robustness"):
        argv = [*argv, "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_report_and_plot_of_a_missing_directory_exit_2(tmp_path, capsys):
    assert main(["report", str(tmp_path / "nothing")]) == 2
    assert "no results.csv" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    assert main(["report", str(tmp_path), "--confidence", "1.5"]) == 2


def test_help_exits_0(capsys):
    assert main(["paper", "--help"]) == 0
    assert "--resume" in capsys.readouterr().out


def test_quick_and_overrides_build_the_expected_sweep():
    parser = build_parser()
    quick = sweep_from_args(parser.parse_args(["paper", "--quick", "--tracking", "proportional"]))
    assert (
        quick.speed_ratios == (0.8, 1.5) and quick.trials == 2 and quick.tracking == "proportional"
    )
    custom = sweep_from_args(
        parser.parse_args(
            [
                "paper",
                "--pursuers",
                "2",
                "4",
                "--ratios",
                "1.2",
                "--methods",
                "gut",
                "pp",
                "--initial-poses",
                "random",
                "--evader",
                "waypoint",
                "--seed",
                "9",
                "--max-steps",
                "99",
            ]
        )
    )
    assert custom.team_sizes == (2, 4) and custom.methods == ("gut", "pp")
    assert dict(custom.overrides) == {"initial_poses": "random", "evader": "waypoint"}
    assert (custom.base_seed, custom.max_steps, custom.tracking) == (9, 99, "mpc")
    run = sweep_from_args(
        parser.parse_args(
            ["run", "--pursuers", "5", "--ratio", "0.8", "--method", "cb", "--trials", "4"]
        )
    )
    assert (run.team_sizes, run.speed_ratios, run.methods, run.trials) == ((5,), (0.8,), ("cb",), 4)


def test_dry_run_prints_the_plan(capsys, tmp_path):
    assert main(["paper", "--dry-run", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "360 episodes" in out and "4 methods" in out and "360 to run" in out


def test_scenario_presets_and_explicit_options():
    parser = build_parser()
    authors = sweep_from_args(parser.parse_args(["paper", "--scenario", "authors"]))
    assert dict(authors.overrides) == {
        "evader": "authors-waypoint",
        "evader_speed": 0.1,
        "capture_rule": "mean",
        "capture_distance": 0.33,
    }
    assert authors.methods == ("cb", "pp", "gut", "voronoi")
    config = authors.specs()[0].config
    assert (config.evader, config.evader_speed, config.capture_rule) == (
        "authors-waypoint",
        0.1,
        "mean",
    )
    every = sweep_from_args(
        parser.parse_args(
            ["run", "--scenario", "authors", "--capture-rule", "all", "--capture-distance", "0.3"]
        )
    )
    assert dict(every.overrides)["capture_rule"] == "all"
    assert dict(every.overrides)["capture_distance"] == 0.3
    assert dict(every.overrides)["evader"] == "authors-waypoint"
    assert sweep_from_args(parser.parse_args(["paper"])).overrides == ()
    voronoi = sweep_from_args(parser.parse_args(["run", "--method", "voronoi"]))
    assert voronoi.methods == ("voronoi",)


def test_robustness_dry_run_prints_the_plan(capsys, tmp_path):
    assert main(["robustness", "--dry-run", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("972 episodes in 6 variants, 27 GUT episodes re-run")
    assert "  distance-0.2: 162 episodes, 0 done" in out
    assert main(["robustness", "--dry-run", "--factorial", "--quick", "--out", str(tmp_path)]) == 0
    assert capsys.readouterr().out.startswith("1404 episodes in 13 variants")
    assert not any(tmp_path.iterdir())

"""The MPC's solve scheme (``mpc_real_time``) from the command line to the rows and back."""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace

import pytest

from experiments import SweepConfig
from experiments.cli import build_parser, sweep_from_args
from experiments.multi_cli import sweep_from_args as multi_from_args
from experiments.multi_sweep import multi_config_from_row, multi_key
from experiments.robustness import RobustnessConfig
from experiments.robustness_cli import config_from_args
from experiments.sweep import LEGACY_FIELDS, config_from_row, episode_key
from experiments.worker import _SHARED, batches, run_specs
from gutopt.control import MPCTracker
from gutopt.episode import EpisodeBatch, EpisodeConfig
from gutopt.episode.factory import make_tracker
from gutopt.multi import MultiConfig


def old_key(data: dict[str, object]) -> str:
    """The key formula of the versions before ``mpc_real_time`` existed."""
    data = {k: v for k, v in data.items() if k not in ("record_trajectory", "mpc_real_time")}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def test_converged_episodes_keep_their_old_keys_and_rti_episodes_get_new_ones():
    assert LEGACY_FIELDS == {"mpc_real_time": False}
    rti = EpisodeConfig(n_pursuers=5, seed=7)
    converged = replace(rti, mpc_real_time=False)
    assert rti.mpc_real_time is True  # the default
    assert episode_key(converged) == old_key(converged.as_dict())
    assert episode_key(rti) != episode_key(converged)
    multi = MultiConfig(n_pursuers=6, n_evaders=2, seed=3)
    assert multi_key(replace(multi, mpc_real_time=False)) == old_key(multi.as_dict())
    assert multi_key(multi) != old_key(multi.as_dict())


def test_rows_without_the_column_were_run_converged():
    config = EpisodeConfig(n_pursuers=3, seed=4, max_steps=50)
    row = {k: str(v) for k, v in config.as_dict().items()}
    assert config_from_row(row) == config
    del row["mpc_real_time"]
    assert config_from_row(row) == replace(config, mpc_real_time=False)
    row["mpc_real_time"] = "maybe"
    with pytest.raises(ValueError, match="mpc_real_time"):
        config_from_row(row)
    multi = MultiConfig(n_pursuers=4, n_evaders=2, seed=1)
    multi_row = {k: str(v) for k, v in multi.as_dict().items() if k != "mpc_real_time"}
    assert multi_config_from_row(multi_row) == replace(multi, mpc_real_time=False)


def test_bad_scheme_values_name_the_field():
    for bad in ("yes", 1, None):
        with pytest.raises(ValueError, match="mpc_real_time"):
            EpisodeConfig(mpc_real_time=bad)
        with pytest.raises(ValueError, match="mpc_real_time"):
            MultiConfig(n_pursuers=3, n_evaders=1, mpc_real_time=bad)
    with pytest.raises(ValueError, match="mpc_real_time"):
        RobustnessConfig(trials=1, mpc_real_time="no")


def test_every_command_reads_mpc_scheme():
    parser = build_parser()
    default = sweep_from_args(parser.parse_args(["paper", "--quick"]))
    assert all(s.config.mpc_real_time for s in default.specs())
    assert "mpc_real_time" not in dict(default.overrides)  # default runs keep their keys
    for command in (["paper", "--quick"], ["run", "--pursuers", "3"]):
        sweep = sweep_from_args(parser.parse_args([*command, "--mpc-scheme", "converged"]))
        assert not any(s.config.mpc_real_time for s in sweep.specs())
        explicit = sweep_from_args(parser.parse_args([*command, "--mpc-scheme", "rti"]))
        assert all(s.config.mpc_real_time for s in explicit.specs())
    multi = multi_from_args(parser.parse_args(["multi", "--quick", "--mpc-scheme", "converged"]))
    assert not any(s.config.mpc_real_time for s in multi.specs())
    multi_default = multi_from_args(parser.parse_args(["multi"]))
    assert all(s.config.mpc_real_time for s in multi_default.specs())
    study = config_from_args(parser.parse_args(["robustness", "--mpc-scheme", "converged"]))
    assert not study.mpc_real_time and study.as_dict()["mpc_real_time"] is False
    for _, sweep in study.sweeps:
        assert not any(s.config.mpc_real_time for s in sweep.specs())
    centre = config_from_args(parser.parse_args(["robustness"]))
    assert centre.mpc_real_time and all(
        "mpc_real_time" not in dict(sweep.overrides) for _, sweep in centre.sweeps
    )
    with pytest.raises(SystemExit):
        parser.parse_args(["paper", "--mpc-scheme", "fast"])


def test_episodes_of_two_schemes_never_share_a_solver():
    configs = [
        EpisodeConfig(n_pursuers=3, seed=1, max_steps=20),
        EpisodeConfig(n_pursuers=3, seed=1, max_steps=20, mpc_real_time=False),
    ]
    assert make_tracker(configs[0]).real_time and not make_tracker(configs[1]).real_time
    with pytest.raises(ValueError, match="mpc_real_time"):
        EpisodeBatch(configs)
    with pytest.raises(ValueError, match="mpc_real_time"):
        EpisodeBatch(configs[1:], tracker=MPCTracker(horizon=10))
    # A sweep of both schemes: one batch (and one shared tracker) per scheme, the rows as
    # each scheme's episodes give them alone.
    sweep = SweepConfig(team_sizes=(3,), speed_ratios=(1.05,), methods=("gut",), trials=2)
    specs = [
        *replace(sweep, max_steps=30).specs(),
        *replace(sweep, max_steps=30, overrides=(("mpc_real_time", False),)).specs(),
    ]
    groups = batches(specs)
    assert [[s.config.mpc_real_time for s in g] for g in groups] == [[True, True], [False, False]]
    rows = [row for group in groups for row in run_specs(list(group))]
    assert [row["mpc_real_time"] for row in rows] == [True, True, False, False]
    assert {key[1] for key in _SHARED} >= {True, False}
    assert all(tracker.real_time == key[1] for key, tracker in _SHARED.items())
    for spec, row in zip(specs, rows, strict=True):
        alone = EpisodeBatch([spec.config]).run()[0]
        assert row["steps"] == alone.steps
        assert row["final_max_distance"] == max(alone.final_distances)


def test_a_converged_resume_into_a_directory_without_the_column_keeps_its_layout(tmp_path):
    from experiments import LocalBackend, load_results, run_sweep
    from experiments.runner import ResultsExistError
    from experiments.store import RESULTS_FILE

    converged = SweepConfig(
        team_sizes=(3,),
        speed_ratios=(1.05,),
        methods=("pp",),
        trials=1,
        max_steps=40,
        overrides=(("mpc_real_time", False),),
    )
    with LocalBackend(1) as backend:
        run_sweep(converged, tmp_path / "fresh", backend=backend, progress=False)
        run_sweep(
            replace(converged, trials=2),
            tmp_path / "fresh",
            backend=backend,
            progress=False,
            resume=True,
        )
        # An older version's file: the same rows without the column (and the same keys).
        path = tmp_path / "old" / RESULTS_FILE
        path.parent.mkdir()
        lines = (tmp_path / "fresh" / RESULTS_FILE).read_text().splitlines(keepends=True)
        header = lines[0].rstrip("\n").split(",")
        index = header.index("mpc_real_time")
        strip = [
            ",".join(x for i, x in enumerate(line.rstrip("\n").split(",")) if i != index)
            for line in lines[:2]
        ]  # the first row only; its values hold no commas
        path.write_text("\n".join(strip) + "\n")
        with pytest.raises(ResultsExistError, match="mpc_real_time"):
            run_sweep(
                replace(converged, trials=2, overrides=()),
                tmp_path / "old",
                backend=backend,
                progress=False,
                resume=True,
            )
        summary = run_sweep(
            replace(converged, trials=2),
            tmp_path / "old",
            backend=backend,
            progress=False,
            resume=True,
        )
    assert (summary.skipped, summary.completed) == (1, 1)
    assert "mpc_real_time" not in path.read_text().splitlines()[0].split(",")
    old, fresh = load_results(tmp_path / "old"), load_results(tmp_path / "fresh")
    for a, b in zip(old, fresh, strict=True):
        assert a["episode_key"] == b["episode_key"] and a["steps"] == b["steps"]
        assert a["final_distances"] == b["final_distances"]
        assert config_from_row(a) == config_from_row(b)
        assert config_from_row(a).mpc_real_time is False


def test_tuning_reads_the_scheme_and_old_studies_resume_converged():
    from experiments.tune import TuneConfig
    from experiments.tune_cli import config_from_args as tune_from_args

    rti, converged = TuneConfig(), TuneConfig(mpc_real_time=False)
    assert all(s.config.mpc_real_time for s in rti.sweep(1).specs())
    assert not any(s.config.mpc_real_time for s in converged.sweep(1).specs())
    # A study written before the field held these settings: it resumes converged only.
    before = {k: v for k, v in rti.objective_settings().items() if k != "mpc_real_time"}
    assert converged.objective_settings() == before != rti.objective_settings()
    parser = build_parser()
    assert not tune_from_args(
        parser.parse_args(["tune", "--mpc-scheme", "converged"])
    ).mpc_real_time
    assert tune_from_args(parser.parse_args(["tune"])).mpc_real_time
    with pytest.raises(ValueError, match="mpc_real_time"):
        TuneConfig(mpc_real_time="no")


def test_a_row_without_decision_failures_fits_an_older_header_and_one_with_them_does_not():
    from experiments.sweep import LEGACY_COLUMNS, in_layout

    assert LEGACY_COLUMNS == {"mpc_real_time": False, "decision_failures": 0}
    row = {"episode_key": "k", "mpc_real_time": False, "steps": 3, "decision_failures": 0}
    older = ["episode_key", "steps"]  # written before both columns existed
    assert in_layout(row, older) == {"episode_key": "k", "steps": 3}
    assert in_layout(row, list(row)) == row  # this build's file: unchanged
    failed = dict(row, decision_failures=2)  # the older layout cannot say this
    assert in_layout(failed, older) == {"episode_key": "k", "steps": 3, "decision_failures": 2}


def test_an_older_file_without_decision_failures_resumes_until_an_episode_has_one(
    tmp_path, monkeypatch
):
    from experiments import LocalBackend, run_sweep
    from experiments.store import RESULTS_FILE, ResultsError, ResultStore
    from gutopt.control import GUTPursuit
    from gutopt.games import SolverError

    sweep = SweepConfig(
        team_sizes=(3,),
        speed_ratios=(1.05,),
        methods=("gut",),
        trials=1,
        max_steps=40,
        tracking="proportional",
    )
    decide = GUTPursuit._decide

    def fails_after_the_first(self, state):  # (the one-step header probe still fits)
        if state.time > 0.5:
            raise SolverError("HiGHS status kError")
        return decide(self, state)

    with LocalBackend(1) as backend:  # (in this process: the patch below reaches it)
        run_sweep(sweep, tmp_path / "fresh", backend=backend, progress=False)
        lines = (tmp_path / "fresh" / RESULTS_FILE).read_text().splitlines()
        index = lines[0].split(",").index("decision_failures")
        assert lines[1].split(",")[index] == "0"
        old = tmp_path / "old" / RESULTS_FILE  # an older build's file: no such column
        old.parent.mkdir()
        old.write_text(
            "".join(
                ",".join(x for i, x in enumerate(line.split(",")) if i != index) + "\n"
                for line in lines
            )
        )
        more = replace(sweep, trials=2)
        with monkeypatch.context() as patch:
            patch.setattr(GUTPursuit, "_decide", fails_after_the_first)
            with pytest.raises(ResultsError, match="decision_failures") as caught:
                run_sweep(more, tmp_path / "old", backend=backend, progress=False, resume=True)
        assert "new results directory" in str(caught.value)
        assert len(ResultStore(old, writable=False)) == 1  # the file as it was
        summary = run_sweep(more, tmp_path / "old", backend=backend, progress=False, resume=True)
    assert summary.completed == 1  # without failures the episode fits the older layout
    header = old.read_text().splitlines()[0].split(",")
    assert "decision_failures" not in header and len(ResultStore(old, writable=False)) == 2

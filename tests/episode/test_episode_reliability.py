"""A failing decision, tracker or filter never ends an episode; bad configurations are named."""

from __future__ import annotations

import dataclasses
import json
import re

import highspy
import numpy as np
import pytest

from gutopt import EpisodeConfig, run_episode
from gutopt.control import CBPursuit, DecisionFallback, GUTPursuit
from gutopt.episode import PursuitEpisode
from gutopt.games import zero_sum
from gutopt.pursuit import PursuitState
from gutopt.scenarios import Scenario, default_scenario


def _highs_fails(monkeypatch):
    """Every HiGHS run from now on returns an error status (HighsStatus.kError).

    The 2x2 games' closed form is switched off too, so that every game needs HiGHS.
    """
    monkeypatch.setattr(highspy.Highs, "run", lambda self: highspy.HighsStatus.kError)
    monkeypatch.setattr(zero_sum, "solve_2x2", lambda A: None)


def test_a_decision_that_fails_keeps_the_decision_in_force(monkeypatch):
    config = EpisodeConfig(n_pursuers=3, method="gut", tracking="proportional", max_steps=400)
    episode = PursuitEpisode(config)
    while episode.arena.time < 2.5:  # decisions at 0, 1 and 2 s
        episode.step()
    kept = episode.controller.current
    with monkeypatch.context() as patch:
        _highs_fails(patch)
        while episode.arena.time < 5.5:  # the decisions at 3, 4 and 5 s fail
            episode.step()
    result = episode.run()
    failures = result.decision_failures
    period = 31 * 0.033  # a decision at the first step at least 1 s after the last one
    times = [d.time for d in result.decisions]
    np.testing.assert_allclose(times[:3], [0.0, period, 2 * period])
    np.testing.assert_allclose([f.time for f in failures], [3 * period, 4 * period, 5 * period])
    assert all(f.fallback is DecisionFallback.KEPT for f in failures)
    assert all(f.kept == (kept.formation, kept.tactic) for f in failures)
    assert all("status" in f.error for f in failures)
    assert times[3] == pytest.approx(6 * period)  # the tree is used again
    assert result.steps > 170 and result.collisions == 0


def test_before_any_decision_the_pursuers_follow_the_cb_baseline(monkeypatch):
    sc = default_scenario(3)
    state = PursuitState(sc.pursuers, sc.evader, np.array([0.1, 0.0]), 0.126, 0.12, time=0.0)
    gut = GUTPursuit()
    with monkeypatch.context() as patch:
        _highs_fails(patch)
        command = gut.command(state)
    assert command.formation is None and gut.current is None
    assert [f.fallback for f in gut.failures] == [DecisionFallback.CB_BASELINE]
    assert gut.failures[0].kept is None
    np.testing.assert_array_equal(command.references, CBPursuit().command(state).references)
    later = dataclasses.replace(state, time=1.0)
    assert gut.command(later).formation in ("circle", "semicircle")  # HiGHS works again


def test_a_whole_episode_with_a_broken_decision_layer_still_runs(monkeypatch):
    _highs_fails(monkeypatch)
    config = EpisodeConfig(n_pursuers=3, method="gut", tracking="proportional", max_steps=120)
    result = run_episode(config)
    assert result.steps == 120 and not result.decisions
    assert len(result.decision_failures) == 4  # at 0, 1, 2 and 3 s
    assert result.summary()["n_decisions"] == 0
    assert result.summary()["decision_failures"] == 4  # a results.csv column, as in multi


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speed_ratio": "1.05"}, "speed_ratio must be a number > 0 (Vp/Ve), got '1.05'"),
        ({"evader_speed": None}, "evader_speed must be a number > 0 (m/s), got None"),
        ({"velocity_time_constant": None}, "velocity_time_constant must be a number >= 0 (s)"),
        ({"decision_period": True}, "decision_period must be a number >= 0.033 (s), got True"),
        ({"method": np.array(["gut"])}, "method must be one of"),
        ({"method": np.array(["gut", "cb"])}, "method must be one of"),
        ({"record_trajectory": "yes"}, "record_trajectory must be True or False"),
        ({"record_trajectory": 1}, "record_trajectory must be True or False"),
        ({"seed": 3.0}, "seed must be an integer"),
        ({"n_pursuers": "3"}, "n_pursuers must be an integer"),
    ],
)
def test_bad_configurations_name_the_field(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        EpisodeConfig(**kwargs)


def test_numpy_scalars_are_accepted_and_normalised():
    config = EpisodeConfig(
        n_pursuers=np.int64(3),
        seed=np.int64(3),
        max_steps=np.int32(50),
        speed_ratio=np.float64(1.05),
        record_trajectory=np.bool_(False),
    )
    plain = EpisodeConfig(n_pursuers=3, seed=3, max_steps=50, speed_ratio=1.05)
    assert config == plain and hash(config) == hash(plain)
    assert type(config.seed) is int and type(config.speed_ratio) is float
    assert json.loads(json.dumps(config.as_dict())) == plain.as_dict()
    assert type(config.record_trajectory) is bool
    a = run_episode(dataclasses.replace(config, tracking="proportional"))
    b = run_episode(dataclasses.replace(plain, tracking="proportional"))
    assert a.summary() | {"wall_time": 0} == b.summary() | {"wall_time": 0}


POSES = "a finite array of shape (3, N), N >= 1"


@pytest.mark.parametrize(
    ("pursuers", "evader", "message"),
    [
        (np.zeros((2, 3)), np.zeros(3), f"pursuers must be {POSES}, got shape (2, 3)"),
        (np.zeros((3, 3)), np.zeros(2), "evader must be a finite array of shape (3,), got shape"),
        ([[0.0, 0.0, 0.0]], [0.0, 0.0, 0.0], f"pursuers must be {POSES}, got shape (1, 3)"),
        (np.zeros((3, 0)), np.zeros(3), f"pursuers must be {POSES}, got shape (3, 0)"),
        (np.full((3, 3), np.nan), np.zeros(3), f"pursuers must be {POSES}, got [[nan, nan, nan]"),
        ("abc", np.zeros(3), f"pursuers must be {POSES}, got 'abc'"),
    ],
)
def test_a_wrongly_shaped_scenario_is_named(pursuers, evader, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        Scenario(pursuers, evader)


def test_components_missing_a_protocol_member_are_refused_by_name():
    class NoFailures:  # a tracker written before Tracker declared last_failures
        name = "mine"

        def reset(self):
            pass

        def track(self, poses, references, max_speed):
            return np.zeros((2, poses.shape[1]))

    config = EpisodeConfig(tracking="proportional")
    with pytest.raises(ValueError, match=r"tracker must .* without \['last_failures'\]"):
        PursuitEpisode(config, tracker=NoFailures())
    NoFailures.last_failures = 0
    assert PursuitEpisode(config, tracker=NoFailures()).step() is False

    class Memoryless:  # a controller without the decision logs
        name = "mine"

        def reset(self):
            pass

        def command(self, state):
            return CBPursuit().command(state)

    with pytest.raises(ValueError, match=r"controller must .* without \['decisions', 'failures'\]"):
        PursuitEpisode(config, controller=Memoryless())


def test_the_episode_checks_its_config_and_scenario_types():
    with pytest.raises(ValueError, match="config must be an EpisodeConfig"):
        PursuitEpisode({"n_pursuers": 3})
    with pytest.raises(ValueError, match=r"scenario must be a gutopt\.scenarios\.Scenario"):
        PursuitEpisode(EpisodeConfig(), scenario=np.zeros((3, 4)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"pursuer_speed": None}, "pursuer_speed must be a number in (0, 0.2] (m/s), got None"),
        ({"pursuer_speed": "0.1"}, "pursuer_speed must be a number in (0, 0.2] (m/s), got '0.1'"),
        ({"time": None}, "time must be a number >= 0 (s), got None"),
        ({"time": "0"}, "time must be a number >= 0 (s), got '0'"),
    ],
)
def test_pursuit_state_names_bad_scalars(kwargs, message):
    sc = default_scenario(3)
    args = {"pursuer_speed": 0.126, "evader_speed": 0.12, **kwargs}
    with pytest.raises(ValueError, match=re.escape(message)):
        PursuitState(sc.pursuers, sc.evader, np.zeros(2), **args)


def test_a_5v1_episode_survives_every_layer_failing_at_once(monkeypatch):
    # Steps 30-150: HiGHS returns errors, CasADi's evaluation raises, every Cholesky
    # factorisation of the barrier's active-set certificates fails (its dense shortcut and
    # warm active set then decline every call), and OSQP claims "solved, polished,
    # residual 0" while returning the nominal (the issue's lying solver).
    import casadi as ca

    import safety.active_set
    import safety.shortcut
    from safety.backends import OSQPBackend, QPResult, QPStatus

    def failing_cholesky(a, b):
        return a, b, 1  # LAPACK's info > 0: not positive definite

    def lying_solve(self, budget=None):
        v = -np.asarray(self._q, dtype=float)
        return QPResult(
            x=v,
            y=np.zeros(self._A.shape[0]),
            status=QPStatus.SOLVED,
            iterations=1,
            primal_residual=0.0,
            polished=True,
            raw_status="ok",
        )

    real_buffer = ca.Function.buffer

    def failing_buffer(self):
        buffer, _ = real_buffer(self)

        def evaluate():
            raise ValueError("injected CasADi failure")

        return buffer, evaluate

    config = EpisodeConfig(n_pursuers=5, method="gut", max_steps=180)
    episode = PursuitEpisode(config)
    for _ in range(30):
        episode.step()
    with monkeypatch.context() as patch:
        _highs_fails(patch)
        patch.setattr(OSQPBackend, "solve", lying_solve)
        patch.setattr(safety.shortcut, "dposv", failing_cholesky)
        patch.setattr(safety.active_set, "dposv", failing_cholesky)
        patch.setattr(ca.Function, "buffer", failing_buffer)
        episode.tracker.mpc._workspaces.clear()  # rebuilt through Function.buffer
        for _ in range(120):
            episode.step()
    episode.tracker.mpc._workspaces.clear()
    result = episode.run()
    assert result.steps == 180
    assert (result.collisions, result.boundary_violations, result.actuator_violations) == (0, 0, 0)
    assert result.safety_fallbacks >= 100  # every lie was caught (daqp answered instead)
    assert result.tracking_failures >= 5 * 100
    assert len(result.decision_failures) == 4
    assert result.min_pair_distance > 0.12

"""The closed loop's MPC: compiled when it can be, interpreted otherwise, the same numbers."""

import logging
from dataclasses import replace

import numpy as np
import pytest

import gutopt.control.tracking.mpc_tracker as tracker_module
from gutopt.control import MPCTracker
from gutopt.control.tracking.mpc_tracker import tracker_settings
from gutopt.episode import EpisodeConfig, run_episode
from mpc import MPCSettings


def fingerprint(result):
    row = result.summary()
    row.pop("wall_time")
    return row, result.trajectory.tobytes()


SHORT = EpisodeConfig(n_pursuers=3, method="gut", seed=2, max_steps=80, record_trajectory=True)


def test_compiled_and_interpreted_converged_trackers_give_the_same_episode_bit_for_bit():
    cfg = replace(SHORT, mpc_real_time=False)
    compiled = MPCTracker(compiled=True, real_time=False)
    interpreted = MPCTracker(compiled=False, real_time=False)
    assert compiled.compiled and not interpreted.compiled
    assert not compiled.real_time and compiled.settings.max_iter == MPCSettings().max_iter
    assert fingerprint(run_episode(cfg, tracker=compiled)) == fingerprint(
        run_episode(cfg, tracker=interpreted)
    )


def test_the_real_time_iteration_compiled_agrees_with_the_interpreted_one():
    # One SQP step per control step. With the QP started cold the compiled solver does the
    # interpreted one's operations (the same bits); started warm (the default, compiled
    # only) the QPs are the same, their active-set paths shorter: plans agree to rounding.
    interpreted = run_episode(SHORT, tracker=MPCTracker(compiled=False))
    cold = replace(tracker_settings(10), qp_warm_start=False)
    compiled_cold = run_episode(SHORT, tracker=MPCTracker(settings=cold, compiled=True))
    assert fingerprint(compiled_cold) == fingerprint(interpreted)
    default = MPCTracker(compiled=True)
    assert default.real_time and default.settings.qp_warm_start
    warm = run_episode(SHORT, tracker=default)
    assert warm.trajectory.tobytes() != interpreted.trajectory.tobytes()  # really warm
    np.testing.assert_allclose(warm.trajectory, interpreted.trajectory, rtol=0, atol=1e-6)
    paths = [[(d.time, d.formation, d.tactic) for d in r.decisions] for r in (warm, interpreted)]
    assert paths[0] == paths[1] and len(paths[0]) >= 2


def test_the_tracker_scheme_follows_real_time_and_the_episode_config():
    rti, converged = tracker_settings(12), tracker_settings(12, real_time=False)
    assert (rti.max_iter, rti.line_search, rti.qp_warm_start) == (1, 8, True)
    assert rti == MPCSettings.real_time(horizon=12, dt=0.033, qp_warm_start=True)
    assert converged == MPCSettings(horizon=12, dt=0.033)
    assert MPCTracker(horizon=12, compiled=False).settings == replace(rti, codegen=False)
    tracker = MPCTracker(horizon=12, compiled=False, real_time=False)
    assert tracker.settings == converged and not tracker.real_time
    for bad in (1, "yes", None):
        with pytest.raises(ValueError, match="real_time"):
            MPCTracker(real_time=bad)


def test_a_failed_build_falls_back_to_the_interpreted_solver_and_says_why(monkeypatch, caplog):
    real = tracker_module.UnicycleMPC

    def no_compiler(settings):
        if settings.codegen:
            raise RuntimeError("compiling the MPC solver failed (test)")
        return real(settings)

    monkeypatch.setattr(tracker_module, "UnicycleMPC", no_compiler)
    with caplog.at_level(logging.WARNING, logger="gutopt.control.tracking"):
        tracker = MPCTracker()
    assert not tracker.compiled and "compiling the MPC solver failed" in tracker.build_error
    assert "interpreted" in caplog.text
    with pytest.raises(RuntimeError, match="compiling"):
        MPCTracker(compiled=True)


def test_without_a_compiler_the_solver_is_interpreted_and_threads_compile(monkeypatch):
    monkeypatch.setattr(tracker_module, "find_compiler", lambda: None)
    tracker = MPCTracker()
    assert not tracker.compiled and tracker.build_error is None
    monkeypatch.undo()
    # threads: one loaded copy of the compiled library per thread (mpc.threads)
    threaded = MPCTracker(settings=MPCSettings(horizon=10, dt=0.033, threads=2))
    assert threaded.compiled and threaded.settings.threads == 2
    assert MPCTracker(threads=2).settings.threads == 2  # the shorthand
    for bad in (0, 1.5, True, "2"):
        with pytest.raises(ValueError, match="threads"):
            MPCTracker(threads=bad)


def test_a_threaded_tracker_gives_the_serial_episode():
    # The whole closed loop with the MPC over two threads: every pose bit for bit.
    config = EpisodeConfig(n_pursuers=5, seed=2, max_steps=120, record_trajectory=True)
    serial = run_episode(config, tracker=MPCTracker())
    threaded = run_episode(config, tracker=MPCTracker(threads=2))
    assert threaded.trajectory.tobytes() == serial.trajectory.tobytes()
    assert threaded.tracking_failures == serial.tracking_failures
    with pytest.raises(ValueError, match="compiled"):
        MPCTracker(compiled="yes")

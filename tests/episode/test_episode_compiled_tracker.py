"""The closed loop's MPC: compiled when it can be, interpreted otherwise, the same numbers."""

import logging

import pytest

import gutopt.control.tracking.mpc_tracker as tracker_module
from gutopt.control import MPCTracker
from gutopt.episode import EpisodeConfig, run_episode
from mpc import MPCSettings


def fingerprint(result):
    row = result.summary()
    row.pop("wall_time")
    return row, result.trajectory.tobytes()


def test_compiled_and_interpreted_trackers_give_the_same_episode_bit_for_bit():
    cfg = EpisodeConfig(n_pursuers=3, method="gut", seed=2, max_steps=80, record_trajectory=True)
    compiled, interpreted = MPCTracker(compiled=True), MPCTracker(compiled=False)
    assert compiled.compiled and not interpreted.compiled
    assert fingerprint(run_episode(cfg, tracker=compiled)) == fingerprint(
        run_episode(cfg, tracker=interpreted)
    )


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

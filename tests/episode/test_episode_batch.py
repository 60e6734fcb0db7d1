"""EpisodeBatch: episodes stepped in lockstep give exactly the numbers they give alone."""

import dataclasses
import time

import numpy as np
import pytest

from gutopt.control import ProportionalTracker
from gutopt.episode import EpisodeBatch, EpisodeConfig, PursuitEpisode, run_episode


def fingerprint(result):
    """Everything an episode produces except its wall times."""
    row = result.summary()
    row.pop("wall_time")
    return (
        row,
        result.trajectory.tobytes(),
        [(d.time, d.formation, d.tactic, d.probability) for d in result.decisions],
        result.evader_modes,
        result.tracking_failures,
        result.safety_fallbacks,
    )


CONFIGS = [
    # Mixed team sizes, methods and lengths: episodes leave the batch at different steps.
    EpisodeConfig(n_pursuers=3, method="gut", seed=4, max_steps=120, record_trajectory=True),
    EpisodeConfig(n_pursuers=1, method="pp", seed=5, max_steps=70, record_trajectory=True),
    EpisodeConfig(n_pursuers=5, method="cb", seed=6, max_steps=100, record_trajectory=True),
    EpisodeConfig(
        n_pursuers=3,
        method="gut",
        tracking="proportional",
        seed=7,
        max_steps=90,
        record_trajectory=True,
    ),
]


def test_a_batch_gives_each_episode_its_solo_numbers_bit_for_bit():
    alone = [fingerprint(run_episode(c)) for c in CONFIGS]
    batch = EpisodeBatch(CONFIGS)
    start = time.perf_counter()
    results = batch.run()
    elapsed = time.perf_counter() - start
    assert [r.steps for r in results] == [120, 70, 100, 90]
    assert [fingerprint(r) for r in results] == alone
    # The MPC episodes' tracking time is charged (their share of the one solve).
    assert all(r.timings.tracking > 0.0 for r in results)
    # Each episode is charged its own stages only: together no more than the batch took.
    assert sum(r.wall_time for r in results) <= elapsed
    assert all(r.wall_time == pytest.approx(r.timings.total) for r in results)


def test_replaced_slots_start_fresh_and_keep_the_others_exact():
    first, second = CONFIGS[0], CONFIGS[2]
    batch = EpisodeBatch([first, second])
    for _ in range(30):
        batch.step()
    fresh = dataclasses.replace(first, seed=9, max_steps=60)
    batch.replace(0, fresh)
    results = batch.run()
    assert fingerprint(results[0]) == fingerprint(run_episode(fresh))
    assert fingerprint(results[1]) == fingerprint(run_episode(second))


def test_phases_compose_to_a_step():
    cfg = CONFIGS[0]
    stepped, phased = PursuitEpisode(cfg), PursuitEpisode(cfg)
    while True:
        over = stepped.step()
        assert phased.advance(phased.track(phased.decide())) == over
        if over:
            break
    assert fingerprint(phased.result()) == fingerprint(stepped.result())


def test_finished_slots_are_skipped_and_reported():
    short, long = (
        dataclasses.replace(c, max_steps=m) for c, m in ((CONFIGS[1], 3), (CONFIGS[0], 5))
    )
    batch = EpisodeBatch([short, long])
    assert batch.step() == (False, False)
    batch.step()
    assert batch.step() == (True, False)
    commands = batch.decide()
    assert commands[0] is None and commands[1] is not None
    tracked = batch.track(commands)
    assert tracked[0] is None and tracked[1].shape == (2, 3)
    assert batch.advance(tracked) == (True, False)


def test_bad_batches_are_refused_with_the_argument_named():
    with pytest.raises(ValueError, match="configs"):
        EpisodeBatch([])
    with pytest.raises(ValueError, match="mpc_horizon"):
        EpisodeBatch([CONFIGS[0], dataclasses.replace(CONFIGS[0], mpc_horizon=12)])
    with pytest.raises(ValueError, match="configs\\[1\\]"):
        EpisodeBatch([CONFIGS[0], "not a config"])
    with pytest.raises(ValueError, match="tracker"):
        EpisodeBatch([CONFIGS[0]], tracker=ProportionalTracker())
    with pytest.raises(ValueError, match="mpc_real_time"):
        EpisodeBatch([CONFIGS[0], dataclasses.replace(CONFIGS[0], mpc_real_time=False)])
    batch = EpisodeBatch([CONFIGS[0]])
    with pytest.raises(ValueError, match="index"):
        batch.replace(1, CONFIGS[0])
    with pytest.raises(ValueError, match="config"):
        batch.replace(0, None)


def test_shared_tracker_slots_keep_their_own_warm_starts():
    batch = EpisodeBatch(CONFIGS[:3])
    batch.step()
    shared = batch.episodes[0].tracker.shared
    warm = shared.mpc.warm_ids
    assert len(warm) == 3 + 1 + 5
    batch.episodes[2].tracker.reset()
    assert shared.mpc.warm_ids == warm - {(batch.episodes[2].tracker.key, j) for j in range(5)}
    assert np.all([isinstance(k, tuple) for k in warm])


def test_the_shared_scheme_is_the_mpc_episodes_horizon_and_iteration():
    mpc = CONFIGS[0]
    assert mpc.tracking == "mpc"
    proportional = dataclasses.replace(mpc, tracking="proportional", mpc_horizon=12)
    assert EpisodeBatch.mpc_scheme([mpc, proportional]) == (mpc.mpc_horizon, mpc.mpc_real_time)
    assert EpisodeBatch.mpc_scheme([proportional]) is None  # no MPC episode, no solver
    converged = dataclasses.replace(mpc, mpc_real_time=False)
    assert EpisodeBatch.mpc_scheme([converged, proportional]) == (mpc.mpc_horizon, False)
    with pytest.raises(ValueError, match="configs"):
        EpisodeBatch.mpc_scheme([mpc, converged])

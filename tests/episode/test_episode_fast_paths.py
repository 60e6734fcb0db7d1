"""The loop's own measurements: the fast paths give the public functions' numbers bit for bit."""

import numpy as np

from gutopt.episode import EpisodeConfig, PursuitEpisode
from gutopt.metrics import pair_distances, pairwise_min_distance


def test_the_pursuer_evader_pairs_are_the_distances_and_the_minimum_is_the_pairwise_one():
    config = EpisodeConfig(n_pursuers=5, max_steps=60, seed=3, method="pp")
    episode = PursuitEpisode(config)
    checked = 0
    while not episode.step():
        xy = episode._poses[:2]
        pairs = pair_distances(xy)
        assert pairs[episode._evader_pairs].tobytes() == episode.distances.tobytes()
        assert min(pairs.tolist()) == pairwise_min_distance(xy)
        n = xy.shape[1]
        i, j = np.triu_indices(n, 1)
        assert pairs.tobytes() == np.hypot(xy[0, i] - xy[0, j], xy[1, i] - xy[1, j]).tobytes()
        checked += 1
    assert checked > 10
    result = episode.result()
    assert result.final_distances == tuple(episode.distances.tolist())


def test_energy_meter_equals_the_elementwise_formula_bit_for_bit():
    from gutopt import constants
    from gutopt.metrics import EnergyMeter

    rng = np.random.default_rng(8)
    poses = rng.uniform(-1.0, 1.0, (3, 6))
    meter = EnergyMeter(poses, constants.DT)
    path, energy, last = np.zeros(6), np.zeros(6), poses[:2].copy()
    half = constants.BASE_LENGTH / 2.0
    for _ in range(300):
        poses = poses + rng.normal(0.0, 0.003, (3, 6))
        applied = np.vstack((rng.uniform(-0.2, 0.2, 6), rng.uniform(-3.6, 3.6, 6)))
        meter.update(poses, applied)
        path += np.hypot(*(poses[:2] - last))
        last = poses[:2].copy()
        energy += constants.DT * (applied[0] ** 2 + (half * applied[1]) ** 2)
    results = meter.results()
    assert [r.path_length for r in results] == path.tolist()
    assert [r.actuation_energy for r in results] == energy.tolist()


def test_pairwise_minimum_of_many_points_is_pythons_minimum():
    rng = np.random.default_rng(9)
    for n in (2, 8, 9, 20, 40):  # 1 to 780 pairs: both sides of the reduction's threshold
        xy = rng.uniform(-1.0, 1.0, (2, n))
        assert pairwise_min_distance(xy) == min(pair_distances(xy).tolist())


def test_a_19v1_episode_keeps_the_pairwise_minimum_over_every_step():
    config = EpisodeConfig(n_pursuers=19, max_steps=40, seed=2, initial_poses="random")
    episode = PursuitEpisode(config)
    low = pairwise_min_distance(episode._poses[:2])
    done = False
    while not done:
        done = episode.step()
        low = min(low, min(pair_distances(episode._poses[:2]).tolist()))
    assert episode.result().min_pair_distance == low


def test_capture_rules_in_python_equal_numpys_reductions():
    """Below 8 distances the rules reduce in Python floats: numpy's answers, NaN and inf too."""
    from dataclasses import replace

    from gutopt.episode.components import is_captured

    rng = np.random.default_rng(21)
    base = EpisodeConfig(n_pursuers=5)
    decided = {True: 0, False: 0}
    for n in (1, 2, 3, 5, 7, 8, 12):
        for k in range(400):
            d = np.abs(rng.normal(0.0, 0.1, n)) * rng.choice([1e-3, 1.0, 30.0], n)
            if k % 25 == 0:
                d[int(rng.integers(n))] = np.nan if k % 50 == 0 else np.inf
            for rule in ("all", "sum", "mean"):
                value = d.max() if rule == "all" else d.sum() if rule == "sum" else d.mean()
                # (at the value itself, where the last bit decides, if a valid distance)
                exact = k % 7 == 0 and 0.0 < value <= 3.7
                limit = float(value) if exact else 0.12
                config = replace(base, capture_rule=rule, capture_distance=limit)
                got = is_captured(config, d)
                assert got is bool(value <= limit)
                decided[got] += 1
    assert decided[True] and decided[False]


def test_the_loop_validates_commands_before_the_barriers_fast_path():
    """A non-finite command takes the barrier's validating call, which names it."""
    import pytest

    episode = PursuitEpisode(EpisodeConfig(n_pursuers=3, max_steps=20, seed=1, method="pp"))
    commands = episode.track(episode.decide())
    commands[0, 1] = np.nan
    with pytest.raises(ValueError, match="dxu"):
        episode.advance(commands)


def test_the_evaders_trusted_velocity_neither_writes_into_nor_keeps_the_loops_arrays():
    from gutopt.geometry import ARENA
    from gutopt.pursuit import ReactiveEvader

    rng = np.random.default_rng(5)
    for approach in ("infiltrate", "escape"):
        fast, slow = ReactiveEvader(approach), ReactiveEvader(approach)
        fast_rng, slow_rng = np.random.default_rng(6), np.random.default_rng(6)
        for step in range(200):
            poses = np.vstack(
                (rng.uniform(-1.5, 1.5, 6), rng.uniform(-0.9, 0.9, 6), rng.uniform(-3, 3, 6))
            )
            before = poses.copy()
            t = 0.033 * step
            a = fast.trusted_velocity(poses[:, 5], poses[:, :5], t, ARENA, fast_rng)
            assert poses.tobytes() == before.tobytes()
            poses[:] = 7.0  # the caller's arrays change: the policy kept nothing of them
            b = slow.velocity(before[:, 5], before[:, :5], t, ARENA, slow_rng)
            assert a.tobytes() == b.tobytes()
            goal = fast.goal
            assert goal is None or not np.shares_memory(goal, poses)

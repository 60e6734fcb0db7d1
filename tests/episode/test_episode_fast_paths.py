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

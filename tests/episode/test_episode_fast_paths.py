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

"""The hardware runner in-process on rps V2.0.0: discipline, spacing, shared components."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt import constants
from gutopt.episode import EpisodeConfig, PursuitEpisode
from gutopt.robotarium import runner
from tests._rps import load_rps, v2_copy


@pytest.fixture(scope="module")
def rps_v2(tmp_path_factory):
    root = v2_copy(tmp_path_factory.mktemp("rps"))
    mods = load_rps(root, "robotarium", "utilities.barrier_certificates")
    return mods["robotarium"].Robotarium, mods["utilities.barrier_certificates"]


def test_runner_keeps_centres_15_cm_apart_and_captures(rps_v2):
    robotarium, bc = rps_v2
    seen = []

    class Recording(robotarium):
        def get_poses(self):
            poses = super().get_poses()
            if not self.initializing:
                seen.append(poses.copy())
            return poses

    config = EpisodeConfig(n_pursuers=5, speed_ratio=1.5, method="gut", seed=1, max_steps=2000)
    barrier = bc.create_uni_barrier_certificate_with_boundary(safety_radius=0.15)
    result = runner.run_experiment(
        config, Recording, barrier, show_figure=False, sim_in_real_time=False, rps_api="V2.0.0"
    )
    assert result.captured and result.errors == {}
    poses = np.array(seen)  # (steps + 1, 3, 6)
    assert poses.shape[0] == result.steps + 1
    start = runner.initial_scenario(config).poses()  # rps drove there: 0.05 m, 0.2 rad
    assert np.hypot(*(poses[0, :2] - start[:2])).max() <= 0.05
    assert np.abs(np.angle(np.exp(1j * (poses[0, 2] - start[2])))).max() <= 0.2
    i, j = np.triu_indices(6, 1)
    gaps = np.hypot(*(poses[:, :2, i] - poses[:, :2, j]).transpose(1, 0, 2))
    assert gaps.min() >= 0.15 - 1e-3
    walked = np.hypot(*np.diff(poses[:, :2], axis=0).transpose(1, 0, 2)).sum(axis=0)
    assert np.allclose(walked, result.path_length, atol=1e-5)
    assert sum(result.decisions.values()) >= result.steps * constants.DT // config.decision_period


def test_runner_uses_the_episode_evader_and_initial_poses():
    for initial, n in (("paper", 3), ("random", 4)):
        config = EpisodeConfig(n_pursuers=n, initial_poses=initial, seed=7, tracking="proportional")
        episode = PursuitEpisode(config)
        assert np.array_equal(runner.initial_scenario(config).poses(), episode.scenario.poses())

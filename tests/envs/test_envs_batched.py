"""The vector env's batched arenas and evaders: each environment's numbers to the bit."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt.arena import Arena
from gutopt.envs.arenas import BatchedArena
from gutopt.envs.evaders import BatchedEvader
from gutopt.episode import EpisodeConfig
from gutopt.episode.components import make_evader
from gutopt.geometry import ARENA
from gutopt.placement import random_initial_poses


@pytest.mark.parametrize("robots", [1, 6, 20])
def test_batched_arenas_step_as_the_per_environment_arenas(robots):
    rng = np.random.default_rng(robots)
    E = 4
    batch = BatchedArena(E, robots)
    arenas = []
    for e in range(E):
        start = random_initial_poses(robots, rng)
        start[2] += 2 * np.pi * (e - 1)  # unwrapped headings: the arena wraps them
        batch.reset(e, start)
        arenas.append(Arena(robots, initial_conditions=start, skip_initialization=True))
    current = [arena.get_poses() for arena in arenas]
    for k in range(400):
        for e in range(E):
            assert np.array_equal(batch.poses[e], current[e])
        # beyond the wheel limits, into each other and out of the arena
        commands = np.stack(
            (rng.uniform(-0.4, 0.4, (E, robots)), rng.uniform(-9, 9, (E, robots))), 1
        )
        if k >= 100 and k % 10:
            commands[:, 0], commands[:, 1] = 0.2, 0.0  # straight on, into walls and robots
        active = rng.random(E) < 0.8
        counts = batch.step(commands, active)
        for e, arena in enumerate(arenas):
            if active[e]:
                arena.set_velocities(np.arange(robots), commands[e])
                v = arena.step()
                assert tuple(counts[e]) == (v.boundary, v.collisions, v.actuator)
                current[e] = arena.get_poses()
            else:
                assert not counts[e].any()
    for e, arena in enumerate(arenas):
        assert batch.report(e) == arena.report()
        assert batch.errors(e) == arena.errors
    assert sum(batch.report(e).boundary_violations for e in range(E)) > 0
    if robots > 1:
        assert sum(batch.report(e).collisions for e in range(E)) > 0
    with pytest.raises(ValueError, match="outside"):
        batch.reset(0, np.full((3, robots), 5.0))


@pytest.mark.parametrize(
    "evader", ["switching", "escape+change_speed", "infiltrate+change_direction", "waypoint"]
)
def test_batched_evaders_give_each_environments_own_policy_velocity(evader):
    config = EpisodeConfig(n_pursuers=3, evader=evader)
    E = 5
    batch = BatchedEvader(E, config)
    policies = [make_evader(config) for _ in range(E)]
    seeds = [np.random.default_rng(100 + e) for e in range(E)]
    mine = [np.random.default_rng(100 + e) for e in range(E)]
    rng = np.random.default_rng(7)
    evader_pose = rng.uniform([-1.5, -0.9, -3], [1.5, 0.9, 3], (E, 3))
    pursuers = rng.uniform([-1.5, -0.9, -3], [1.5, 0.9, 3], (E, 3, 3)).transpose(0, 2, 1).copy()
    steps = np.zeros(E, dtype=int)
    for k in range(900):
        live = np.flatnonzero(rng.random(E) < 0.9)
        times = steps[live] * 0.033
        got = batch.velocities(evader_pose[live], pursuers[live], times, ARENA, mine, live)
        for j, e in enumerate(live):
            want = policies[e].velocity(
                evader_pose[e], pursuers[e], float(times[j]), ARENA, seeds[e]
            )
            assert np.array_equal(got[j], want), (k, e)
        steps[live] += 1
        # move the evaders along their velocities (into walls too) and jitter the pursuers
        evader_pose[live, :2] = np.clip(evader_pose[live, :2] + 0.5 * got, [-1.6, -1], [1.6, 1])
        pursuers[live, :2] += rng.normal(0, 0.02, pursuers[live, :2].shape)
        if k == 450:  # a reset mid-way, as at the end of an episode
            batch.reset(2)
            policies[2].reset()
            steps[2] = 0
    for e in range(E):  # the streams were used alike
        assert seeds[e].random() == mine[e].random()

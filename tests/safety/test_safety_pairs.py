"""The pair screening bound: dropped pairs provably cannot bind, and dropping changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from safety import SingleIntegratorBarrier, SolverSettings
from safety.constraints import OCTAGON_FACE
from safety.pairs import binding_candidates, pair_indices, pair_lhs, pair_terms, with_margin
from tests.safety._reference import (
    ARENA,
    max_violation,
    random_nominal,
    random_points,
    robotarium_rows,
)


def test_octagon_lies_inside_the_limit_disc():
    # Vertices of the octagon n_k^T v <= m cos(pi/8) sit at radius m: ||v|| <= m on it.
    m = 0.37
    normals = np.array([[np.cos(k * np.pi / 4), np.sin(k * np.pi / 4)] for k in range(8)])
    vertex_angles = (np.arange(8) + 0.5) * np.pi / 4
    vertices = m * np.vstack([np.cos(vertex_angles), np.sin(vertex_angles)])
    assert np.allclose(np.linalg.norm(vertices, axis=0), m)
    assert np.all(normals @ vertices <= m * OCTAGON_FACE + 1e-12)
    assert np.isclose((normals @ vertices).max(), m * OCTAGON_FACE)


def test_dropped_pairs_hold_for_the_worst_speed_limited_velocity():
    # For a dropped pair the largest left side over ||v_i|| <= m_i, ||v_j|| <= m_j is
    # 2 ||e|| (m_i + m_j), reached at v_i = -m_i e/||e||, v_j = m_j e/||e||.
    rng = np.random.default_rng(5)
    n, ds, gamma = 30, 0.17, 100.0
    limits = rng.uniform(0.05, 0.4, size=n)
    pts = random_points(rng, n, ds, "cluster")
    i, j = pair_indices(n)
    e, dist, rhs = pair_terms(pts, i, j, ds, gamma)
    dropped = ~binding_candidates(dist, rhs, limits[i] + limits[j])
    assert 0 < dropped.sum() < dropped.size
    for k in np.flatnonzero(dropped):
        unit = e[:, k] / dist[k]
        v = np.zeros((2, n))
        v[:, i[k]] = -limits[i[k]] * unit
        v[:, j[k]] = limits[j[k]] * unit
        lhs = pair_lhs(e, i, j, v)[k]
        assert np.isclose(lhs, 2 * dist[k] * (limits[i[k]] + limits[j[k]]))
        assert lhs <= rhs[k]
    # ... and kept pairs include every pair whose worst case would violate its row.
    worst = 2 * dist * (limits[i] + limits[j])
    assert np.all((worst > rhs) <= ~dropped)


def test_margin_set_contains_the_candidates():
    rng = np.random.default_rng(8)
    pts = random_points(rng, 25, 0.15, "spread")
    i, j = pair_indices(25)
    _, dist, rhs = pair_terms(pts, i, j, 0.15, 100.0)
    need = binding_candidates(dist, rhs, 0.4)
    wide = with_margin(dist, 0.4, 0.15, 100.0, 0.05)
    assert np.all(need <= wide)
    assert wide.sum() > need.sum()
    assert np.array_equal(with_margin(dist, 0.4, 0.15, 100.0, 0.0), need)


def test_pairs_inside_the_radius_are_always_kept():
    pts = np.array([[0.0, 0.1, 1.0], [0.0, 0.0, 0.5]])
    i, j = pair_indices(3)
    _, dist, rhs = pair_terms(pts, i, j, 0.17, 100.0)
    assert binding_candidates(dist, rhs, 0.0)[0]


@pytest.mark.parametrize("mode", ["prescale", "octagon", "both"])
def test_pruning_does_not_change_the_answer(mode):
    rng = np.random.default_rng({"prescale": 1, "octagon": 2, "both": 3}[mode])
    pruned = SingleIntegratorBarrier(speed_limit=mode)
    full = SingleIntegratorBarrier(
        speed_limit=mode, solver_settings=SolverSettings(prune_pairs=False)
    )
    dropped_total = 0
    for k in range(30):
        n = (5, 20, 40)[k % 3]
        pts = random_points(rng, n, 0.17, "cluster" if k % 2 else "spread")
        dx = random_nominal(rng, pts, speed=0.4)
        a, b = pruned(dx, pts), full(dx, pts)
        dropped_total += pruned.last_report.num_pairs - pruned.last_report.num_pairs_kept
        assert full.last_report.num_pairs_kept == full.last_report.num_pairs
        assert np.abs(a - b).max() <= 1e-7
        A, rhs = robotarium_rows(pts, 0.17, 100.0, ARENA)
        assert max_violation(A, rhs, a) <= 1e-6  # dropped pair rows included
    assert dropped_total > 0


def test_prescale_checks_dropped_pairs_at_the_answer():
    # A fast robot F pushes a slow robot S (limit 0.01 m/s) towards a slow robot C.  The pair
    # (S, C) passes the screening with m_S + m_C = 0.02 m/s, but the answer moves S at about
    # 0.1 m/s: the check at the answer must add the pair and re-solve.
    pts = np.array([[-0.2, 0.0, 0.3], [0.0, 0.0, 0.0]])
    dx = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, 0.0]])
    limits = [0.3, 0.01, 0.01]
    pruned = SingleIntegratorBarrier(max_speed=limits, speed_limit="prescale")
    full = SingleIntegratorBarrier(
        max_speed=limits,
        speed_limit="prescale",
        solver_settings=SolverSettings(prune_pairs=False),
    )
    i, j = pair_indices(3)
    _, dist, rhs = pair_terms(pts, i, j, 0.17, 100.0)
    screened = binding_candidates(dist, rhs, np.array(limits)[i] + np.array(limits)[j])
    assert not screened[2]  # pair (S, C) is dropped by the screening alone
    a, b = pruned(dx, pts), full(dx, pts)
    assert np.linalg.norm(a[:, 1]) > 0.05  # S really is pushed faster than its limit
    assert np.abs(a - b).max() <= 1e-7
    A, bounds = robotarium_rows(pts, 0.17, 100.0, ARENA)
    assert max_violation(A, bounds, a) <= 1e-6
    # both (F, S) and the initially dropped (S, C) are kept and bind at the answer
    assert pruned.last_report.num_pairs_kept == 2
    assert pruned.last_report.num_active == 2


def test_kept_set_shrinks_again_after_a_crowded_phase():
    rng = np.random.default_rng(9)
    crowded = random_points(rng, 12, 0.17, "cluster")
    gx, gy = np.meshgrid([-1.2, -0.4, 0.4, 1.2], [-0.6, 0.0, 0.6])
    spread = np.vstack([gx.ravel(), gy.ravel()])  # 0.6 m apart or more: no pair can bind
    barrier = SingleIntegratorBarrier(speed_limit="octagon")
    dx = np.zeros((2, 12))
    barrier(dx, crowded)
    crowded_kept = barrier.last_report.num_pairs_kept
    kept = []
    for _ in range(60):
        barrier(dx + 0.01, spread)
        kept.append(barrier.last_report.num_pairs_kept)
    assert kept[0] == crowded_kept
    assert kept[-1] < crowded_kept / 2
    assert len(set(kept)) == 2  # exactly one shrink, not a rebuild per call

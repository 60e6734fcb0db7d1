"""The evader's Voronoi cell and the Voronoi-partition law: analytic cells, brute force, area."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gutopt.geometry import ARENA, Box
from gutopt.pursuit import evader_cell, voronoi_references
from gutopt.pursuit import voronoi as voronoi_module
from gutopt.pursuit.voronoi import COINCIDENT, INSET, evader_cell_area_gradient, polygon_area
from tests.pursuit._voronoi_qhull import qhull_cell


def _cell(pursuers, evader, box=ARENA):
    return evader_cell(np.asarray(pursuers, dtype=float).T, np.asarray(evader, dtype=float), box)


def _brute_force_area(pursuers, evader, box=ARENA, step=0.004):
    """Area of the points nearer the evader than every pursuer, counted on a fine grid."""
    xs = np.arange(box.xmin + step / 2, box.xmax, step)
    ys = np.arange(box.ymin + step / 2, box.ymax, step)
    gx, gy = np.meshgrid(xs, ys)
    mine = np.hypot(gx - evader[0], gy - evader[1])
    closest = np.min([np.hypot(gx - x, gy - y) for x, y in pursuers], axis=0)
    return float(np.count_nonzero(mine < closest)) * step * step


def test_one_pursuer_cuts_the_arena_along_the_bisector():
    a = 0.6
    cell = _cell([(a, 0.0)], (0.0, 0.0))
    assert math.isclose(cell.area, (a / 2 + 1.6) * 2.0, rel_tol=1e-9)
    assert cell.neighbours.tolist() == [True]
    assert math.isclose(cell.edge_lengths[0], 2.0, rel_tol=1e-9)
    np.testing.assert_allclose(cell.edge_midpoints[:, 0], [a / 2, 0.0], atol=1e-9)
    expected = {(-1.6, -1.0), (a / 2, -1.0), (a / 2, 1.0), (-1.6, 1.0)}
    got = {tuple(np.round(v, 9)) for v in cell.vertices.T}
    assert got == expected
    assert polygon_area(cell.vertices) > 0  # counter-clockwise


def test_four_pursuers_on_the_axes_give_a_square():
    a = 0.4
    pursuers = [(a, 0.0), (0.0, a), (-a, 0.0), (0.0, -a)]
    cell = _cell(pursuers, (0.0, 0.0))
    assert math.isclose(cell.area, a * a, rel_tol=1e-9)
    assert cell.neighbours.all()
    np.testing.assert_allclose(cell.edge_lengths, a, rtol=1e-9)
    np.testing.assert_allclose(cell.edge_midpoints, np.array(pursuers).T / 2, atol=1e-12)
    assert cell.vertices.shape == (2, 4)
    np.testing.assert_allclose(np.abs(cell.vertices), a / 2, atol=1e-12)


def test_three_pursuers_at_120_degrees_give_an_equilateral_triangle():
    r, e = 0.5, np.array([0.2, -0.1])
    angles = np.deg2rad([10.0, 130.0, 250.0])
    pursuers = [tuple(e + r * np.array([math.cos(t), math.sin(t)])) for t in angles]
    cell = _cell(pursuers, e)
    # Inradius r/2: side sqrt(3) r, area 3 sqrt(3) r^2 / 4.
    assert math.isclose(cell.area, 3 * math.sqrt(3) * r * r / 4, rel_tol=1e-9)
    np.testing.assert_allclose(cell.edge_lengths, math.sqrt(3) * r, rtol=1e-9)
    np.testing.assert_allclose(cell.edge_midpoints, (np.array(pursuers).T + e[:, None]) / 2)


def test_a_hidden_pursuer_is_no_neighbour_and_heads_at_the_evader():
    # The pursuer at (0.8, 0) sits behind the one at (0.4, 0): their cells never touch the
    # evader's along an edge.
    refs, cell = voronoi_references(np.array([[0.4, 0.8], [0.0, 0.0]]), np.zeros(2))
    assert cell.neighbours.tolist() == [True, False]
    assert cell.edge_lengths[1] == 0.0
    np.testing.assert_allclose(refs[:, 0], [0.2, 0.0], atol=1e-12)
    np.testing.assert_array_equal(refs[:, 1], [0.0, 0.0])


@pytest.mark.parametrize("seed", range(6))
def test_area_matches_a_brute_force_count_in_random_configurations(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    pursuers = [tuple(rng.uniform([-1.5, -0.9], [1.5, 0.9])) for _ in range(n)]
    evader = rng.uniform([-1.5, -0.9], [1.5, 0.9])
    cell = _cell(pursuers, evader)
    # Grid cells of 4 mm: the count errs by at most the cell boundary's length x 4 mm.
    edges = np.diff(cell.vertices, axis=1, append=cell.vertices[:, :1])
    perimeter = float(np.sum(np.hypot(*edges)))
    assert abs(cell.area - _brute_force_area(pursuers, evader)) <= perimeter * 0.004
    assert cell.area > 0


@pytest.mark.parametrize("seed", range(6))
def test_the_law_is_the_negative_gradient_of_the_area(seed):
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(1, 6))
    p = rng.uniform([-1.4, -0.8], [1.4, 0.8], size=(n, 2)).T
    e = rng.uniform([-1.0, -0.5], [1.0, 0.5])
    grad = evader_cell_area_gradient(p, e)
    h = 1e-6
    for i in range(n):
        for axis in range(2):
            plus, minus = p.copy(), p.copy()
            plus[axis, i] += h
            minus[axis, i] -= h
            fd = (evader_cell(plus, e).area - evader_cell(minus, e).area) / (2 * h)
            assert math.isclose(grad[axis, i], fd, rel_tol=1e-5, abs_tol=1e-7)
    refs, cell = voronoi_references(p, e)
    for i in np.flatnonzero(cell.neighbours):  # the law points along -grad
        direction = refs[:, i] - p[:, i]
        cos = -direction @ grad[:, i] / (np.linalg.norm(direction) * np.linalg.norm(grad[:, i]))
        assert math.isclose(cos, 1.0, abs_tol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_area_decreases_along_the_law_in_open_space(seed):
    # Pursuers around a resting evader in the middle of the arena, moving at 0.2 m/s toward
    # their references (single integrators, 33 ms steps): the area never grows, and the
    # evader is caught.
    rng = np.random.default_rng(200 + seed)
    n = int(rng.integers(3, 6))
    e = rng.uniform([-0.3, -0.2], [0.3, 0.2])
    angles = np.sort(rng.uniform(0, 2 * np.pi, n))
    p = e[:, None] + rng.uniform(0.5, 0.8, n) * np.array([np.cos(angles), np.sin(angles)])
    speed, dt = 0.2, 0.033
    areas = [evader_cell(p, e).area]
    for _ in range(400):
        refs, _ = voronoi_references(p, e)
        step = refs - p
        norm = np.hypot(*step)
        p = p + speed * dt * step / np.maximum(norm, 1e-12)
        areas.append(evader_cell(p, e).area)
        if np.min(np.hypot(*(p - e[:, None]))) < 0.05:
            break
    assert np.all(np.diff(areas) <= 1e-12), np.diff(areas).max()
    assert np.min(np.hypot(*(p - e[:, None]))) < 0.05


def test_collinear_robots_give_strips():
    cell = _cell([(-0.4, 0.0), (0.6, 0.0)], (0.0, 0.0))
    assert math.isclose(cell.area, 0.5 * 2.0, rel_tol=1e-9)
    np.testing.assert_allclose(cell.edge_midpoints, [[-0.2, 0.3], [0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(cell.edge_lengths, 2.0, rtol=1e-9)


@pytest.mark.parametrize("evader", [(1.6, 0.0), (1.6, 1.0), (1.62, -1.01)])
def test_an_evader_on_or_just_beyond_the_wall(evader):
    cell = _cell([(0.0, 0.0)], evader)
    e = ARENA.clip(np.asarray(evader))
    # The bisector of (0, 0) and the clipped evader, cut by the arena: brute force.
    assert math.isclose(cell.area, _brute_force_area([(0.0, 0.0)], e), rel_tol=0.01)
    assert np.all(np.isfinite(cell.vertices)) and cell.neighbours.all()
    assert np.all(np.abs(cell.vertices[0]) <= 1.6 + 1e-9)


def test_a_pursuer_on_the_evader_empties_the_cell_without_nan():
    refs, cell = voronoi_references(np.array([[0.3, 0.5], [0.2, -0.4]]), np.array([0.3, 0.2]))
    assert cell.area == 0.0 and not cell.neighbours.any() and not cell.fallback
    np.testing.assert_array_equal(refs, [[0.3, 0.3], [0.2, 0.2]])


def test_coincident_pursuers_share_their_edge():
    p = np.array([[0.5, 0.5, -0.5], [0.0, 0.0, 0.0]])
    refs, cell = voronoi_references(p, np.zeros(2))
    np.testing.assert_array_equal(refs[:, 0], refs[:, 1])
    np.testing.assert_allclose(refs, [[0.25, 0.25, -0.25], [0.0, 0.0, 0.0]], atol=1e-12)
    assert math.isclose(cell.area, 0.5 * 2.0, rel_tol=1e-9)


def test_a_failed_clipping_is_reported_and_falls_back_to_pure_pursuit(monkeypatch):
    monkeypatch.setattr(voronoi_module, "_cell_polygon", lambda *args: ([(0.0, 0.0)], [-1]))
    refs, cell = voronoi_references(np.array([[0.5], [0.0]]), np.zeros(2))
    assert cell.fallback and not cell.neighbours.any()
    assert cell.area == pytest.approx(ARENA.width * ARENA.height)
    np.testing.assert_array_equal(refs, [[0.0], [0.0]])


def _compare_with_qhull(pursuers: np.ndarray, evader: np.ndarray, box: Box = ARENA) -> None:
    """The clipped cell against Qhull's diagram of the mirrored generators (to 1e-12 m)."""
    cell = evader_cell(pursuers, evader, box)
    inner = box.shrink(INSET)
    corners, lengths, midpoints = qhull_cell(
        np.ascontiguousarray(inner.clip(pursuers).T), inner.clip(evader), box, COINCIDENT
    )
    np.testing.assert_allclose(cell.vertices.T, corners, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cell.edge_lengths, lengths, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cell.edge_midpoints, midpoints, rtol=0, atol=1e-12)
    assert math.isclose(cell.area, polygon_area(corners.T), rel_tol=1e-12, abs_tol=1e-15)
    np.testing.assert_array_equal(cell.neighbours, lengths > 0)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 19])
def test_the_cell_is_qhulls_on_random_and_crowded_configurations(n):
    rng = np.random.default_rng(n)
    for _ in range(40):  # anywhere in the arena
        _compare_with_qhull(
            rng.uniform([-1.6, -1.0], [1.6, 1.0], (n, 2)).T, rng.uniform(-0.9, 0.9, 2)
        )
    for _ in range(40):  # crowded round the evader, some at the walls
        e = rng.uniform([-1.5, -0.9], [1.5, 0.9])
        p = np.clip(e + rng.normal(0.0, 0.15, (n, 2)), [-1.6, -1.0], [1.6, 1.0])
        _compare_with_qhull(p.T, e)


def test_the_cell_is_qhulls_on_degenerate_configurations():
    # four co-circular pursuers (cells touching at corners), an evader in a corner, robots
    # on the walls, a pursuer exactly on the line of two others
    _compare_with_qhull(np.array([[0.5, 0.0, -0.5, 0.0], [0.0, 0.5, 0.0, -0.5]]), np.zeros(2))
    _compare_with_qhull(np.array([[1.2, 1.6], [0.8, 0.6]]), np.array([1.6, 1.0]))
    _compare_with_qhull(np.array([[-1.6, 0.0, 1.6], [0.0, -1.0, 1.0]]), np.array([0.1, 0.2]))
    _compare_with_qhull(np.array([[0.2, 0.4, 0.6], [0.0, 0.0, 0.0]]), np.array([0.0, 0.3]))


def test_a_small_box_and_the_inset():
    box = Box(0.0, 1.0, 0.0, 1.0)
    cell = evader_cell(np.array([[1.0], [1.0]]), np.array([0.0, 0.0]), box)
    # Bisector x + y = 1 (between the inset-clipped corners): half the square.
    assert math.isclose(cell.area, 0.5, abs_tol=4 * INSET)


@pytest.mark.parametrize(
    ("pursuers", "evader", "match"),
    [
        (np.array([[np.nan], [0.0]]), np.zeros(2), "pursuer_positions"),
        (np.zeros((3, 2)), np.zeros(2), "pursuer_positions"),
        (np.zeros((2, 0)), np.zeros(2), r"N >= 1, got shape \(2, 0\)"),
        (np.zeros((2, 1)) + 0.5, np.array([0.0, np.inf]), "evader_position"),
    ],
)
def test_bad_input_names_the_argument(pursuers, evader, match):
    with pytest.raises(ValueError, match=match):
        evader_cell(pursuers, evader)


def test_a_box_too_small_for_the_inset_is_refused():
    with pytest.raises(ValueError, match="margin"):
        evader_cell(np.array([[1e-7], [1e-7]]), np.zeros(2), Box(0.0, 1.5e-6, 0.0, 1.0))

"""Scalar-arithmetic fast paths give the vectorised numpy forms' numbers to the last bit."""

import math

import numpy as np
import pytest

from gutopt.geometry import ARENA, Box
from gutopt.pursuit.cb_scalar import cb_points_scalar
from gutopt.pursuit.tactics import (
    _AT_TARGET_RANGE,
    STATIC_SPEED,
    _cb_course,
    _los_speeds,
    constant_bearing_command,
)


def vectorised_cb_points(p, q, v, vp, box):
    """The vectorised form of ``constant_bearing_points`` (its pre-scalar body)."""
    _, _, rng, cross, along = _los_speeds(p, q, v)
    *_, px, py, ok = _cb_course(rng, cross, along, q, v, vp, box, STATIC_SPEED)
    return np.vstack((np.where(ok, px, q[0]), np.where(ok, py, q[1])))


def cases(seed, n):
    rng = np.random.default_rng(seed)
    for k in range(300):
        p = rng.uniform(-1.6, 1.6, (2, n))
        q = rng.uniform(-1.6, 1.6, (2, n))
        v = rng.normal(0.0, 0.15, (2, n))
        # edge cases: on the target, a static target, a target faster than the pursuer
        if k % 3 == 0:
            q[:, 0] = p[:, 0]
        if k % 3 == 1:
            v[:, n - 1] = 1e-4
        if k % 5 == 0:
            v[:, n - 1] *= 10.0
        yield p, q, v


@pytest.mark.parametrize("n", [1, 5, 19])
def test_cb_scalar_points_equal_the_vectorised_points_bit_for_bit(n):
    box = Box(-1.5, 1.5, -0.9, 0.9)
    fallbacks = intercepts = 0
    for p, q, v in cases(n, n):
        fast = cb_points_scalar(p, q, v, 0.126, box, STATIC_SPEED, _AT_TARGET_RANGE)
        slow = vectorised_cb_points(p, q, v, 0.126, box)
        assert fast.shape == slow.shape == (2, n) and fast.dtype == np.float64
        assert fast.tobytes() == slow.tobytes()
        on_target = (fast == q).all(axis=0)
        fallbacks += int(on_target.sum())
        intercepts += int((~on_target).sum())
    assert fallbacks and intercepts  # both branches were exercised


def test_cb_points_equal_the_full_commands_reference_points():
    for p, q, v in cases(7, 5):
        full = constant_bearing_command(p, q, v, 0.126, ARENA, STATIC_SPEED)
        fast = cb_points_scalar(p, q, v, 0.126, ARENA, STATIC_SPEED, _AT_TARGET_RANGE)
        assert fast.tobytes() == full.reference_points.tobytes()


def test_evader_unicycle_command_equals_si_to_uni_bit_for_bit():
    from gutopt.episode.components import EVADER_PROJECTION_DISTANCE, evader_unicycle_command
    from safety import si_to_uni

    rng = np.random.default_rng(3)
    for _ in range(2000):
        pose = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1, 1), rng.uniform(-40, 40)])
        velocity = rng.normal(0.0, 0.1, 2)
        slow = si_to_uni(velocity.reshape(2, 1), pose[:, None], EVADER_PROJECTION_DISTANCE)
        fast = evader_unicycle_command(velocity, float(pose[2]), EVADER_PROJECTION_DISTANCE)
        assert fast.shape == (2, 1) and fast.tobytes() == slow.tobytes()


def test_trusted_estimator_update_equals_update_bit_for_bit():
    from gutopt.control import VelocityEstimator

    rng = np.random.default_rng(4)
    slow, fast = VelocityEstimator(0.25, 0.033), VelocityEstimator(0.25, 0.033)
    position = np.zeros(2)
    for _ in range(500):
        position = position + rng.normal(0.0, 0.005, 2)
        slow.update(position)
        fast.trusted_update(float(position[0]), float(position[1]))
        assert fast.velocity.tobytes() == slow.velocity.tobytes()
    assert np.abs(slow.velocity).max() > 0.0


def test_slide_off_walls_equals_the_elementwise_numpy_form():
    from gutopt.geometry import shrunk
    from gutopt.pursuit.evaders import slide_off_walls

    def numpy_form(position, direction, box, margin, influence):
        d = shrunk(box, margin).wall_distances(position)
        scale = np.minimum(np.maximum(d / influence, 0.0), 1.0)
        out = direction.astype(float).copy()
        out[0] *= scale[0] if out[0] < 0.0 else scale[1] if out[0] > 0.0 else 1.0
        out[1] *= scale[2] if out[1] < 0.0 else scale[3] if out[1] > 0.0 else 1.0
        norm = math.hypot(out[0], out[1])
        return out / norm if norm > 1e-9 else None

    rng = np.random.default_rng(5)
    for _ in range(3000):
        position = rng.uniform([-1.6, -1.0], [1.6, 1.0])
        angle = rng.uniform(-np.pi, np.pi)
        direction = np.array([np.cos(angle), np.sin(angle)])
        fast = slide_off_walls(position, direction, ARENA, 0.1, 0.3)
        slow = numpy_form(position, direction, ARENA, 0.1, 0.3)
        if slow is not None:  # the normal branch (the others are unchanged code)
            assert fast.tobytes() == slow.tobytes()


def numpy_plan(kind, p, e, elapsed, settings, box, previous):
    """The vectorised formation plan (the pre-scalar bodies): slots, clipping, assignment."""
    from scipy.optimize import linear_sum_assignment

    from gutopt.pursuit.formations import _geometry, travel_matrix

    same = previous is not None and previous.kind == kind
    wall = previous.geometry.wall if same else None
    g = _geometry(kind, e.copy(), p.shape[1], elapsed, settings, box, wall)
    cost = travel_matrix(p, g.slots)
    _, best = linear_sum_assignment(cost)
    rows = np.arange(best.size)
    best_total = float(cost[rows, best].sum())
    chosen = best
    if same:
        prev = previous.assignment.assignment
        prev_total = float(cost[rows, prev].sum())
        gain = max(settings.reassign_threshold, settings.reassign_fraction * prev_total)
        if prev_total - best_total <= gain:
            chosen = prev
    travel = cost[rows, chosen]
    return g, chosen, travel, float(travel.sum()), best_total


def numpy_target_velocities(slots, v):
    g = slots.geometry
    spokes = g.slots - g.center[:, None]
    norms = np.hypot(spokes[0], spokes[1])
    units = np.divide(spokes, norms, out=np.zeros_like(spokes), where=norms > 0.0)
    vel = v[:, None] + g.radius_rate * units
    vel[g.clipped] = 0.0
    return vel[:, slots.assignment.assignment]


@pytest.mark.parametrize("n", [1, 3, 5, 7, 8, 19])
def test_formation_plans_equal_the_vectorised_numpy_form_bit_for_bit(n):
    from gutopt.pursuit.formations import DEFAULT_FORMATION_SETTINGS, FormationPlanner

    settings = DEFAULT_FORMATION_SETTINGS
    planner = FormationPlanner(n, settings, ARENA)
    rng = np.random.default_rng(20 + n)
    clipped = kept = 0
    for kind in ("circle", "semicircle"):
        previous = None
        e = np.array([0.3, -0.2])
        p = rng.uniform([-1.5, -0.9], [1.5, 0.9], (n, 2)).T.copy()
        for step in range(150):
            e = np.clip(e + rng.normal(0.0, 0.06, 2), [-1.55, -0.95], [1.55, 0.95])
            p = np.clip(p + rng.normal(0.0, 0.02, (2, n)), -1.5, 1.5)
            elapsed = 0.1 * step
            fast = planner.plan(kind, p, e, elapsed, previous)
            g, chosen, travel, total, best_total = numpy_plan(
                kind, p, e, elapsed, settings, ARENA, previous
            )
            fg, fa = fast.geometry, fast.assignment
            assert fg.slots.tobytes() == g.slots.tobytes()
            assert fg.clipped.tobytes() == g.clipped.tobytes()
            assert fg.center.tobytes() == g.center.tobytes() and fg.wall == g.wall
            assert fa.assignment.tobytes() == chosen.astype(np.intp).tobytes()
            assert fa.travel.tobytes() == travel.tobytes()
            assert (fa.total_travel, fa.optimal_travel) == (total, best_total)
            v = rng.normal(0.0, 0.1, 2)
            assert (
                fast.trusted_target_velocities(v).tobytes()
                == numpy_target_velocities(fast, v).tobytes()
            )
            clipped += int(g.clipped.any())
            kept += fa.kept_previous
            previous = fast
    assert clipped  # the clipping branch was exercised
    if n > 2:
        assert kept  # and the hysteresis


def numpy_gaps(e, p, sensing_range):
    rel = p - e[:, None]
    near = np.hypot(rel[0], rel[1]) < sensing_range
    b = np.sort(np.arctan2(rel[1, near], rel[0, near]))
    return b, np.diff(np.append(b, b[:1] + 2.0 * np.pi))


def numpy_infiltrate(e, p, goal, settings):
    from gutopt.pursuit.evaders import _unit

    g = goal - e
    goal_bearing = math.atan2(g[1], g[0])
    starts, widths = numpy_gaps(e, p, settings.sensing_range)
    if starts.size == 0:
        return _unit(goal_bearing)
    offsets = np.mod(goal_bearing - starts, 2.0 * np.pi)
    inside = np.flatnonzero(offsets < widths)
    j = int(inside[0]) if inside.size else int(np.argmax(widths))
    if widths[j] >= settings.min_gap:
        c = min(settings.gap_clearance, widths[j] / 2.0)
        return _unit(float(starts[j] + np.clip(offsets[j], c, widths[j] - c)))
    k = int(np.argmax(widths))
    return _unit(float(starts[k] + widths[k] / 2.0))


@pytest.mark.parametrize("n", [0, 1, 3, 5, 19])
def test_gaps_and_infiltrate_direction_equal_the_numpy_form_bit_for_bit(n):
    from gutopt.pursuit.evaders import InfiltrateSettings, angular_gaps, infiltrate_direction

    settings = InfiltrateSettings()
    rng = np.random.default_rng(40 + n)
    for _ in range(1500):
        e = rng.uniform([-1.5, -0.9], [1.5, 0.9])
        p = e[:, None] + rng.normal(0.0, 0.6, (2, n))
        goal = rng.uniform([-1.5, -0.9], [1.5, 0.9])
        for fast, slow in zip(angular_gaps(e, p, 1.0), numpy_gaps(e, p, 1.0), strict=True):
            assert fast.dtype == slow.dtype and fast.tobytes() == slow.tobytes()
        fast = infiltrate_direction(e, p, goal, settings)
        assert fast.tobytes() == numpy_infiltrate(e, p, goal, settings).tobytes()


def test_escape_direction_equals_the_numpy_form_bit_for_bit():
    from gutopt.geometry import shrunk
    from gutopt.pursuit.evaders import EscapeSettings, escape_direction, heading_units

    def numpy_escape(e, p, box, speed, settings):
        units = heading_units(settings.n_headings)
        pts = e[:, None] + speed * settings.lookahead * units
        diff = pts[:, :, None] - p[:, None, :]
        clear = np.hypot(diff[0], diff[1]).min(axis=1)
        inner = shrunk(box, 0.1)
        wall = np.minimum(
            np.minimum(pts[0] - inner.xmin, inner.xmax - pts[0]),
            np.minimum(pts[1] - inner.ymin, inner.ymax - pts[1]),
        )
        w = settings.wall_weight
        score = clear + w * np.minimum(wall, 0.3) + 10.0 * w * np.minimum(wall, 0.0)
        return units[:, int(np.argmax(score))].copy()

    rng = np.random.default_rng(50)
    settings = EscapeSettings()
    for _ in range(1000):
        e = rng.uniform([-1.6, -1.0], [1.6, 1.0])
        p = e[:, None] + rng.normal(0.0, 0.5, (2, 5))
        fast = escape_direction(e, p, ARENA, 0.12, settings, 0.1, 0.3)
        assert fast.tobytes() == numpy_escape(e, p, ARENA, 0.12, settings).tobytes()


@pytest.mark.parametrize("sensing_range", [1.0, 0.35, math.inf, 0.0, -1.0, math.nan, 1e-150])
def test_gaps_select_the_pursuers_in_range_as_numpy_does_at_the_range_itself(sensing_range):
    """Pursuers at the range to the last few ulps: the squared-distance test hands over."""
    from gutopt.pursuit.evaders import angular_gaps

    rng = np.random.default_rng(41)
    r = sensing_range if math.isfinite(sensing_range) and sensing_range > 0 else 1.0
    borderline = 0
    for _ in range(600):
        e = rng.uniform([-1.5, -0.9], [1.5, 0.9])
        n = int(rng.integers(1, 8))
        angles = rng.uniform(-np.pi, np.pi, n)
        # radii at the range itself, a few ulps off it, 1e-10 off it, or anywhere
        radii = r * rng.choice([1.0, 1.0 + 2e-16, 1.0 - 2e-16, 1.0 + 1e-10, 1.0 - 1e-10], n)
        radii = np.where(rng.random(n) < 0.3, rng.uniform(0.0, 2.0 * r, n), radii)
        p = e[:, None] + radii * np.vstack((np.cos(angles), np.sin(angles)))
        if rng.random() < 0.1:
            p[:, 0] = e  # a pursuer on the evader
        rel = p - e[:, None]
        borderline += int(np.any(np.abs(np.hypot(rel[0], rel[1]) - r) < 1e-15))
        for fast, slow in zip(
            angular_gaps(e, p, sensing_range), numpy_gaps(e, p, sensing_range), strict=True
        ):
            assert fast.dtype == slow.dtype and fast.tobytes() == slow.tobytes()
    assert borderline  # distances within an ulp or two of the range were exercised

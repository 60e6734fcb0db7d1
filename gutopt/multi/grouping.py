"""The grouping level of the multi-evader GUT: how the team splits over the evaders.

The top game of the three-level GUT is a zero-sum matrix game between the team's
**splits** (rows, :data:`SPLITS`) and the evaders' **joint approach** (columns,
:data:`JOINT_APPROACHES`). Each split is a rule that assigns every pursuer to one free
evader (``scipy.optimize.linear_sum_assignment`` on pursuer-to-evader distances):

- ``focus``: one evader at a time: the free evaders, easiest first (smallest mean distance
  to the team), are filled up to the group cap in turn, so a team of at most ``cap``
  pursuers chases one evader and the others wait;
- ``balanced``: groups as equal as possible over every free evader (extra pursuers to the
  easiest evaders);
- ``proximity``: split by distance: minimum total distance, every free evader at least one
  pursuer (when the team has as many), at most the cap;
- ``threat``: split by threat: group sizes proportional to each evader's free space
  (``min(wall clearance, 0.5 m) + min(distance to the nearest pursuer, 1 m)``), apportioned by
  largest remainder, at least one each and at most the cap.

The cap is ``max(max_group, ceil(P / E_free))``. The evaders' joint approaches are
``scatter`` (each flees along its own escape heading,
:func:`gutopt.pursuit.evaders.escape_direction` against every pursuer) and ``together``
(each heads for the free evaders' centroid); the predicted positions are ``lookahead``
seconds ahead at top speed, clipped into the arena.

Payoff: the same expected-utility model as the paper's levels, in metres of pursuer travel.
For a group of pursuers ``S`` on evader ``j`` with predicted position ``e``, the evader
flees through the widest angular gap ``W`` between the bearings (from ``e``) of its
pursuers and of the walls within ``wall_range`` (a wall is a blocker along its normal). At
the gap's middle the two bounding pursuers close at ``v_p + v_e cos(W / 2)``: the classical
encirclement rate (one pursuer, ``W = 2 pi``: ``v_p - v_e``; ``n`` pursuers evenly spread:
``v_p + v_e cos(pi / n)``). The group's predicted capture time is
``T_j = max(R - d_c, 0) / (v_p + v_e cos(W / 2))``, ``R`` the group's mean range and
``d_c`` the capture distance, capped at ``horizon`` (also when the rate is <= 0). An
evader left without a group (``focus``) is chased after the first predicted capture by that
group, from where it captured (one bearing: ``W = 2 pi`` plus its walls). The team's cost
is ``v_p (max_j T_j + weight * mean_j T_j)``: the capture distance until every evader is
caught, with a small weight on the groups' mean; the team payoff is its negative.

Every matrix is solved as an LP equilibrium by :class:`gutopt.tree.UtilityTree` (the
one-node tree of this level); the group's own formation and tactic come from the paper's
two-level tree (:func:`gutopt.pursuit.build_pursuit_gut`) in
:class:`gutopt.multi.controllers.MultiGUTPursuit`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from gutopt._validation import check_choice, check_integer, check_positive
from gutopt.geometry import shrunk
from gutopt.multi.state import MultiState
from gutopt.pursuit.evaders import EvaderSettings, escape_direction
from gutopt.tree import GameNode, UtilityTree

__all__ = [
    "JOINT_APPROACHES",
    "SPLITS",
    "GroupingModel",
    "GroupingSettings",
    "build_grouping_tree",
    "capture_time",
    "split_assignment",
    "widest_gap",
]

#: The team's splits (rows of the grouping game), in tie order.
SPLITS: tuple[str, ...] = ("balanced", "proximity", "threat", "focus")
#: The evaders' joint approaches (columns).
JOINT_APPROACHES: tuple[str, ...] = ("scatter", "together")
#: Name of the grouping node.
GROUPING_NODE = "grouping"


@dataclass(frozen=True)
class GroupingSettings:
    """Parameters of the grouping level.

    Parameters
    ----------
    max_group : int
        Group cap (>= 1), raised to ``ceil(P / E_free)`` when the team outnumbers it.
    capture_distance : float
        ``d_c`` [m], > 0.
    lookahead : float
        Prediction time of the evaders' joint approach [s], > 0.
    horizon : float
        Largest predicted capture time [s], > 0.
    wall_range : float
        Walls nearer than this to a predicted evader position block its escape [m], >= 0.
    mean_weight : float
        Weight of the groups' mean capture time against the slowest group's, >= 0.
    """

    max_group: int = 6
    capture_distance: float = 0.3
    lookahead: float = 2.0
    horizon: float = 120.0
    wall_range: float = 0.4
    mean_weight: float = 0.25

    def __post_init__(self) -> None:
        check_integer(self.max_group, "max_group", minimum=1)
        check_positive(self.capture_distance, "capture_distance", "m")
        check_positive(self.lookahead, "lookahead", "s")
        check_positive(self.horizon, "horizon", "s")
        check_positive(self.wall_range, "wall_range", "m", allow_zero=True)
        check_positive(self.mean_weight, "mean_weight", "1", allow_zero=True)


def widest_gap(bearings: NDArray[np.float64]) -> float:
    """Widest angular gap [rad] between bearings (``2 pi`` for one or none)."""
    if bearings.size <= 1:
        return 2.0 * math.pi
    b = np.sort(np.mod(bearings, 2.0 * math.pi))
    gaps = np.diff(np.append(b, b[0] + 2.0 * math.pi))
    return float(gaps.max())


def capture_time(
    pursuer_positions: NDArray[np.float64],
    evader_position: NDArray[np.float64],
    state: MultiState,
    settings: GroupingSettings,
) -> float:
    """Predicted capture time [s] of a group (2, n) on one evader position (2,).

    See the module notes: ``max(R - d_c, 0) / (v_p + v_e cos(W / 2))``, capped at the horizon.
    """
    e = evader_position
    d = pursuer_positions - e[:, None]
    ranges = np.hypot(d[0], d[1])
    bearings = [np.arctan2(d[1], d[0])]
    walls = state.box.wall_distances(e)
    near = walls < settings.wall_range
    if near.any():
        normals = np.array([math.pi, 0.0, -math.pi / 2.0, math.pi / 2.0])  # towards each wall
        bearings.append(normals[near])
    gap = widest_gap(np.concatenate(bearings))
    rate = state.pursuer_speed + state.evader_speed * math.cos(gap / 2.0)
    gap_range = max(float(ranges.mean()) - settings.capture_distance, 0.0)
    if gap_range == 0.0:
        return 0.0
    if rate <= 1e-9:
        return settings.horizon
    return min(gap_range / rate, settings.horizon)


def _cap(state: MultiState, settings: GroupingSettings) -> int:
    free = max(state.active.size, 1)
    return max(settings.max_group, -(-state.n_pursuers // free))


def _ease_order(dist: NDArray[np.float64]) -> NDArray[np.intp]:
    """Free-evader columns of ``dist`` (P, A) ordered by mean distance, easiest first."""
    return np.argsort(dist.mean(axis=0), kind="stable")


def _sized(dist: NDArray[np.float64], sizes: NDArray[np.intp]) -> NDArray[np.intp]:
    """Assign pursuers to columns with these group sizes (sum = P) at minimum total distance."""
    columns = np.repeat(np.arange(sizes.size), sizes)
    rows, cols = linear_sum_assignment(dist[:, columns])
    out = np.empty(dist.shape[0], dtype=np.intp)
    out[rows] = columns[cols]
    return out


def _largest_remainder(weights: NDArray[np.float64], total: int, cap: int) -> NDArray[np.intp]:
    """Integer sizes ~ weights summing to ``total``, each in [1, cap] (when total allows)."""
    n = weights.size
    floor = 1 if total >= n else 0
    sizes = np.full(n, floor, dtype=np.intp)
    left = total - sizes.sum()
    share = weights / weights.sum() * total
    for _ in range(left):
        room = sizes < cap
        deficit = np.where(room, share - sizes, -np.inf)
        sizes[int(np.argmax(deficit))] += 1
    return sizes


def split_assignment(split: str, state: MultiState, settings: GroupingSettings) -> NDArray[np.intp]:
    """Assign every pursuer to a free evader by ``split`` (see the module notes).

    Returns
    -------
    numpy.ndarray of int, shape (P,)
        The evader index (into ``state.evaders``) each pursuer chases.
    """
    check_choice(split, "split", SPLITS)
    active = state.active
    if active.size == 0:
        return np.full(state.n_pursuers, -1, dtype=np.intp)
    dist = state.distances()[:, active]
    p, a = dist.shape
    cap = _cap(state, settings)
    order = _ease_order(dist)
    sizes = np.zeros(a, dtype=np.intp)
    if split == "focus":
        left = p
        for j in order:
            sizes[j] = min(cap, left)
            left -= sizes[j]
    elif split == "balanced":
        sizes[:] = p // a
        sizes[order[: p % a]] += 1
    elif split == "threat":
        e = state.evader_positions[:, active]
        walls = np.array([np.min(state.box.wall_distances(e[:, k])) for k in range(a)])
        room = np.minimum(walls, 0.5) + np.minimum(dist.min(axis=0), 1.0)
        sizes = _largest_remainder(np.maximum(room, 1e-3), p, cap)
    else:  # proximity: one mandatory slot per evader (a bonus), cap - 1 optional ones
        bonus = 1e3 if p >= a else 0.0
        cols = np.repeat(np.arange(a), cap)
        cost = dist[:, cols].copy()
        cost[:, ::cap] -= bonus
        rows, chosen = linear_sum_assignment(cost)
        out = np.empty(p, dtype=np.intp)
        out[rows] = cols[chosen]
        return active[out]
    return active[_sized(dist, sizes)]


class GroupingModel:
    """Payoffs of the grouping game at a :class:`MultiState` (cached per state object).

    Parameters
    ----------
    settings : GroupingSettings
        Group cap, capture distance, look-ahead, horizon, walls, weights.
    evader_model : EvaderSettings
        The team's model of an evader's escape heading.
    """

    def __init__(
        self, settings: GroupingSettings | None = None, evader_model: EvaderSettings | None = None
    ) -> None:
        self.settings = settings or GroupingSettings()
        self.evader_model = evader_model or EvaderSettings()
        self._state: MultiState | None = None
        self._assignments: dict[str, NDArray[np.intp]] = {}
        self._predicted: NDArray[np.float64] | None = None

    def _prepare(self, state: MultiState) -> None:
        if state is self._state:
            return
        self._state = state
        self._assignments = {s: split_assignment(s, state, self.settings) for s in SPLITS}
        self._predicted = self.predicted_positions(state)

    def assignment(self, state: MultiState, split: str) -> NDArray[np.intp]:
        """Return the pursuers' evaders under ``split`` at ``state``, shape (P,)."""
        self._prepare(state)
        return self._assignments[check_choice(split, "split", SPLITS)].copy()

    def predicted_positions(self, state: MultiState) -> NDArray[np.float64]:
        """Predicted evader positions [m], shape (len(JOINT_APPROACHES), 2, E) (captured: still)."""
        ev, s = self.evader_model, self.settings
        e = state.evader_positions
        out = np.repeat(e[None].copy(), len(JOINT_APPROACHES), axis=0)
        active = state.active
        if active.size == 0:
            return out
        step = state.evader_speed * s.lookahead
        inner = shrunk(state.box, ev.wall_margin)
        centroid = e[:, active].mean(axis=1)
        for j in active.tolist():
            u = escape_direction(
                e[:, j],
                state.pursuer_positions,
                state.box,
                state.evader_speed,
                ev.escape,
                ev.wall_margin,
                ev.wall_influence,
            )
            out[0, :, j] = inner.clip(e[:, j] + step * u)
            gap = centroid - e[:, j]
            norm = math.hypot(gap[0], gap[1])
            move = min(step, norm)
            out[1, :, j] = e[:, j] if norm == 0.0 else inner.clip(e[:, j] + move * gap / norm)
        return out

    def group_times(
        self, state: MultiState, assignment: NDArray[np.intp], approach: int
    ) -> NDArray[np.float64]:
        """Predicted capture time [s] of every free evader under ``assignment``, shape (A,)."""
        self._prepare(state)
        assert self._predicted is not None
        s, pred = self.settings, self._predicted[approach]
        p = state.pursuer_positions
        active = state.active.tolist()
        times = {
            j: capture_time(p[:, assignment == j], pred[:, j], state, s)
            for j in active
            if np.any(assignment == j)
        }
        waiting = [j for j in active if j not in times]
        if waiting:
            first = min(times, key=lambda j: times[j]) if times else None
            for j in waiting:
                if first is None:
                    times[j] = s.horizon
                    continue
                start = pred[:, first][:, None]
                times[j] = min(times[first] + capture_time(start, pred[:, j], state, s), s.horizon)
        return np.array([times[j] for j in active])

    def cost(self, state: MultiState, assignment: NDArray[np.intp]) -> NDArray[np.float64]:
        """Return the expected capture distance [m] of ``assignment`` per approach, shape (2,)."""
        w = self.settings.mean_weight
        out = np.empty(len(JOINT_APPROACHES))
        for k in range(len(JOINT_APPROACHES)):
            t = self.group_times(state, assignment, k)
            out[k] = state.pursuer_speed * (t.max() + w * t.mean()) if t.size else 0.0
        return out

    def costs(self, state: MultiState) -> NDArray[np.float64]:
        """Return the grouping game's cost matrix [m], rows :data:`SPLITS`, columns approaches."""
        self._prepare(state)
        return np.stack([self.cost(state, self._assignments[s]) for s in SPLITS])

    def payoff(self, state: MultiState) -> NDArray[np.float64]:
        """Team payoff of the grouping game: ``-costs``."""
        return -self.costs(state)


def build_grouping_tree(model: GroupingModel, rule: str = "path") -> UtilityTree:
    """Build the grouping level as a one-node :class:`~gutopt.tree.UtilityTree` on ``model``."""
    root = GameNode(GROUPING_NODE, SPLITS, JOINT_APPROACHES, model.payoff)
    return UtilityTree(root, rule=rule)

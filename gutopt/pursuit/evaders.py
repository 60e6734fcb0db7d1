"""Evader policies: reactive approaches with random perturbations, and the random waypoint.

Every policy maps (evader pose, pursuer poses, time, box, ``numpy.random.Generator``) to a
desired planar velocity [m/s] whose norm never exceeds the evader's top speed ``v_e``. All
randomness comes from the generator passed in, so the same seed and the same sequence of
calls give the same trajectory. Policies keep internal state (goal, event clocks, mode):
call ``reset()`` before reusing one in a new episode; time must not go backwards.

Approaches (the GUT's level-1 evader strategies)
------------------------------------------------
- ``infiltrate``: head for a goal point (a fixed one, or random goals drawn in the box, a new
  one each time the current one is reached). The bearings of the pursuers within
  ``sensing_range`` split the circle around the evader into angular gaps. If the gap that
  contains the goal bearing is at least ``min_gap`` wide, the evader heads for the goal,
  but never closer than ``gap_clearance`` (or half the gap) to the gap's edges; otherwise it
  slips through the middle of the widest gap.
- ``escape``: of ``n_headings`` evenly spaced headings, take the one whose look-ahead point
  (``lookahead`` seconds at top speed) maximises ``min_i |point - pursuer_i| + wall_weight *
  min(clearance, wall_influence)``, where ``clearance`` is the point's signed distance to the
  box shrunk by ``wall_margin`` (negative outside, and then weighted ten times more). The
  wall term makes it slide along walls and leave corners instead of pinning itself there.

Perturbations (the GUT's level-2 evader strategies)
---------------------------------------------------
Events arrive as a Poisson process (rate per second). At each event a value is drawn and
applied for ``hold`` seconds: ``change_direction`` turns the heading by an angle drawn
uniformly in ``[-max_turn, max_turn]``; ``change_speed`` scales the speed by a factor drawn
uniformly in ``[min_speed_factor, 1]``.

Both approaches finally pass through a wall slide: within ``wall_influence`` of the box
shrunk by ``wall_margin`` the outward component of the heading is scaled down linearly to
zero at the margin, and the heading renormalised.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt import constants
from gutopt._validation import (
    as_array,
    check_choice,
    check_flag,
    check_instance,
    check_integer,
    check_number,
    check_positive,
    check_speed,
    fail,
)
from gutopt.geometry import Box, check_box, rotate, shrunk

#: Evader level-1 strategies, in the order the GUT lists them.
APPROACHES: tuple[str, ...] = ("infiltrate", "escape")
#: Evader level-2 strategies, in the order the GUT lists them.
PERTURBATIONS: tuple[str, ...] = ("change_direction", "change_speed")
#: Default evader top speed [m/s].
DEFAULT_EVADER_SPEED: float = 0.12


@dataclass(frozen=True)
class InfiltrateSettings:
    """Parameters of the ``infiltrate`` approach.

    Parameters
    ----------
    goal : tuple of float or None
        Fixed goal point [m]. ``None``: random goals, uniform in the box shrunk by
        ``goal_margin``, a new one each time the current one is reached.
    goal_radius : float
        The goal counts as reached within this distance [m], > 0.
    goal_margin : float
        Random goals keep this far from the walls [m], >= 0.
    sensing_range : float
        Only pursuers closer than this shape the gaps [m], > 0 (``inf`` allowed).
    min_gap : float
        Narrowest gap [rad] the evader still heads through towards its goal, in (0, 2 pi].
    gap_clearance : float
        Angular clearance [rad] kept from the gap's edges (capped at half the gap), >= 0.
    """

    goal: tuple[float, float] | None = None
    goal_radius: float = 0.15
    goal_margin: float = 0.3
    sensing_range: float = 1.0
    min_gap: float = math.pi / 3.0
    gap_clearance: float = math.pi / 6.0

    def __post_init__(self) -> None:
        if self.goal is not None:
            object.__setattr__(self, "goal", tuple(as_array(self.goal, "goal", (2,)).tolist()))
        check_positive(self.goal_radius, "goal_radius", "m")
        check_positive(self.goal_margin, "goal_margin", "m", allow_zero=True)
        if self.sensing_range != math.inf:
            check_positive(self.sensing_range, "sensing_range", "m")
        check_number(
            self.min_gap, "min_gap", "rad", minimum=0.0, maximum=2.0 * math.pi, open_minimum=True
        )
        check_positive(self.gap_clearance, "gap_clearance", "rad", allow_zero=True)


@dataclass(frozen=True)
class EscapeSettings:
    """Parameters of the ``escape`` approach.

    Parameters
    ----------
    n_headings : int
        Number of candidate headings, >= 4.
    lookahead : float
        Look-ahead time of the candidate points [s], > 0.
    wall_weight : float
        Weight of the wall clearance against the pursuer clearance [m/m], >= 0.
    """

    n_headings: int = 32
    lookahead: float = 1.5
    wall_weight: float = 1.0

    def __post_init__(self) -> None:
        check_integer(self.n_headings, "n_headings", minimum=4)
        check_positive(self.lookahead, "lookahead", "s")
        check_positive(self.wall_weight, "wall_weight", "m/m", allow_zero=True)


@dataclass(frozen=True)
class PerturbationSettings:
    """Random perturbations, see the module notes.

    Parameters
    ----------
    direction_rate : float
        Poisson rate of direction changes [1/s], >= 0.
    max_turn : float
        Largest heading change [rad], in [0, pi]; the expected absolute turn is half of it.
    speed_rate : float
        Poisson rate of speed changes [1/s], >= 0.
    min_speed_factor : float
        Smallest speed factor, in [0, 1]; the expected factor is ``(1 + min) / 2``.
    hold : float
        How long each perturbation lasts [s], > 0.
    """

    direction_rate: float = 0.5
    max_turn: float = math.pi / 2.0
    speed_rate: float = 0.5
    min_speed_factor: float = 0.3
    hold: float = 1.0

    def __post_init__(self) -> None:
        check_positive(self.direction_rate, "direction_rate", "1/s", allow_zero=True)
        check_positive(self.speed_rate, "speed_rate", "1/s", allow_zero=True)
        check_positive(self.hold, "hold", "s")
        check_number(self.max_turn, "max_turn", "rad", minimum=0.0, maximum=math.pi)
        check_number(self.min_speed_factor, "min_speed_factor", minimum=0.0, maximum=1.0)

    @property
    def expected_turn(self) -> float:
        """Expected absolute heading change of one event [rad]."""
        return self.max_turn / 2.0

    @property
    def expected_speed_factor(self) -> float:
        """Expected speed factor of one event [dimensionless]."""
        return (1.0 + self.min_speed_factor) / 2.0


@dataclass(frozen=True)
class EvaderSettings:
    """Everything a reactive evader needs.

    Parameters
    ----------
    speed : float
        Top speed ``v_e`` [m/s], in (0, 0.2].
    wall_margin : float
        The evader keeps its centre this far inside the box [m], >= 0.
    wall_influence : float
        Width of the band inside the margin where walls bend the heading [m], > 0.
    infiltrate, escape, perturbation :
        Parameters of the approaches and perturbations.
    switch_rate : float
        Poisson rate [1/s] at which :class:`SwitchingEvader` changes its mode, >= 0.
    """

    speed: float = DEFAULT_EVADER_SPEED
    wall_margin: float = 0.1
    wall_influence: float = 0.3
    infiltrate: InfiltrateSettings = field(default_factory=InfiltrateSettings)
    escape: EscapeSettings = field(default_factory=EscapeSettings)
    perturbation: PerturbationSettings = field(default_factory=PerturbationSettings)
    switch_rate: float = 0.1

    def __post_init__(self) -> None:
        check_speed(self.speed, "speed")
        check_positive(self.wall_margin, "wall_margin", "m", allow_zero=True)
        check_positive(self.wall_influence, "wall_influence", "m")
        check_positive(self.switch_rate, "switch_rate", "1/s", allow_zero=True)
        for name, kind in (
            ("infiltrate", InfiltrateSettings),
            ("escape", EscapeSettings),
            ("perturbation", PerturbationSettings),
        ):
            check_instance(getattr(self, name), name, kind)


@dataclass(frozen=True)
class EvaderMode:
    """The evader's current strategy pair, for logs.

    Attributes
    ----------
    approach : str
        ``"infiltrate"``, ``"escape"`` (or ``"random_waypoint"``).
    perturbation : str
        ``"change_direction"``, ``"change_speed"`` (or ``"none"``).
    """

    approach: str
    perturbation: str


# --------------------------------------------------------------------------- directions


def _unit(angle: float) -> NDArray[np.float64]:
    return np.array([math.cos(angle), math.sin(angle)])


def _clamp01(value: float) -> float:
    """``np.minimum(np.maximum(value, 0.0), 1.0)`` of one finite float (-0.0 gives 0.0 too)."""
    value = value if value > 0.0 else 0.0
    return value if value < 1.0 else 1.0


def slide_off_walls(
    position: NDArray[np.float64],
    direction: NDArray[np.float64],
    box: Box,
    margin: float,
    influence: float,
) -> NDArray[np.float64]:
    """Bend a unit heading off the walls (see the module notes).

    Parameters
    ----------
    position : numpy.ndarray, shape (2,)
        Evader position [m].
    direction : numpy.ndarray, shape (2,)
        Unit heading vector.
    box : Box
        The arena [m].
    margin, influence : float
        Wall margin and width of the influence band [m].

    Returns
    -------
    numpy.ndarray, shape (2,)
        A unit vector, or the inward direction if the heading pointed straight into a wall
        on which the evader already sits.
    """
    inner = shrunk(box, margin)
    # Python floats: the numbers of the elementwise numpy form (clamp, scale, normalise)
    x, y = float(position[0]), float(position[1])
    ox, oy = float(direction[0]), float(direction[1])
    if ox < 0.0:
        ox *= _clamp01((x - inner.xmin) / influence)
    elif ox > 0.0:
        ox *= _clamp01((inner.xmax - x) / influence)
    if oy < 0.0:
        oy *= _clamp01((y - inner.ymin) / influence)
    elif oy > 0.0:
        oy *= _clamp01((inner.ymax - y) / influence)
    norm = math.hypot(ox, oy)
    if norm > 1e-9:
        return np.array((ox / norm, oy / norm))
    inward = inner.clip(position) - position
    if math.hypot(*inward) > 1e-12:
        return inward / math.hypot(*inward)
    centre = np.array([(box.xmin + box.xmax) / 2.0, (box.ymin + box.ymax) / 2.0]) - position
    n = math.hypot(*centre)
    return centre / n if n > 1e-12 else np.array([1.0, 0.0])


def angular_gaps(
    evader_position: ArrayLike, pursuer_positions: ArrayLike, sensing_range: float = math.inf
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Angular gaps between the pursuers as seen from the evader.

    Parameters
    ----------
    evader_position : array_like, shape (2,)
        Evader position [m].
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m], N >= 0.
    sensing_range : float
        Only pursuers closer than this count [m].

    Returns
    -------
    starts, widths : numpy.ndarray, shape (K,)
        Gap ``k`` runs counter-clockwise from bearing ``starts[k]`` [rad] (a pursuer's
        bearing, ascending) over ``widths[k]`` [rad]; the widths sum to ``2 pi``. Empty when
        no pursuer is within range.
    """
    starts, widths = _gaps(evader_position, pursuer_positions, sensing_range)
    return np.array(starts, dtype=float), np.array(widths, dtype=float)


def _gaps(
    evader_position: ArrayLike, pursuer_positions: ArrayLike, sensing_range: float
) -> tuple[list[float], list[float]]:
    """:func:`angular_gaps` as lists: numpy's bearings, sorted and differenced in Python."""
    e = np.asarray(evader_position, dtype=float)
    p = np.asarray(pursuer_positions, dtype=float).reshape(2, -1)
    if p.shape[1] <= _SCALAR_GAPS and (
        sensing_range == math.inf or _RANGE_LOW < sensing_range < _RANGE_HIGH
    ):
        b = sorted(_near_bearings(float(e[0]), float(e[1]), p, sensing_range))
    else:
        rel = p - e[:, None]
        near = np.hypot(rel[0], rel[1]) < sensing_range
        b = sorted(np.arctan2(rel[1, near], rel[0, near]).tolist())
    if not b:
        return b, []
    # np.diff(np.append(b, b[0] + 2 pi)): the same subtractions
    ends = [*b[1:], b[0] + 2.0 * np.pi]
    return b, [end - start for start, end in zip(b, ends, strict=True)]


#: Up to this many pursuers :func:`_gaps` selects the near ones in Python floats.
_SCALAR_GAPS = 24

#: Relative margin of the squared-distance test of :func:`_near_bearings`: far more than
#: ``dx^2 + dy^2`` and ``hypot(dx, dy)^2`` can differ (a few ulps), far less than anything
#: else (squared distances this close to the range's square go to ``numpy.hypot``).
_RANGE_MARGIN = 1e-9


#: Ranges [m] whose square is a normal float with room: there the margin is relative.
_RANGE_LOW, _RANGE_HIGH = 1e-140, 1e140


def _near_bearings(
    ex: float, ey: float, p: NDArray[np.float64], sensing_range: float
) -> list[float]:
    """``arctan2(dy, dx)`` of the pursuers with ``hypot(dx, dy) < sensing_range`` (in order).

    ``dx = px - ex`` and ``dy = py - ey`` are numpy's differences (one subtraction each);
    a pursuer is in range by ``dx^2 + dy^2`` where that is clearly inside or outside the
    range's square (by a relative 1e-9), else by ``numpy.hypot`` itself, so the selection
    is numpy's; the bearings are ``numpy.arctan2``'s.  ``sensing_range`` is ``inf`` or in
    ``(_RANGE_LOW, _RANGE_HIGH)`` (its square a normal float).
    """
    xs, ys = p.tolist()
    inner = outer = sensing_range * sensing_range
    if math.isfinite(inner):
        inner *= 1.0 - _RANGE_MARGIN
        outer *= 1.0 + _RANGE_MARGIN
    near_x, near_y = [], []
    for px, py in zip(xs, ys, strict=True):
        dx, dy = px - ex, py - ey
        d = dx * dx + dy * dy
        if d < inner or (d <= outer and bool(np.hypot(dx, dy) < sensing_range)):
            near_x.append(dx)
            near_y.append(dy)
    if not near_x:
        return []
    return np.arctan2(near_y, near_x).tolist()


def widest_gap_direction(
    evader_position: ArrayLike, pursuer_positions: ArrayLike, sensing_range: float = math.inf
) -> NDArray[np.float64] | None:
    """Return the unit bisector of the widest angular gap, ``None`` if no pursuer is in range.

    Exact ties go to the gap with the smallest starting bearing.
    """
    starts, widths = angular_gaps(evader_position, pursuer_positions, sensing_range)
    if starts.size == 0:
        return None
    k = int(np.argmax(widths))
    return _unit(float(starts[k] + widths[k] / 2.0))


def infiltrate_direction(
    evader_position: ArrayLike,
    pursuer_positions: ArrayLike,
    goal: ArrayLike,
    settings: InfiltrateSettings = InfiltrateSettings(),
) -> NDArray[np.float64]:
    """Return the unit heading of the ``infiltrate`` approach, before the wall slide.

    Parameters
    ----------
    evader_position : array_like, shape (2,)
        Evader position [m].
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m], N >= 0.
    goal : array_like, shape (2,)
        The goal point [m].
    settings : InfiltrateSettings
        Gap rule parameters.

    Returns
    -------
    numpy.ndarray, shape (2,)
        Unit heading (the goal bearing clamped into its gap, or the widest gap's bisector);
        ``[1, 0]`` if the evader sits exactly on its goal and no pursuer is near.
    """
    e = np.asarray(evader_position, dtype=float)
    g = np.asarray(goal, dtype=float) - e
    goal_bearing = math.atan2(g[1], g[0])
    starts, widths = _gaps(e, pursuer_positions, settings.sensing_range)
    if not starts:
        return _unit(goal_bearing)
    # Python floats: ``%`` is np.mod's, the clamps np.clip's, the first maximum argmax's
    two_pi = 2.0 * np.pi
    offsets = [(goal_bearing - start) % two_pi for start in starts]
    widest = widths.index(max(widths))
    j = next((i for i, (o, w) in enumerate(zip(offsets, widths, strict=True)) if o < w), widest)
    if widths[j] >= settings.min_gap:
        c = min(settings.gap_clearance, widths[j] / 2.0)
        offset = offsets[j] if offsets[j] > c else c
        offset = offset if offset < widths[j] - c else widths[j] - c
        return _unit(starts[j] + offset)
    return _unit(starts[widest] + widths[widest] / 2.0)


@functools.lru_cache(maxsize=8)
def heading_units(n_headings: int) -> NDArray[np.float64]:
    """Return the escape candidates' unit vectors (2, n), at angles ``2 pi k / n`` (read-only).

    Parameters
    ----------
    n_headings : int
        Number of candidate headings, evenly spaced from 0 rad.
    """
    angles = 2.0 * np.pi * np.arange(n_headings) / n_headings
    units = np.vstack((np.cos(angles), np.sin(angles)))
    units.setflags(write=False)
    return units


@functools.lru_cache(maxsize=16)
def _reach(n_headings: int, distance: float) -> NDArray[np.float64]:
    """``distance * heading_units(n_headings)`` [m] (read-only, cached: the same numbers)."""
    reach = distance * heading_units(n_headings)
    reach.setflags(write=False)
    return reach


@functools.lru_cache(maxsize=16)
def _corners(box: Box, margin: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``[[xmin], [ymin]]`` and ``[[xmax], [ymax]]`` [m] of ``box`` shrunk by ``margin``.

    Read-only and cached (boxes are frozen).
    """
    inner = shrunk(box, margin)
    low = np.array([[inner.xmin], [inner.ymin]])
    high = np.array([[inner.xmax], [inner.ymax]])
    low.setflags(write=False)
    high.setflags(write=False)
    return low, high


def escape_direction(
    evader_position: ArrayLike,
    pursuer_positions: ArrayLike,
    box: Box,
    speed: float,
    settings: EscapeSettings = EscapeSettings(),
    wall_margin: float = 0.1,
    wall_influence: float = 0.3,
) -> NDArray[np.float64]:
    """Return the unit heading of the ``escape`` approach (see the module notes).

    Parameters
    ----------
    evader_position : array_like, shape (2,)
        Evader position [m].
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m], N >= 0.
    box : Box
        The arena [m].
    speed : float
        Evader speed used for the look-ahead points [m/s].
    settings : EscapeSettings
        Candidate headings, look-ahead, wall weight.
    wall_margin, wall_influence : float
        Wall margin and the clearance [m] beyond which walls stop mattering.

    Returns
    -------
    numpy.ndarray, shape (2,)
        Unit heading; exact score ties go to the lowest candidate angle from 0.
    """
    e = np.asarray(evader_position, dtype=float)
    p = np.asarray(pursuer_positions, dtype=float).reshape(2, -1)
    units = heading_units(settings.n_headings)
    pts = e[:, None] + _reach(settings.n_headings, speed * settings.lookahead)
    if p.shape[1]:
        diff = pts[:, None, :] - p[:, :, None]  # (2, N, headings): a reduction over rows
        clear = np.minimum.reduce(np.hypot(diff[0], diff[1]), axis=0)
    else:
        clear = np.zeros(units.shape[1])
    low, high = _corners(box, wall_margin)
    # min(min(x - xmin, xmax - x), min(y - ymin, ymax - y)), both coordinates at once
    sides = np.minimum(pts - low, high - pts)
    wall = np.minimum(sides[0], sides[1])
    w = settings.wall_weight
    score = clear + w * np.minimum(wall, wall_influence) + 10.0 * w * np.minimum(wall, 0.0)
    return units[:, int(score.argmax())].copy()


# ------------------------------------------------------------------------------ policies


@runtime_checkable
class EvaderPolicy(Protocol):
    """What the closed loop needs from an evader."""

    @property
    def mode(self) -> EvaderMode:
        """The current strategy pair."""
        ...

    def reset(self) -> None:
        """Forget all internal state (goal, clocks, mode) before a new episode."""
        ...

    def velocity(
        self,
        evader_pose: ArrayLike,
        pursuer_poses: ArrayLike,
        time: float,
        box: Box,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Desired planar velocity [m/s], shape (2,), norm <= the top speed."""
        ...


def _check_call(
    evader_pose: ArrayLike,
    pursuer_poses: ArrayLike,
    time: float,
    box: Box,
    rng: np.random.Generator,
    last_time: float | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    e = as_array(evader_pose, "evader_pose", (3,))
    p = as_array(pursuer_poses, "pursuer_poses", (3, None))
    t = check_number(time, "time", "s")
    if last_time is not None and t < last_time:
        fail("time", f">= the last call's {last_time} s (call reset() first)", time)
    check_box(box)
    check_instance(rng, "rng", np.random.Generator, "a numpy.random.Generator")
    return e, p, t


class _Perturbation:
    """Poisson clock and current value of one perturbation kind."""

    def __init__(self, kind: str, settings: PerturbationSettings) -> None:
        self.kind = kind
        self.settings = settings
        self.rate = settings.direction_rate if kind == "change_direction" else settings.speed_rate
        self.restart()

    def restart(self) -> None:
        self.next_event: float | None = None
        self.until = -math.inf
        self.value = 0.0

    def _draw(self, rng: np.random.Generator) -> float:
        s = self.settings
        if self.kind == "change_direction":
            return float(rng.uniform(-s.max_turn, s.max_turn))
        return float(rng.uniform(s.min_speed_factor, 1.0))

    def update(self, time: float, rng: np.random.Generator) -> tuple[float, float]:
        """Return ``(turn [rad], speed factor)`` at ``time`` [s]."""
        if self.rate > 0.0:
            if self.next_event is None:
                self.next_event = time + float(rng.exponential(1.0 / self.rate))
            while time >= self.next_event:
                self.value = self._draw(rng)
                self.until = self.next_event + self.settings.hold
                self.next_event += float(rng.exponential(1.0 / self.rate))
        if time >= self.until:
            return 0.0, 1.0
        if self.kind == "change_direction":
            return self.value, 1.0
        return 0.0, self.value


class ReactiveEvader:
    """An evader with a fixed (approach, perturbation) mode.

    Parameters
    ----------
    approach : str
        ``"infiltrate"`` or ``"escape"``.
    perturbation : str
        ``"change_direction"`` or ``"change_speed"``.
    settings : EvaderSettings
        Speed and all behaviour parameters.
    """

    def __init__(
        self,
        approach: str = "escape",
        perturbation: str = "change_direction",
        settings: EvaderSettings | None = None,
    ) -> None:
        self.settings = settings if settings is not None else EvaderSettings()
        check_instance(self.settings, "settings", EvaderSettings)
        self._mode = EvaderMode(
            approach=check_choice(approach, "approach", APPROACHES),
            perturbation=check_choice(perturbation, "perturbation", PERTURBATIONS),
        )
        self._initial_mode = self._mode
        self.reset()

    @property
    def mode(self) -> EvaderMode:
        """The current strategy pair."""
        return self._mode

    @property
    def goal(self) -> NDArray[np.float64] | None:
        """The current infiltration goal [m], ``None`` before the first infiltrate step."""
        return None if self._goal is None else self._goal.copy()

    def reset(self) -> None:
        """Forget goal, clocks and time."""
        self._mode = self._initial_mode
        self._goal: NDArray[np.float64] | None = None
        self._last_time: float | None = None
        self._perturbations = {
            k: _Perturbation(k, self.settings.perturbation) for k in PERTURBATIONS
        }

    def _update_mode(self, time: float, rng: np.random.Generator) -> None:
        """Update the mode at ``time`` [s]; a fixed mode never changes (hook for subclasses)."""

    def _set_mode(self, mode: EvaderMode) -> None:
        if mode.perturbation != self._mode.perturbation:
            self._perturbations[mode.perturbation].restart()
        self._mode = mode

    def _goal_for(self, e: NDArray[np.float64], box: Box, rng: np.random.Generator) -> NDArray:
        s = self.settings.infiltrate
        if s.goal is not None:
            self._goal = box.clip(np.array(s.goal))
            return self._goal
        # (math.dist of the floats: its value on the arrays, without numpy's scalars)
        if self._goal is None or math.dist(e.tolist(), self._goal.tolist()) <= s.goal_radius:
            region = shrunk(box, min(s.goal_margin, 0.49 * min(box.width, box.height)))
            self._goal = np.array(
                [rng.uniform(region.xmin, region.xmax), rng.uniform(region.ymin, region.ymax)]
            )
        return self._goal

    def velocity(
        self,
        evader_pose: ArrayLike,
        pursuer_poses: ArrayLike,
        time: float,
        box: Box,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Desired velocity [m/s], shape (2,), norm <= ``settings.speed``.

        Parameters
        ----------
        evader_pose : array_like, shape (3,)
            Evader pose x [m], y [m], theta [rad].
        pursuer_poses : array_like, shape (3, N)
            Pursuer poses, N >= 0.
        time : float
            Current time [s], non-decreasing between calls.
        box : Box
            The arena [m].
        rng : numpy.random.Generator
            Source of every random draw.
        """
        e, p, t = _check_call(evader_pose, pursuer_poses, time, box, rng, self._last_time)
        return self._velocity(e, p, t, box, rng)

    def trusted_velocity(
        self,
        evader_pose: NDArray[np.float64],
        pursuer_poses: NDArray[np.float64],
        time: float,
        box: Box,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """:meth:`velocity` on a closed loop's own arrays, without re-validating them.

        The loops' fast path: ``evader_pose`` (3,) and ``pursuer_poses`` (3, N) finite
        float64 arrays, ``time`` a float [s], ``box`` a valid :class:`Box` and ``rng`` a
        Generator; only the clock (non-decreasing) is checked. The same numbers as
        :meth:`velocity` to the last bit (the same operations on equal copies; tested).
        """
        if self._last_time is not None and time < self._last_time:
            _check_call(evader_pose, pursuer_poses, time, box, rng, self._last_time)
        # (no copies: the policy neither writes into nor keeps the arrays it is given)
        return self._velocity(evader_pose, pursuer_poses, time, box, rng)

    def _velocity(
        self,
        e: NDArray[np.float64],
        p: NDArray[np.float64],
        t: float,
        box: Box,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        self._last_time = t
        self._update_mode(t, rng)
        s = self.settings
        ex, pxy = e[:2], p[:2]
        if self._mode.approach == "infiltrate":
            direction = infiltrate_direction(ex, pxy, self._goal_for(ex, box, rng), s.infiltrate)
        else:
            direction = escape_direction(
                ex, pxy, box, s.speed, s.escape, s.wall_margin, s.wall_influence
            )
        turn, factor = self._perturbations[self._mode.perturbation].update(t, rng)
        if turn:
            direction = rotate(direction, turn)
        direction = slide_off_walls(ex, direction, box, s.wall_margin, s.wall_influence)
        return s.speed * factor * direction


class SwitchingEvader(ReactiveEvader):
    """The default evader: switches between the four (approach, perturbation) pairs.

    Switches arrive as a Poisson process of rate ``settings.switch_rate`` [1/s]; each switch
    draws uniformly among the three other pairs. The first mode is ``initial_mode`` or, if
    ``None``, drawn uniformly at the first call.

    Parameters
    ----------
    settings : EvaderSettings
        Speed, behaviour parameters and the switch rate.
    initial_mode : EvaderMode or None
        Mode at the start of an episode.
    """

    def __init__(
        self, settings: EvaderSettings | None = None, initial_mode: EvaderMode | None = None
    ) -> None:
        self._pairs = [
            EvaderMode(approach=a, perturbation=b) for a in APPROACHES for b in PERTURBATIONS
        ]
        if initial_mode is not None and initial_mode not in self._pairs:
            fail("initial_mode", f"one of {self._pairs}", initial_mode)
        self._requested = initial_mode
        start = initial_mode if initial_mode is not None else self._pairs[0]
        super().__init__(start.approach, start.perturbation, settings)

    def reset(self) -> None:
        """Forget goal, clocks, time and mode."""
        super().reset()
        self._next_switch: float | None = None

    def _update_mode(self, time: float, rng: np.random.Generator) -> None:
        rate = self.settings.switch_rate
        if self._next_switch is None:
            if self._requested is None:
                self._set_mode(self._pairs[int(rng.integers(len(self._pairs)))])
            self._next_switch = time + float(rng.exponential(1.0 / rate)) if rate > 0 else math.inf
        while time >= self._next_switch:
            others = [m for m in self._pairs if m != self._mode]
            self._set_mode(others[int(rng.integers(len(others)))])
            self._next_switch += float(rng.exponential(1.0 / rate))


@dataclass(frozen=True)
class RandomWaypointSettings:
    """The original scripts' evader, made seedable and arena-aware.

    Parameters
    ----------
    speed : float
        Top speed [m/s], in (0, 0.2] (the scripts used 0.1).
    region : Box
        Waypoints are drawn uniformly here, intersected with the box shrunk by ``margin``
        [m]. The scripts drew y in [-1.4, 1.4] on a 2 m tall arena; the default keeps their
        x range and clips y to [-0.9, 0.9].
    period : float
        A new waypoint every ``period`` seconds [s]; default 20 control steps.
    gain : float
        Proportional gain from waypoint error to velocity [1/s], > 0.
    margin : float
        Wall margin of the waypoints [m], >= 0.
    clip_to_box : bool
        Draw the waypoints in ``region`` intersected with the box shrunk by ``margin``
        (default). ``False`` draws them in ``region`` as it is, as the scripts did with
        ``Box(-1.4, 1.4, -1.4, 1.4)``: a waypoint beyond a wall sends the evader against it,
        where the barrier certificate's boundary rows stop it.
    """

    speed: float = DEFAULT_EVADER_SPEED
    region: Box = field(default_factory=lambda: Box(-1.4, 1.4, -0.9, 0.9))
    period: float = 20 * constants.DT
    gain: float = 1.0
    margin: float = 0.1
    clip_to_box: bool = True

    def __post_init__(self) -> None:
        check_speed(self.speed, "speed")
        check_box(self.region, "region")
        check_positive(self.period, "period", "s")
        check_positive(self.gain, "gain", "1/s")
        check_positive(self.margin, "margin", "m", allow_zero=True)
        object.__setattr__(self, "clip_to_box", check_flag(self.clip_to_box, "clip_to_box"))


#: The authors' scripts' evader: 0.1 m/s toward a waypoint drawn uniformly in [-1.4, 1.4]^2
#: (beyond the 2 m tall arena's walls too) every 20 control steps, ignoring the pursuers;
#: velocity = waypoint - position, clipped to the top speed (gain 1/s).
AUTHORS_WAYPOINT_SETTINGS = RandomWaypointSettings(
    speed=0.1, region=Box(-1.4, 1.4, -1.4, 1.4), clip_to_box=False
)


class RandomWaypointEvader:
    """Random-waypoint evader of the original scripts (no reaction to the pursuers).

    Parameters
    ----------
    settings : RandomWaypointSettings
        Speed, waypoint region and period.
    """

    def __init__(self, settings: RandomWaypointSettings | None = None) -> None:
        self.settings = settings if settings is not None else RandomWaypointSettings()
        check_instance(self.settings, "settings", RandomWaypointSettings)
        self.reset()

    @property
    def mode(self) -> EvaderMode:
        """Always ``EvaderMode(approach="random_waypoint", perturbation="none")``."""
        return EvaderMode(approach="random_waypoint", perturbation="none")

    @property
    def waypoint(self) -> NDArray[np.float64] | None:
        """The current waypoint [m]."""
        return None if self._waypoint is None else self._waypoint.copy()

    def reset(self) -> None:
        """Forget the waypoint and the clock."""
        self._waypoint: NDArray[np.float64] | None = None
        self._next_change = -math.inf
        self._last_time: float | None = None

    def velocity(
        self,
        evader_pose: ArrayLike,
        pursuer_poses: ArrayLike,
        time: float,
        box: Box,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """Desired velocity [m/s] towards the current waypoint, norm <= ``settings.speed``.

        Parameters are those of :meth:`ReactiveEvader.velocity`; the pursuers are ignored.
        """
        e, _, t = _check_call(evader_pose, pursuer_poses, time, box, rng, self._last_time)
        return self._velocity(e, t, box, rng)

    def trusted_velocity(
        self,
        evader_pose: NDArray[np.float64],
        pursuer_poses: NDArray[np.float64],
        time: float,
        box: Box,
        rng: np.random.Generator,
    ) -> NDArray[np.float64]:
        """:meth:`velocity` on a closed loop's own arrays, without re-validating them.

        See :meth:`ReactiveEvader.trusted_velocity`: only the clock is checked.
        """
        if self._last_time is not None and time < self._last_time:
            _check_call(evader_pose, pursuer_poses, time, box, rng, self._last_time)
        return self._velocity(np.array(evader_pose), time, box, rng)

    def _velocity(
        self, e: NDArray[np.float64], t: float, box: Box, rng: np.random.Generator
    ) -> NDArray[np.float64]:
        self._last_time = t
        s = self.settings
        if self._waypoint is None or t >= self._next_change - 1e-9:
            lo = np.array([s.region.xmin, s.region.ymin])
            hi = np.array([s.region.xmax, s.region.ymax])
            if s.clip_to_box:
                inner = shrunk(box, s.margin)
                lo = np.maximum(lo, [inner.xmin, inner.ymin])
                hi = np.minimum(hi, [inner.xmax, inner.ymax])
                hi = np.maximum(lo, hi)
            first = self._waypoint is None
            self._waypoint = rng.uniform(lo, hi)
            self._next_change = (t if first else self._next_change) + s.period
            while self._next_change <= t + 1e-9:
                self._next_change += s.period
        v = s.gain * (self._waypoint - e[:2])
        n = math.hypot(v[0], v[1])
        return v * (s.speed / n) if n > s.speed else v

"""Pursuit formations: circle and semicircle slots around the evader, and slot assignment.

Conventions
-----------
Positions are columns of ``(2, N)`` arrays in metres. Slot ``k`` of a formation has a fixed
angular place (the circle's slot ``k`` sits at angle ``2 pi k / n`` in the world frame, the
semicircle's slots run counter-clockwise from one end of the arc to the other), so slot
indices stay meaningful while the evader moves and an assignment can be kept between calls.

Radius schedule
---------------
Both formations close in at ``shrink_rate`` from ``initial_radius`` down to a floor,
``r(t) = max(r_floor, initial_radius - shrink_rate * t)``, where ``r_floor`` is the largest of
``min_radius``, ``safety_distance`` (a slot may not sit on the evader) and the radius at which
neighbouring slots are ``safety_distance`` apart (``safety_distance / (2 sin(dphi / 2))`` with
``dphi`` the angle between neighbouring slots).

Assignment hysteresis
---------------------
:func:`assign_slots` solves the linear assignment problem (``scipy.optimize.linear_sum_assignment``)
on the pursuer-to-slot distances (minimum total travel). Given the previous assignment, it keeps
it unless the optimum is shorter by more than
``max(reassign_threshold, reassign_fraction * previous_total)``: small gains do not make the
pursuers swap slots every control step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from gutopt._validation import (
    as_array,
    check_choice,
    check_instance,
    check_integer,
    check_positive,
    fail,
)
from gutopt.geometry import ARENA, Box, check_box, shrunk

#: The formation kinds, in the order the GUT's level 1 lists them.
FORMATIONS: tuple[str, ...] = ("circle", "semicircle")

#: Inward unit normals of the walls, in :meth:`gutopt.geometry.Box.wall_distances` order
#: ``[xmin, xmax, ymin, ymax]``.
WALL_NORMALS: NDArray[np.float64] = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]])
WALL_NORMALS.setflags(write=False)


@dataclass(frozen=True)
class FormationSettings:
    """Geometry and bookkeeping of the formations.

    Parameters
    ----------
    initial_radius : float
        Radius at schedule time 0 [m], >= ``min_radius``.
    shrink_rate : float
        Rate at which the radius closes in [m/s], >= 0. With the defaults the radius is
        below the default capture distance (0.3 m) after 5 s and at its floor after 7.5 s.
    min_radius : float
        Smallest radius asked for [m], > 0. Keep it below the capture distance (0.3 m by
        default) or a formation at its floor never captures.
    safety_distance : float
        Minimum distance between two slots and between a slot and the evader [m], > 0. The
        default is the effective pair distance of the Robotarium's unicycle barrier
        (0.12 m + 2 x 0.03 m projection distance).
    margin : float
        Slots are clipped into the box shrunk by this much [m], >= 0.
    reassign_threshold : float
        Absolute hysteresis of the slot assignment [m of total travel], >= 0.
    reassign_fraction : float
        Relative hysteresis of the slot assignment (fraction of the previous total travel), >= 0.
    wall_hysteresis : float
        The semicircle keeps its back to the previous wall until another wall is nearer by more
        than this [m], >= 0.
    """

    initial_radius: float = 0.5
    shrink_rate: float = 0.04
    min_radius: float = 0.2
    safety_distance: float = 0.18
    margin: float = 0.1
    reassign_threshold: float = 0.05
    reassign_fraction: float = 0.1
    wall_hysteresis: float = 0.1

    def __post_init__(self) -> None:
        check_positive(self.initial_radius, "initial_radius", "m")
        check_positive(self.shrink_rate, "shrink_rate", "m/s", allow_zero=True)
        check_positive(self.min_radius, "min_radius", "m")
        check_positive(self.safety_distance, "safety_distance", "m")
        check_positive(self.margin, "margin", "m", allow_zero=True)
        check_positive(self.reassign_threshold, "reassign_threshold", "m", allow_zero=True)
        check_positive(self.reassign_fraction, "reassign_fraction", "1", allow_zero=True)
        check_positive(self.wall_hysteresis, "wall_hysteresis", "m", allow_zero=True)
        if self.initial_radius < self.min_radius:
            fail("initial_radius", f">= min_radius ({self.min_radius} m)", self.initial_radius)


DEFAULT_FORMATION_SETTINGS = FormationSettings()


def _check_n(n_pursuers: int) -> int:
    return check_integer(n_pursuers, "n_pursuers", minimum=1)


def slot_spacing(n_pursuers: int, kind: str) -> float:
    """Angle between neighbouring slots [rad]; ``inf`` for a single slot."""
    n = _check_n(n_pursuers)
    check_choice(kind, "kind", FORMATIONS)
    if n == 1:
        return math.inf
    return 2.0 * math.pi / n if kind == "circle" else math.pi / (n - 1)


def radius_floor(
    n_pursuers: int, kind: str, settings: FormationSettings = DEFAULT_FORMATION_SETTINGS
) -> float:
    """Smallest admissible formation radius [m], see the module notes."""
    spacing = slot_spacing(n_pursuers, kind)
    floor = max(settings.min_radius, settings.safety_distance)
    if math.isfinite(spacing):
        floor = max(floor, settings.safety_distance / (2.0 * math.sin(spacing / 2.0)))
    return floor


def formation_radius(
    n_pursuers: int,
    kind: str,
    elapsed: float,
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
) -> float:
    """Radius [m] of the schedule after ``elapsed`` seconds (>= 0), see the module notes."""
    t = check_positive(elapsed, "elapsed", "s", allow_zero=True)
    floor = radius_floor(n_pursuers, kind, settings)
    return max(floor, settings.initial_radius - settings.shrink_rate * t)


def nearest_wall(
    position: ArrayLike, box: Box = ARENA, previous: int | None = None, hysteresis: float = 0.0
) -> int:
    """Index of the wall nearest to ``position`` in ``[xmin, xmax, ymin, ymax]`` order.

    Parameters
    ----------
    position : array_like, shape (2,)
        A point [m].
    box : Box
        The arena [m].
    previous : int or None
        The wall chosen last time; it is kept unless another wall is nearer by more than
        ``hysteresis``.
    hysteresis : float
        See ``previous`` [m].

    Returns
    -------
    int
        Wall index; exact ties go to the lowest index.
    """
    center = as_array(position, "position", (2,))[:, None]
    return int(_nearest_walls(center, box, previous, hysteresis)[0])


def _nearest_walls(
    centers: NDArray[np.float64], box: Box, previous: int | None, hysteresis: float
) -> NDArray[np.intp]:
    """Vectorised :func:`nearest_wall` over the columns of ``centers`` (2, K)."""
    d = np.vstack(
        (centers[0] - box.xmin, box.xmax - centers[0], centers[1] - box.ymin, box.ymax - centers[1])
    )
    idx = np.argmin(d, axis=0)
    if previous is not None:
        if previous not in (0, 1, 2, 3):
            fail("previous wall", "0, 1, 2, 3 or None", previous)
        keep = d[previous] - d[idx, np.arange(idx.size)] <= hysteresis
        idx = np.where(keep, previous, idx)
    return idx


@dataclass(frozen=True)
class FormationGeometry:
    """Slots of one formation around the evader (slot order, before assignment).

    Attributes
    ----------
    kind : str
        ``"circle"`` or ``"semicircle"``.
    center : numpy.ndarray, shape (2,)
        The evader position the slots surround [m].
    radius : float
        Formation radius [m].
    slots : numpy.ndarray, shape (2, n)
        Slot positions after clipping into the box shrunk by the margin [m].
    clipped : numpy.ndarray of bool, shape (2, n)
        Which slot coordinates the clipping moved.
    open_direction : float
        Semicircle: direction [rad] from the evader towards the middle of the arc, i.e. away
        from its wall. Circle: angle of slot 0 [rad], always 0.
    wall : int or None
        Semicircle: index of the wall at the evader's back (``[xmin, xmax, ymin, ymax]``).
        Circle: ``None``.
    radius_rate : float
        Time derivative of the radius at this instant [m/s]: ``-shrink_rate`` while closing in,
        0 at the floor.
    """

    kind: str
    center: NDArray[np.float64]
    radius: float
    slots: NDArray[np.float64]
    clipped: NDArray[np.bool_]
    open_direction: float
    wall: int | None
    radius_rate: float


def _schedule(
    n: int, kind: str, elapsed: float, settings: FormationSettings
) -> tuple[float, float]:
    radius = formation_radius(n, kind, elapsed, settings)
    closing = settings.initial_radius - settings.shrink_rate * elapsed > radius_floor(
        n, kind, settings
    )
    return radius, (-settings.shrink_rate if closing else 0.0)


def circle(
    evader_position: ArrayLike,
    n_pursuers: int,
    elapsed: float = 0.0,
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
    box: Box = ARENA,
) -> FormationGeometry:
    """Slots evenly spaced on a circle around the evader.

    Parameters
    ----------
    evader_position : array_like, shape (2,)
        Evader position [m].
    n_pursuers : int
        Number of slots n >= 1.
    elapsed : float
        Time on the radius schedule [s], >= 0.
    settings : FormationSettings
        Radius schedule, margin.
    box : Box
        The arena [m]; slots are clipped into it shrunk by ``settings.margin``.

    Returns
    -------
    FormationGeometry
        Slot ``k`` at angle ``2 pi k / n`` [rad] from the evader.
    """
    center = as_array(evader_position, "evader_position", (2,))
    return _geometry("circle", center, _check_n(n_pursuers), elapsed, settings, box, None)


def semicircle(
    evader_position: ArrayLike,
    n_pursuers: int,
    elapsed: float = 0.0,
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
    box: Box = ARENA,
    previous_wall: int | None = None,
) -> FormationGeometry:
    """Slots on the half circle on the evader's open side, its back to the nearest wall.

    The arc is centred on the inward normal of the nearest wall (with ``wall_hysteresis``
    against ``previous_wall``), so the pursuers close the open side and push the evader
    towards the wall: the paper's "forcing it to a dead end".

    Parameters
    ----------
    evader_position : array_like, shape (2,)
        Evader position [m].
    n_pursuers : int
        Number of slots n >= 1. With n = 1 the single slot sits on the open side, on the
        wall normal; with n >= 2 the slots span the half circle from end to end.
    elapsed : float
        Time on the radius schedule [s], >= 0.
    settings : FormationSettings
        Radius schedule, margin, wall hysteresis.
    box : Box
        The arena [m].
    previous_wall : int or None
        The wall used at the previous call (see :func:`nearest_wall`).

    Returns
    -------
    FormationGeometry
    """
    center = as_array(evader_position, "evader_position", (2,))
    n = _check_n(n_pursuers)
    return _geometry("semicircle", center, n, elapsed, settings, box, previous_wall)


def _geometry(
    kind: str,
    center: NDArray[np.float64],
    n: int,
    elapsed: float,
    settings: FormationSettings,
    box: Box,
    previous_wall: int | None,
) -> FormationGeometry:
    """Slots of ``kind`` around one validated ``center``."""
    return _geometries(kind, center[:, None], n, elapsed, settings, box, previous_wall)[0]


def _geometries(
    kind: str,
    centers: NDArray[np.float64],
    n: int,
    elapsed: float,
    settings: FormationSettings,
    box: Box,
    previous_wall: int | None = None,
) -> list[FormationGeometry]:
    """Slots of ``kind`` around each column of ``centers`` (2, K), in one vectorised pass."""
    check_box(box)
    radius, rate = _schedule(n, kind, elapsed, settings)
    k = centers.shape[1]
    if kind == "circle":
        angles = np.broadcast_to(2.0 * np.pi * np.arange(n) / n, (k, n))
        walls: list[int | None] = [None] * k
        psi = np.zeros(k)
    else:
        idx = _nearest_walls(centers, box, previous_wall, settings.wall_hysteresis)
        walls = [int(w) for w in idx]
        psi = np.arctan2(WALL_NORMALS[1, idx], WALL_NORMALS[0, idx])
        spread = np.pi * np.arange(n) / (n - 1) - np.pi / 2.0 if n > 1 else np.zeros(1)
        angles = psi[:, None] + spread[None, :]
    raw_x = centers[0][:, None] + radius * np.cos(angles)
    raw_y = centers[1][:, None] + radius * np.sin(angles)
    inner = shrunk(box, settings.margin)
    slots = np.empty((k, 2, n))
    slots[:, 0] = np.minimum(np.maximum(raw_x, inner.xmin), inner.xmax)
    slots[:, 1] = np.minimum(np.maximum(raw_y, inner.ymin), inner.ymax)
    clipped = np.empty((k, 2, n), dtype=bool)
    clipped[:, 0] = slots[:, 0] != raw_x
    clipped[:, 1] = slots[:, 1] != raw_y
    return [
        FormationGeometry(
            kind=kind,
            center=centers[:, j].copy(),
            radius=radius,
            slots=slots[j],
            clipped=clipped[j],
            open_direction=float(psi[j]),
            wall=walls[j],
            radius_rate=rate,
        )
        for j in range(k)
    ]


@dataclass(frozen=True)
class SlotAssignment:
    """Which pursuer goes to which slot.

    Attributes
    ----------
    assignment : numpy.ndarray of int, shape (N,)
        ``assignment[i]`` is the slot index of pursuer ``i`` (a permutation).
    travel : numpy.ndarray, shape (N,)
        Straight-line distance of each pursuer to its slot [m].
    total_travel : float
        ``travel.sum()`` [m].
    optimal_travel : float
        Total travel of the optimal assignment [m]; equals ``total_travel`` unless the
        previous assignment was kept.
    kept_previous : bool
        Whether the hysteresis kept a previous assignment that differs from the optimum.
    """

    assignment: NDArray[np.intp]
    travel: NDArray[np.float64]
    total_travel: float
    optimal_travel: float
    kept_previous: bool


_D = TypeVar("_D")


def _built(cls: type[_D], **values: object) -> _D:
    """``cls(**values)`` of a frozen dataclass, every field given, without its ``__init__``.

    The same object (the fields in the instance ``__dict__``) without the per-field frozen
    assignments: the closed loop builds a few of these every control step.
    """
    built = object.__new__(cls)
    built.__dict__.update(values)
    return built


def travel_matrix(
    pursuer_positions: NDArray[np.float64], slots: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Distances [m] from every pursuer (rows) to every slot (columns).

    Parameters
    ----------
    pursuer_positions : numpy.ndarray, shape (2, N)
        Pursuer positions [m].
    slots : numpy.ndarray, shape (..., 2, n)
        Slot positions [m], optionally stacked.

    Returns
    -------
    numpy.ndarray, shape (..., N, n)
    """
    dx = pursuer_positions[0][:, None] - slots[..., 0, None, :]
    dy = pursuer_positions[1][:, None] - slots[..., 1, None, :]
    return np.hypot(dx, dy)


def assign_slots(
    pursuer_positions: ArrayLike,
    slots: ArrayLike,
    previous: ArrayLike | None = None,
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
) -> SlotAssignment:
    """Assign one slot per pursuer, minimising total travel, with hysteresis.

    Parameters
    ----------
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    slots : array_like, shape (2, N)
        Slot positions [m], as many as pursuers.
    previous : array_like of int, shape (N,), optional
        The previous assignment (a permutation of ``0..N-1``); kept unless the optimum saves
        more than ``max(reassign_threshold, reassign_fraction * previous_total)`` [m].
    settings : FormationSettings
        The hysteresis parameters.

    Returns
    -------
    SlotAssignment
    """
    p = as_array(pursuer_positions, "pursuer_positions", (2, None))
    s = as_array(slots, "slots", (2, p.shape[1]))
    return _assign(travel_matrix(p, s), previous, settings)


def _assign(
    cost: NDArray[np.float64],
    previous: ArrayLike | None,
    settings: FormationSettings,
    checked: bool = False,
) -> SlotAssignment:
    """Solve the assignment on a square pursuer-to-slot ``cost`` matrix [m].

    ``checked``: ``previous`` is known to be a permutation (an earlier answer of this
    function), so it is not validated again.
    """
    _, best = linear_sum_assignment(cost)  # square: rows come back as 0..N-1 in order
    n = best.size
    if n >= _SUM_IN_ORDER:
        return _assign_arrays(cost, best, previous, settings, checked)
    # numpy sums fewer than 8 numbers in order: the totals in Python, the same values
    rows = cost.tolist()
    best_list = best.tolist()
    best_total = _total(rows, best_list)
    chosen, chosen_list, kept = best, best_list, False
    if previous is not None:
        prev = np.asarray(previous)
        if not checked and (prev.shape != (n,) or sorted(prev.tolist()) != list(range(n))):
            fail("previous", f"a permutation of 0..{n - 1}", previous)
        prev = prev.astype(np.intp)
        prev_list = prev.tolist()
        prev_total = _total(rows, prev_list)
        gain_needed = max(settings.reassign_threshold, settings.reassign_fraction * prev_total)
        if prev_total - best_total <= gain_needed:
            chosen, chosen_list, kept = prev, prev_list, prev_list != best_list
    travel = [row[j] for row, j in zip(rows, chosen_list, strict=True)]
    return _built(
        SlotAssignment,
        assignment=chosen,
        travel=np.array(travel, dtype=float),
        total_travel=_total(rows, chosen_list),
        optimal_travel=best_total,
        kept_previous=kept,
    )


#: From this many pursuers on numpy sums pairwise (eight accumulators), not in order.
_SUM_IN_ORDER = 8


def _total(rows: list[list[float]], columns: list[int]) -> float:
    """``cost[arange(n), columns].sum()`` for n < 8: in order, numpy's value."""
    total = 0.0
    for row, j in zip(rows, columns, strict=True):
        total += row[j]
    return total


def _assign_arrays(
    cost: NDArray[np.float64],
    best: NDArray[np.intp],
    previous: ArrayLike | None,
    settings: FormationSettings,
    checked: bool,
) -> SlotAssignment:
    """:func:`_assign`'s bookkeeping in numpy (any team size)."""
    rows = np.arange(best.size)
    best_total = float(cost[rows, best].sum())
    chosen, kept = best, False
    if previous is not None:
        prev = np.asarray(previous)
        n = best.size
        if not checked and (prev.shape != (n,) or sorted(prev.tolist()) != list(range(n))):
            fail("previous", f"a permutation of 0..{n - 1}", previous)
        prev = prev.astype(np.intp)
        prev_total = float(cost[rows, prev].sum())
        gain_needed = max(settings.reassign_threshold, settings.reassign_fraction * prev_total)
        if prev_total - best_total <= gain_needed:
            chosen, kept = prev, prev.tolist() != best.tolist()  # (np.array_equal, cheaper)
    travel = cost[rows, chosen]
    return SlotAssignment(
        assignment=chosen,
        travel=travel,
        total_travel=float(travel.sum()),
        optimal_travel=best_total,
        kept_previous=kept,
    )


@dataclass(frozen=True)
class FormationSlots:
    """A formation with its slots assigned to the pursuers.

    Attributes
    ----------
    geometry : FormationGeometry
        The slots in slot order.
    assignment : SlotAssignment
        Which pursuer takes which slot.
    """

    geometry: FormationGeometry
    assignment: SlotAssignment

    @property
    def kind(self) -> str:
        """``"circle"`` or ``"semicircle"``."""
        return self.geometry.kind

    @property
    def radius(self) -> float:
        """Formation radius [m]."""
        return self.geometry.radius

    @property
    def positions(self) -> NDArray[np.float64]:
        """Each pursuer's target slot [m], shape (2, N), column ``i`` for pursuer ``i``."""
        return self.geometry.slots[:, self.assignment.assignment]

    def target_velocities(self, evader_velocity: ArrayLike) -> NDArray[np.float64]:
        """Velocities [m/s] of the pursuers' slots, shape (2, N).

        A slot moves with the evader plus the radius rate along its spoke; a coordinate the
        clipping holds on the margin does not move.

        Parameters
        ----------
        evader_velocity : array_like, shape (2,)
            The evader's velocity [m/s].
        """
        return self.trusted_target_velocities(as_array(evader_velocity, "evader_velocity", (2,)))

    def trusted_target_velocities(
        self, evader_velocity: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """:meth:`target_velocities` of a finite float64 (2,) velocity [m/s], not re-validated.

        The closed loop's fast path (the same numbers, tested).
        """
        g = self.geometry
        spokes = g.slots - g.center[:, None]
        norms = np.hypot(spokes[0], spokes[1]).tolist()
        # v + rate * spoke / |spoke| (0 for a zero spoke), 0 where clipped: per slot in
        # Python floats, the numbers of the elementwise numpy form (tested)
        rate, v0, v1 = g.radius_rate, float(evader_velocity[0]), float(evader_velocity[1])
        (sx, sy), (hold_x, hold_y) = spokes.tolist(), g.clipped.tolist()
        vel_x, vel_y = [], []
        for k in self.assignment.assignment.tolist():
            norm = norms[k]
            vel_x.append(0.0 if hold_x[k] else v0 + rate * (sx[k] / norm if norm > 0.0 else 0.0))
            vel_y.append(0.0 if hold_y[k] else v1 + rate * (sy[k] / norm if norm > 0.0 else 0.0))
        return np.array((vel_x, vel_y), dtype=float).reshape(2, len(norms))


def plan_formation(
    kind: str,
    pursuer_positions: ArrayLike,
    evader_position: ArrayLike,
    elapsed: float = 0.0,
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
    box: Box = ARENA,
    previous: FormationSlots | None = None,
) -> FormationSlots:
    """Build formation ``kind`` around the evader and assign its slots to the pursuers.

    Parameters
    ----------
    kind : str
        ``"circle"`` or ``"semicircle"``.
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    evader_position : array_like, shape (2,)
        Evader position [m].
    elapsed : float
        Time on the radius schedule [s].
    settings : FormationSettings
        Geometry and hysteresis.
    box : Box
        The arena [m].
    previous : FormationSlots or None
        The result of the previous call. If it has the same kind and number of pursuers, its
        assignment is kept under the hysteresis rule and the semicircle keeps its wall under
        ``wall_hysteresis``; otherwise the assignment starts afresh.

    Returns
    -------
    FormationSlots
    """
    check_choice(kind, "kind", FORMATIONS)
    p = as_array(pursuer_positions, "pursuer_positions", (2, None), nonempty=True)
    n = p.shape[1]
    center = as_array(evader_position, "evader_position", (2,))
    if previous is not None:
        check_instance(previous, "previous", FormationSlots, "FormationSlots or None")
    same = previous is not None and previous.kind == kind and previous.positions.shape[1] == n
    wall = previous.geometry.wall if same and previous is not None else None
    geometry = _geometry(kind, center, n, elapsed, settings, box, wall)
    prev = previous.assignment.assignment if same and previous is not None else None
    assignment = _assign(travel_matrix(p, geometry.slots), prev, settings)
    return FormationSlots(geometry=geometry, assignment=assignment)


def plan_formations(
    kind: str,
    pursuer_positions: ArrayLike,
    evader_positions: ArrayLike,
    elapsed: float = 0.0,
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS,
    box: Box = ARENA,
) -> tuple[FormationSlots, ...]:
    """:func:`plan_formation` around several candidate evader positions at once.

    Parameters
    ----------
    kind : str
        ``"circle"`` or ``"semicircle"``.
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    evader_positions : array_like, shape (2, K)
        Candidate evader positions [m], e.g. predictions.
    elapsed : float
        Time on the radius schedule [s].
    settings : FormationSettings
        Geometry.
    box : Box
        The arena [m].

    Returns
    -------
    tuple of FormationSlots
        One optimal (no hysteresis) assignment per column of ``evader_positions``.
    """
    check_choice(kind, "kind", FORMATIONS)
    p = as_array(pursuer_positions, "pursuer_positions", (2, None), nonempty=True)
    n = p.shape[1]
    centers = as_array(evader_positions, "evader_positions", (2, None))
    geometries = _geometries(kind, centers, n, elapsed, settings, box)
    costs = travel_matrix(p, np.stack([g.slots for g in geometries]))
    return tuple(
        FormationSlots(geometry=g, assignment=_assign(c, None, settings))
        for g, c in zip(geometries, costs, strict=True)
    )


@dataclass(eq=False)
class FormationPlanner:
    """:func:`plan_formation` for one team size, box and settings, called every control step.

    What does not change between the calls of a closed loop is computed once: the radius
    floors, the inner (clipping) box, and the slots' unit directions of each formation (per
    wall for the semicircle). Every call then gives the :class:`FormationSlots` that
    ``plan_formation(kind, pursuer_positions, evader_position, elapsed, settings, box,
    previous)`` gives, to the last bit (the same operations on the same numbers; tested),
    without re-validating its inputs.

    Parameters
    ----------
    n_pursuers : int
        Team size N >= 1.
    settings : FormationSettings
        Geometry and hysteresis.
    box : Box
        The arena [m].
    """

    n_pursuers: int
    settings: FormationSettings = DEFAULT_FORMATION_SETTINGS
    box: Box = ARENA
    _floor: dict[str, float] = field(init=False, repr=False)
    _directions: dict[tuple[str, int | None], tuple[NDArray[np.float64], ...]] = field(
        init=False, repr=False
    )

    def __post_init__(self) -> None:
        self.n_pursuers = _check_n(self.n_pursuers)
        check_instance(self.settings, "settings", FormationSettings)
        check_box(self.box)
        self._inner = shrunk(self.box, self.settings.margin)
        n, settings = self.n_pursuers, self.settings
        self._floor = {kind: radius_floor(n, kind, settings) for kind in FORMATIONS}
        self._directions = {}

    def _unit_directions(
        self, kind: str, wall: int | None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
        """``cos`` and ``sin`` (1, n) of the slot angles and the open direction [rad]."""
        key = (kind, wall)
        cached = self._directions.get(key)
        if cached is None:
            n = self.n_pursuers
            if kind == "circle":  # exactly the expressions of _geometries, for k = 1
                angles = np.broadcast_to(2.0 * np.pi * np.arange(n) / n, (1, n))
                psi = np.zeros(1)
            else:
                idx = np.array([wall])
                psi = np.arctan2(WALL_NORMALS[1, idx], WALL_NORMALS[0, idx])
                spread = np.pi * np.arange(n) / (n - 1) - np.pi / 2.0 if n > 1 else np.zeros(1)
                angles = psi[:, None] + spread[None, :]
            cached = (np.cos(angles), np.sin(angles), float(psi[0]))
            self._directions[key] = cached
        return cached  # type: ignore[return-value]

    def _wall(self, center: NDArray[np.float64], previous: int | None) -> int:
        """:func:`_nearest_walls` for one centre, in scalar arithmetic (the same values)."""
        box = self.box
        x, y = float(center[0]), float(center[1])
        d = (x - box.xmin, box.xmax - x, y - box.ymin, box.ymax - y)
        best = min(range(4), key=d.__getitem__)  # the first of equal minima, as argmin
        if previous is not None and d[previous] - d[best] <= self.settings.wall_hysteresis:
            return previous
        return best

    def plan(
        self,
        kind: str,
        pursuer_positions: NDArray[np.float64],
        evader_position: NDArray[np.float64],
        elapsed: float,
        previous: FormationSlots | None = None,
    ) -> FormationSlots:
        """Plan ``kind`` around the evader; see :func:`plan_formation`.

        Parameters
        ----------
        kind : str
            ``"circle"`` or ``"semicircle"``.
        pursuer_positions : numpy.ndarray, shape (2, N)
            Pursuer positions [m] (finite; not validated).
        evader_position : numpy.ndarray, shape (2,)
            Evader position [m] (finite; not validated).
        elapsed : float
            Time on the radius schedule [s], >= 0.
        previous : FormationSlots or None
            The previous call's result (its assignment and wall are kept under the
            hysteresis rules when it has the same kind).

        Returns
        -------
        FormationSlots
        """
        s, n = self.settings, self.n_pursuers
        same = (
            previous is not None and previous.kind == kind and previous.geometry.slots.shape[1] == n
        )
        floor = self._floor[kind]
        t = float(elapsed)
        schedule = s.initial_radius - s.shrink_rate * t
        radius = max(floor, schedule)
        rate = -s.shrink_rate if schedule > floor else 0.0
        if kind == "circle":
            wall = None
        else:
            wall = self._wall(evader_position, previous.geometry.wall if same else None)  # type: ignore[union-attr]
        cos, sin, psi = self._unit_directions(kind, wall)
        cx, cy = float(evader_position[0]), float(evader_position[1])
        center = np.array((cx, cy))
        # centre + radius * (cos, sin) clipped into the inner box, per slot in Python floats:
        # np.maximum / np.minimum's values (the second argument on ties), tested
        inner = self._inner
        xs, ys, hold_x, hold_y = [], [], [], []
        for c, s_ in zip(cos[0].tolist(), sin[0].tolist(), strict=True):
            raw_x, raw_y = cx + radius * c, cy + radius * s_
            x = raw_x if raw_x > inner.xmin else inner.xmin
            x = x if x < inner.xmax else inner.xmax
            y = raw_y if raw_y > inner.ymin else inner.ymin
            y = y if y < inner.ymax else inner.ymax
            xs.append(x)
            ys.append(y)
            hold_x.append(x != raw_x)
            hold_y.append(y != raw_y)
        slots = np.array((xs, ys), dtype=float).reshape(2, n)
        clipped = np.array((hold_x, hold_y), dtype=bool).reshape(2, n)
        geometry = _built(
            FormationGeometry,
            kind=kind,
            center=center,
            radius=radius,
            slots=slots,
            clipped=clipped,
            open_direction=psi,
            wall=wall,
            radius_rate=rate,
        )
        prev = previous.assignment.assignment if same else None  # type: ignore[union-attr]
        cost = travel_matrix(pursuer_positions, slots)
        assignment = _assign(cost, prev, s, checked=True)
        return _built(FormationSlots, geometry=geometry, assignment=assignment)

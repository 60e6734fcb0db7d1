"""Pursuit tactics: pure pursuit (PP) and constant bearing (CB), vectorised over pursuers.

Both laws treat the pursuer as a point moving at its top speed ``v_p`` and the target as a
point moving at a constant velocity ``v_t`` (the closed loop's current estimate). With
``lambda = atan2(q - p)`` the line-of-sight (LOS) angle from pursuer ``p`` to target ``q``
and ``th_t`` the direction of ``v_t``:

- **PP** steers along the LOS, ``th_p = lambda``; the MPC reference is the target's current
  position. Against a constant-velocity target that is slower than the pursuer the range
  obeys ``d/dt [r (v_p + |v_t| cos(th_t - lambda))] = |v_t|^2 - v_p^2`` (the classical
  pursuit-curve identity), so the capture time is
  ``T = r (v_p + |v_t| cos(th_t - lambda)) / (v_p^2 - |v_t|^2)``.
- **CB** holds the LOS direction fixed (parallel navigation): ``th_p = lambda +
  asin((|v_t| / v_p) sin(th_t - lambda))``, the principal branch (the pursuer's LOS
  component ``v_p cos(th_p - lambda) >= 0``, the shorter of the two intercepts when two
  exist). The range then closes at ``v_c = v_p cos(th_p - lambda) - |v_t| cos(th_t -
  lambda)``, the intercept time is ``T = r / v_c`` and the intercept point ``q + v_t T``
  (equal to ``p + v_p T (cos th_p, sin th_p)``); the MPC reference is that point.

CB falls back to PP, and says why in :attr:`TacticCommand.status`, when

- ``NO_INTERCEPT``: ``|v_t sin(th_t - lambda)| >= v_p`` (the target's LOS-normal speed
  exceeds what the pursuer can match) or ``v_c <= 0`` (the target outruns the pursuer along
  the LOS): no collision course exists;
- ``STATIC_TARGET``: ``|v_t| < static_speed``; the lead angle is zero and the velocity
  estimate is noise, so PP (the same heading) is used;
- ``OUTSIDE_BOX``: the intercept point lies outside the arena, where neither robot can be.

A pursuer already on its target (range below ``1e-9`` m) gets status ``AT_TARGET``, the
target as reference and capture time 0. Every pursuer is handled independently: no state is
shared between pursuers or kept between calls.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gutopt._validation import (
    as_array,
    as_points,
    check_choice,
    check_positive,
    check_speed,
)
from gutopt.geometry import ARENA, Box, check_box, wrap_angle
from gutopt.pursuit.cb_scalar import cb_points_scalar

#: The tactics, in the order the GUT's level 2 lists them. PP comes first so that exact ties
#: (CB fell back to PP for every pursuer, or every pursuer already sits on its target) are
#: resolved to PP: the same motion, and PP needs no velocity estimate.
TACTICS: tuple[str, ...] = ("pp", "cb")

#: Target speed [m/s] below which CB treats the target as static.
STATIC_SPEED: float = 1e-3

_AT_TARGET_RANGE = 1e-9

#: Up to this many pursuers the CB points are computed in scalar arithmetic
#: (:mod:`gutopt.pursuit.cb_scalar`, the same numbers); larger teams use the vectorised form.
_SCALAR_TEAM = 64


class TacticStatus(str, enum.Enum):
    """What a tactic did for one pursuer (see the module notes)."""

    INTERCEPT = "intercept"
    PURE_PURSUIT = "pure_pursuit"
    NO_INTERCEPT = "no_intercept"
    STATIC_TARGET = "static_target"
    OUTSIDE_BOX = "outside_box"
    AT_TARGET = "at_target"

    @property
    def is_fallback(self) -> bool:
        """Whether CB fell back to PP (``NO_INTERCEPT``, ``STATIC_TARGET``, ``OUTSIDE_BOX``)."""
        return self in _FALLBACKS

    @property
    def code(self) -> int:
        """Its code in the kernels' int8 arrays: its index in :data:`STATUS_CODES`."""
        return STATUS_CODES.index(self)


_FALLBACKS = frozenset(
    (TacticStatus.NO_INTERCEPT, TacticStatus.STATIC_TARGET, TacticStatus.OUTSIDE_BOX)
)

#: The encoding of the vectorised kernels (:func:`constant_bearing_solution`): code ``k`` of
#: an int8 status array stands for ``STATUS_CODES[k]``. One numpy array of codes per call
#: instead of an object array of enums keeps the payoff model's rollouts vectorised.
STATUS_CODES: tuple[TacticStatus, ...] = tuple(TacticStatus)

# The codes the CB kernel writes (PURE_PURSUIT and the enum itself are for the commands).
_INTERCEPT_CODE = TacticStatus.INTERCEPT.code
_NO_INTERCEPT_CODE = TacticStatus.NO_INTERCEPT.code
_STATIC_TARGET_CODE = TacticStatus.STATIC_TARGET.code
_OUTSIDE_BOX_CODE = TacticStatus.OUTSIDE_BOX.code
_AT_TARGET_CODE = TacticStatus.AT_TARGET.code
_FALLBACK_CODES = np.array([s.is_fallback for s in STATUS_CODES])


def is_fallback(codes: ArrayLike) -> NDArray[np.bool_]:
    """Tell which status codes (:data:`STATUS_CODES`) are CB fallbacks to PP.

    Parameters
    ----------
    codes : array_like of int
        Status codes of a kernel's output (:attr:`InterceptSolution.codes`).

    Returns
    -------
    numpy.ndarray of bool
        True for ``NO_INTERCEPT``, ``STATIC_TARGET`` and ``OUTSIDE_BOX``, same shape.
    """
    return _FALLBACK_CODES[np.asarray(codes, dtype=np.intp)]


def statuses(codes: ArrayLike) -> tuple[TacticStatus, ...]:
    """Decode a 1-d array of status codes into :class:`TacticStatus` members."""
    return tuple(STATUS_CODES[k] for k in np.asarray(codes).tolist())


@dataclass(frozen=True)
class InterceptSolution:
    """The CB law evaluated elementwise on arrays of any shape ``S``.

    Attributes
    ----------
    headings : numpy.ndarray, shape S
        Commanded heading [rad]: the CB lead heading where ``status == INTERCEPT``, the LOS
        angle elsewhere (the PP fallback).
    capture_times : numpy.ndarray, shape S
        Predicted time to meet the target [s]: the intercept time, or the PP capture time for
        the fallbacks; ``inf`` where the range does not close.
    points : numpy.ndarray, shape (2, *S)
        Reference points [m]: the intercept point, or the target for the fallbacks.
    codes : numpy.ndarray of int8, shape S
        Status codes (:data:`STATUS_CODES`; :func:`is_fallback`, :func:`statuses`).
    """

    headings: NDArray[np.float64]
    capture_times: NDArray[np.float64]
    points: NDArray[np.float64]
    codes: NDArray[np.int8]


def _los(
    p: NDArray[np.float64], q: NDArray[np.float64], v: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """Range [m], LOS angle [rad], LOS-normal and LOS-parallel target speed [m/s]."""
    dx, dy, rng, cross, along = _los_speeds(p, q, v)
    return rng, np.arctan2(dy, dx), cross, along


def _los_speeds(
    p: NDArray[np.float64], q: NDArray[np.float64], v: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """LOS offsets dx, dy [m], range [m], LOS-normal and LOS-parallel target speed [m/s]."""
    dx, dy = q[0] - p[0], q[1] - p[1]
    rng = np.hypot(dx, dy)
    inv = 1.0 / np.where(rng > _AT_TARGET_RANGE, rng, 1.0)
    cross = (dx * v[1] - dy * v[0]) * inv  # |v_t| sin(th_t - lambda)
    along = (dx * v[0] + dy * v[1]) * inv  # |v_t| cos(th_t - lambda)
    return dx, dy, rng, cross, along


def _pp_time(
    r: NDArray[np.float64],
    along: NDArray[np.float64],
    vt: NDArray[np.float64],
    vp: float | NDArray[np.float64],
) -> NDArray[np.float64]:
    denom = vp * vp - vt * vt
    closes = denom > 0.0
    t = np.where(closes, r * (vp + along) / np.where(closes, denom, 1.0), np.inf)
    return np.where(r <= _AT_TARGET_RANGE, 0.0, t)


def pure_pursuit_capture_time(
    ranges: ArrayLike, along: ArrayLike, target_speed: ArrayLike, pursuer_speed: ArrayLike
) -> NDArray[np.float64]:
    """Capture time [s] of PP against a constant-velocity target (see the module notes).

    Parameters
    ----------
    ranges : array_like
        Pursuer-target distances [m].
    along : array_like
        Target velocity component along the LOS from pursuer to target [m/s].
    target_speed : array_like
        Target speeds [m/s].
    pursuer_speed : array_like
        Pursuer speeds [m/s].

    Returns
    -------
    numpy.ndarray
        ``r (v_p + along) / (v_p^2 - |v_t|^2)``; ``inf`` where ``|v_t| >= v_p`` and the range
        is not already zero.
    """
    return _pp_time(
        np.asarray(ranges, dtype=float),
        np.asarray(along, dtype=float),
        np.asarray(target_speed, dtype=float),
        np.asarray(pursuer_speed, dtype=float),
    )


def _cb_course(
    rng: NDArray[np.float64],
    cross: NDArray[np.float64],
    along: NDArray[np.float64],
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    pursuer_speed: float | NDArray[np.float64],
    box: Box,
    static_speed: float,
) -> tuple[NDArray[np.float64], ...]:
    """Return the CB collision course: speed, sin of the lead, masks, time and intercept point."""
    speed = np.hypot(v[0], v[1])
    sin_d = cross / pursuer_speed
    cos2 = 1.0 - sin_d * sin_d  # > 0 iff |v_t sin(th_t - lambda)| < v_p
    closing = pursuer_speed * np.sqrt(np.maximum(cos2, 0.0)) - along
    at_target = rng <= _AT_TARGET_RANGE
    moving = speed >= static_speed
    feasible = (cos2 > 0.0) & (closing > 0.0) & moving & ~at_target
    t_cb = rng / np.where(feasible, closing, 1.0)
    t_pt = np.where(feasible, t_cb, 0.0)
    px, py = q[0] + v[0] * t_pt, q[1] + v[1] * t_pt
    inside = (px >= box.xmin) & (px <= box.xmax) & (py >= box.ymin) & (py <= box.ymax)
    ok = feasible & inside
    return speed, sin_d, at_target, moving, feasible, t_cb, px, py, ok


def constant_bearing_points(
    p: NDArray[np.float64],
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    vp: float,
    box: Box = ARENA,
    static_speed: float = STATIC_SPEED,
) -> NDArray[np.float64]:
    """Return the reference points of :func:`constant_bearing_command` alone, shape (2, N) [m].

    For loops that use only the references (the multi-evader GUT's groups): the same
    operations on the same numbers as the full command's ``reference_points`` (tested bit
    for bit), without the headings, capture times and statuses. Inputs as
    :func:`constant_bearing_command`'s; nothing is checked.
    """
    if isinstance(vp, (float, int)) and p.shape[1] <= _SCALAR_TEAM:
        # the same operations per pursuer on Python floats (tested bit for bit)
        return cb_points_scalar(p, q, v, vp, box, static_speed, _AT_TARGET_RANGE)
    _, _, rng, cross, along = _los_speeds(p, q, v)  # _los without the LOS angle
    *_, px, py, ok = _cb_course(rng, cross, along, q, v, vp, box, static_speed)
    points = np.empty((2, *ok.shape))
    points[0] = np.where(ok, px, q[0])
    points[1] = np.where(ok, py, q[1])
    return points


def tactic_points(
    tactic: str,
    p: NDArray[np.float64],
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    vp: float,
    box: Box,
) -> NDArray[np.float64]:
    """Return the reference points [m] of ``fast_tactic``'s command alone, shape (2, N).

    ``"cb"``: :func:`constant_bearing_points` (static speed :data:`STATIC_SPEED`);
    ``"pp"``: the targets themselves (a copy), as :func:`pure_pursuit_command` gives them.
    Inputs as :func:`constant_bearing_command`'s; nothing is checked.
    """
    if tactic == "cb":
        return constant_bearing_points(p, q, v, vp, box, STATIC_SPEED)
    return q.copy()


def constant_bearing_solution(
    pursuer_xy: NDArray[np.float64],
    target_xy: NDArray[np.float64],
    target_velocity: NDArray[np.float64],
    pursuer_speed: float | NDArray[np.float64],
    box: Box = ARENA,
    static_speed: float = STATIC_SPEED,
) -> InterceptSolution:
    """Evaluate the CB law with its fallbacks elementwise, without input validation.

    The kernel behind :func:`constant_bearing`, exposed for vectorised rollouts.

    Parameters
    ----------
    pursuer_xy, target_xy : numpy.ndarray, shape (2, ...)
        Pursuer and target positions [m]; broadcastable against each other.
    target_velocity : numpy.ndarray, shape (2, ...)
        Target velocities [m/s]; broadcastable.
    pursuer_speed : float or numpy.ndarray
        Pursuer speeds [m/s], > 0, broadcastable.
    box : Box
        Intercept points outside it trigger the ``OUTSIDE_BOX`` fallback [m].
    static_speed : float
        Target speed below which CB treats the target as static [m/s].

    Returns
    -------
    InterceptSolution
        Arrays of the broadcast shape ``S``.
    """
    p = np.asarray(pursuer_xy, dtype=float)
    q = np.asarray(target_xy, dtype=float)
    v = np.asarray(target_velocity, dtype=float)
    rng, lam, cross, along = _los(p, q, v)
    speed, sin_d, at_target, moving, feasible, t_cb, px, py, ok = _cb_course(
        rng, cross, along, q, v, pursuer_speed, box, static_speed
    )
    codes = np.where(ok, _INTERCEPT_CODE, np.where(feasible, _OUTSIDE_BOX_CODE, _NO_INTERCEPT_CODE))
    codes = np.where(at_target, _AT_TARGET_CODE, np.where(moving, codes, _STATIC_TARGET_CODE))
    lead = np.where(ok, np.arcsin(np.minimum(np.maximum(sin_d, -1.0), 1.0)), 0.0)
    headings = np.where(at_target, np.arctan2(v[1], v[0]), lam + lead)
    points = np.empty((2, *ok.shape))
    points[0] = np.where(ok, px, q[0])
    points[1] = np.where(ok, py, q[1])
    return InterceptSolution(
        headings=wrap_angle(headings),
        capture_times=np.where(ok, t_cb, _pp_time(rng, along, speed, pursuer_speed)),
        points=points,
        codes=codes.astype(np.int8),
    )


@dataclass(frozen=True)
class TacticCommand:
    """What a tactic asks of each pursuer; column/entry ``i`` is pursuer ``i``.

    Attributes
    ----------
    tactic : str
        ``"cb"`` or ``"pp"``.
    reference_points : numpy.ndarray, shape (2, N)
        Point the pursuer's tracking controller should steer at [m].
    headings : numpy.ndarray, shape (N,)
        Heading the law commands [rad], in (-pi, pi].
    capture_times : numpy.ndarray, shape (N,)
        Predicted time to meet the target at full speed [s], ``inf`` if the range does not
        close against the current velocity estimate.
    status : tuple of TacticStatus, length N
        What the law did for each pursuer.
    """

    tactic: str
    reference_points: NDArray[np.float64]
    headings: NDArray[np.float64]
    capture_times: NDArray[np.float64]
    status: tuple[TacticStatus, ...]

    @property
    def fallback(self) -> NDArray[np.bool_]:
        """Which pursuers' CB fell back to PP, shape (N,)."""
        return np.array([s.is_fallback for s in self.status], dtype=bool)


def _inputs(
    pursuer_positions: ArrayLike,
    target_positions: ArrayLike,
    target_velocities: ArrayLike,
    pursuer_speed: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], float]:
    p = as_array(pursuer_positions, "pursuer_positions", (2, None))
    n = p.shape[1]
    q = as_points(target_positions, "target_positions", n)
    v = as_points(target_velocities, "target_velocities", n)
    return p, q, v, check_speed(pursuer_speed, "pursuer_speed")


def pure_pursuit(
    pursuer_positions: ArrayLike,
    target_positions: ArrayLike,
    target_velocities: ArrayLike,
    pursuer_speed: float,
) -> TacticCommand:
    """Pure pursuit: every pursuer steers at its target along the line of sight.

    Parameters
    ----------
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    target_positions : array_like, shape (2, N) or (2,)
        Each pursuer's target [m]: its formation slot, or the evader (one column for all).
    target_velocities : array_like, shape (2, N) or (2,)
        Target velocities [m/s]; used only for the predicted capture time.
    pursuer_speed : float
        Pursuer top speed [m/s], in (0, 0.2].

    Returns
    -------
    TacticCommand
        Reference = the target, heading = the LOS angle, status ``PURE_PURSUIT`` (or
        ``AT_TARGET``).
    """
    p, q, v, vp = _inputs(pursuer_positions, target_positions, target_velocities, pursuer_speed)
    return pure_pursuit_command(p, q, v, vp)


def pure_pursuit_command(
    p: NDArray[np.float64], q: NDArray[np.float64], v: NDArray[np.float64], vp: float
) -> TacticCommand:
    """:func:`pure_pursuit` on validated arrays (the closed loop's fast path).

    ``p``, ``q`` and ``v`` are finite (2, N) float arrays [m, m, m/s] (``q`` is copied into
    the command), ``vp`` a valid speed [m/s]; nothing is checked.
    """
    rng, lam, _, along = _los(p, q, v)
    at_target = rng <= _AT_TARGET_RANGE
    status = tuple(
        TacticStatus.AT_TARGET if at else TacticStatus.PURE_PURSUIT for at in at_target.tolist()
    )
    return TacticCommand(
        tactic="pp",
        reference_points=q.copy(),
        headings=np.where(at_target, np.arctan2(v[1], v[0]), lam),
        capture_times=_pp_time(rng, along, np.hypot(v[0], v[1]), vp),
        status=status,
    )


def constant_bearing(
    pursuer_positions: ArrayLike,
    target_positions: ArrayLike,
    target_velocities: ArrayLike,
    pursuer_speed: float,
    box: Box = ARENA,
    static_speed: float = STATIC_SPEED,
) -> TacticCommand:
    """Constant bearing: every pursuer steers at its target's intercept point.

    Parameters
    ----------
    pursuer_positions : array_like, shape (2, N)
        Pursuer positions [m].
    target_positions : array_like, shape (2, N) or (2,)
        Each pursuer's target [m].
    target_velocities : array_like, shape (2, N) or (2,)
        Target velocities [m/s], the loop's current estimate.
    pursuer_speed : float
        Pursuer top speed ``v_p`` [m/s], in (0, 0.2]: the actual speed, so the actual ratio
        enters the lead angle.
    box : Box
        The arena [m]; an intercept outside it falls back to PP.
    static_speed : float
        Target speed below which CB falls back to PP [m/s], >= 0.

    Returns
    -------
    TacticCommand
        Status ``INTERCEPT`` where the collision course exists, else a fallback reason (see
        the module notes).
    """
    p, q, v, vp = _inputs(pursuer_positions, target_positions, target_velocities, pursuer_speed)
    static = check_positive(static_speed, "static_speed", "m/s", allow_zero=True)
    check_box(box)
    return constant_bearing_command(p, q, v, vp, box, static)


def constant_bearing_command(
    p: NDArray[np.float64],
    q: NDArray[np.float64],
    v: NDArray[np.float64],
    vp: float,
    box: Box = ARENA,
    static_speed: float = STATIC_SPEED,
) -> TacticCommand:
    """:func:`constant_bearing` on validated arrays (the closed loop's fast path).

    ``p``, ``q`` and ``v`` are finite (2, N) float arrays [m, m, m/s], ``vp`` a valid speed
    [m/s], ``box`` a Box, ``static_speed`` >= 0 [m/s]; nothing is checked.
    """
    sol = constant_bearing_solution(p, q, v, vp, box, static_speed)
    return TacticCommand(
        tactic="cb",
        reference_points=sol.points,
        headings=sol.headings,
        capture_times=sol.capture_times,
        status=statuses(sol.codes),
    )


def tactic_command(
    tactic: str,
    pursuer_positions: ArrayLike,
    target_positions: ArrayLike,
    target_velocities: ArrayLike,
    pursuer_speed: float,
    box: Box = ARENA,
) -> TacticCommand:
    """Dispatch to :func:`pure_pursuit` (``"pp"``) or :func:`constant_bearing` (``"cb"``).

    ``box`` is CB's (an intercept outside it falls back to PP); PP needs none.
    """
    check_choice(tactic, "tactic", TACTICS)
    if tactic == "cb":
        return constant_bearing(
            pursuer_positions, target_positions, target_velocities, pursuer_speed, box
        )
    return pure_pursuit(pursuer_positions, target_positions, target_velocities, pursuer_speed)

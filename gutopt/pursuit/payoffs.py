"""Expected-utility payoffs of the pursuit GUT (the paper's Eq. of expected utility).

The paper prices level 1 (formation) as expected energy ``E = alpha_a * d_s`` and level 2
(tactic) as expected distance ``E = beta_b * d_t``, with ``alpha`` per evader level-1
strategy ``a`` and ``beta`` per evader level-2 strategy ``b`` (``beta`` drawn from normal
distributions with different means). Both games are zero-sum: team payoff ``-E``, the evader
receives ``+E``. If ``d`` depended on the team strategy only, every game would be rank-one
with a pure saddle at ``argmin d``; here ``d`` depends on both strategies through a short
prediction of what the evader does, which is what makes the games real.

Level 1: ``d_s(a)``
-------------------
The evader's position after ``formation_lookahead`` seconds at top speed under approach
``a`` is predicted with the evader model of :mod:`gutopt.pursuit.evaders`: ``infiltrate``
keeps its current course (the team does not know its goal, so the goal is taken along the
estimated velocity; an evader at rest heads through the widest gap), bent through the gaps
between the pursuers; ``escape`` uses the max-clearance escape heading. Both pass the wall
slide and the point is clipped into the box. ``d_s(a)`` aggregates over the pursuers the
straight-line travel to the optimally assigned slots of formation ``s`` (radius of the
schedule at ``state.time``) around that predicted position.

Level 2: ``d_t(b)``
-------------------
Each pursuer's target is its slot of the parent formation around the current evader
position; the slot moves with the evader. At ``t = 0`` the evader perturbs its velocity
``v0`` (the loop's estimate; an evader at rest is assumed to flee at top speed along the
escape heading) to ``v1``, kept for the rest of the look-ahead:
``change_direction``: ``v0`` turned by ``+expected_turn`` and by ``-expected_turn`` (two
equally likely scenarios); ``change_speed``: ``|v0|`` scaled by ``1 - speed_change`` and
by ``1 + speed_change`` (capped at the top speed).

- PP needs no velocity estimate: its distance is ``v_p * T_pp`` with ``T_pp`` the exact
  pursuit-curve capture time against ``v1`` (see :mod:`gutopt.pursuit.tactics`).
- CB relies on the estimate, which lags a perturbation by ``estimation_delay`` ``D``. For
  ``tau = min(D, T0)`` (``T0`` its capture time under ``v0``) the pursuer holds the CB
  course computed from ``v0``; then it re-solves CB from where it is with the correct
  ``v1`` (or falls back to PP). Its distance is ``v_p (tau + T_2)``. A pursuer whose CB
  falls back both before and after the update flies PP all along, so it gets PP's
  distance exactly.

Distances are capped at ``v_p * horizon`` (a range that does not close within the horizon
costs the whole horizon). Scenario pairs are averaged, then the per-pursuer distances are
aggregated (``aggregate``: mean, the paper's "average distance"; max, the slowest pursuer;
or sum). The model treats pursuers as points at top speed (turning is the MPC's business).
The asymmetry it captures is the textbook one: CB's straight intercept is shorter against a
predictable target, most of all when it crosses at a speed close to the pursuer's, while
PP is robust to manoeuvres because it uses no velocity estimate; close to the target,
where PP's detour is small, a turn of the evader can make PP the better tactic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import (
    check_choice,
    check_instance,
    check_integer,
    check_number,
    check_positive,
)
from gutopt.geometry import rotate, shrunk
from gutopt.pursuit.evaders import (
    APPROACHES,
    PERTURBATIONS,
    EvaderSettings,
    escape_direction,
    infiltrate_direction,
    slide_off_walls,
    widest_gap_direction,
)
from gutopt.pursuit.formations import (
    DEFAULT_FORMATION_SETTINGS,
    FORMATIONS,
    FormationSettings,
    FormationSlots,
    plan_formations,
)
from gutopt.pursuit.state import PursuitState
from gutopt.pursuit.tactics import (
    STATIC_SPEED,
    TACTICS,
    TacticStatus,
    constant_bearing_solution,
    is_fallback,
    pure_pursuit_capture_time,
    statuses,
)

#: Per-pursuer CB and PP distances closer than this [m] are made equal, so that the same
#: motion computed two ways (e.g. CB along the line of sight) ties exactly.
_SAME_DISTANCE = 1e-9

#: Ways to aggregate per-pursuer distances into one ``d``.
AGGREGATES: tuple[str, ...] = ("mean", "max", "sum")


@dataclass(frozen=True)
class PursuitUtilityCoefficients:
    """All coefficients of the pursuit GUT payoffs (see the module notes).

    Parameters
    ----------
    alpha_infiltrate, alpha_escape : float
        Level-1 energy coefficients per metre of formation travel when the evader
        infiltrates / escapes [energy units per m], > 0. Equal by default: the prediction of
        the evader's motion already carries the difference between the approaches.
    formation_lookahead : float
        How far ahead the evader's position is predicted for level 1 [s], > 0.
    beta_direction_mean, beta_direction_std : float
        Normal distribution of the level-2 coefficient when the evader changes direction
        [dimensionless], mean > 0, std >= 0. Higher than for speed changes by default:
        direction changes are the harder manoeuvre to follow.
    beta_speed_mean, beta_speed_std : float
        The same when the evader changes speed.
    beta_samples : int
        0 (default): use the means. ``k > 0``: each level-2 game uses the mean of ``k``
        draws (clipped at 0) from the generator given to the model (Monte Carlo).
    expected_turn : float
        Expected absolute heading change of a direction change [rad], in [0, pi]; the
        evader's default ``max_turn / 2``.
    speed_change : float
        Relative speed change of a speed change, in [0, 1]; the evader's default
        ``1 - expected speed factor``.
    estimation_delay : float
        Lag of the loop's velocity estimate behind a perturbation [s], >= 0.
    horizon : float
        Distances are capped at ``pursuer_speed * horizon`` [s], > 0.
    aggregate : str
        ``"mean"``, ``"max"`` or ``"sum"`` over pursuers.
    """

    alpha_infiltrate: float = 1.0
    alpha_escape: float = 1.0
    formation_lookahead: float = 2.0
    beta_direction_mean: float = 1.2
    beta_direction_std: float = 0.1
    beta_speed_mean: float = 1.0
    beta_speed_std: float = 0.1
    beta_samples: int = 0
    expected_turn: float = math.pi / 4.0
    speed_change: float = 0.35
    estimation_delay: float = 0.5
    horizon: float = 20.0
    aggregate: str = "mean"

    def __post_init__(self) -> None:
        check_positive(self.alpha_infiltrate, "alpha_infiltrate", "energy/m")
        check_positive(self.alpha_escape, "alpha_escape", "energy/m")
        check_positive(self.formation_lookahead, "formation_lookahead", "s")
        check_positive(self.beta_direction_mean, "beta_direction_mean", "1")
        check_positive(self.beta_direction_std, "beta_direction_std", "1", allow_zero=True)
        check_positive(self.beta_speed_mean, "beta_speed_mean", "1")
        check_positive(self.beta_speed_std, "beta_speed_std", "1", allow_zero=True)
        check_integer(self.beta_samples, "beta_samples", minimum=0)
        check_number(self.expected_turn, "expected_turn", "rad", minimum=0.0, maximum=math.pi)
        check_number(self.speed_change, "speed_change", minimum=0.0, maximum=1.0)
        check_positive(self.estimation_delay, "estimation_delay", "s", allow_zero=True)
        check_positive(self.horizon, "horizon", "s")
        check_choice(self.aggregate, "aggregate", AGGREGATES)

    @classmethod
    def from_evader_settings(
        cls, evader: EvaderSettings, **overrides: float | int | str
    ) -> PursuitUtilityCoefficients:
        """Coefficients whose perturbation sizes match an evader's settings.

        Parameters
        ----------
        evader : EvaderSettings
            ``expected_turn`` and ``speed_change`` are taken from its perturbation settings.
        **overrides
            Any other field.
        """
        p = evader.perturbation
        fields: dict[str, float | int | str] = {
            "expected_turn": p.expected_turn,
            "speed_change": 1.0 - p.expected_speed_factor,
        }
        fields.update(overrides)
        return cls(**fields)  # type: ignore[arg-type]

    @property
    def alpha(self) -> NDArray[np.float64]:
        """``[alpha_infiltrate, alpha_escape]`` in :data:`APPROACHES` order."""
        return np.array([self.alpha_infiltrate, self.alpha_escape])

    @property
    def beta_mean(self) -> NDArray[np.float64]:
        """Means of beta in :data:`PERTURBATIONS` order."""
        return np.array([self.beta_direction_mean, self.beta_speed_mean])

    @property
    def beta_std(self) -> NDArray[np.float64]:
        """Standard deviations of beta in :data:`PERTURBATIONS` order."""
        return np.array([self.beta_direction_std, self.beta_speed_std])


@dataclass(frozen=True)
class FormationCosts:
    """Level-1 game: rows :data:`FORMATIONS`, columns :data:`APPROACHES`.

    Attributes
    ----------
    distances : numpy.ndarray, shape (2, 2)
        ``d_s(a)``, aggregated formation travel [m].
    alpha : numpy.ndarray, shape (2,)
        Coefficient per evader approach [energy/m].
    costs : numpy.ndarray, shape (2, 2)
        Expected energy ``alpha_a * d_s(a)``; the team payoff is ``-costs``.
    predicted_evader : numpy.ndarray, shape (2, 2)
        Predicted evader position per approach (column ``a``, m).
    formations : tuple of FormationSlots
        The slots behind ``distances``, row-major over (formation, approach).
    """

    distances: NDArray[np.float64]
    alpha: NDArray[np.float64]
    costs: NDArray[np.float64]
    predicted_evader: NDArray[np.float64]
    formations: tuple[FormationSlots, ...]


@dataclass(frozen=True)
class TacticCosts:
    """Level-2 game under one formation: rows :data:`TACTICS`, columns :data:`PERTURBATIONS`.

    Attributes
    ----------
    formation : str
        The parent formation.
    distances : numpy.ndarray, shape (2, 2)
        ``d_t(b)``, aggregated distance to the capture position [m].
    per_pursuer : numpy.ndarray, shape (2, 2, N)
        The same before aggregation [m].
    beta : numpy.ndarray, shape (2,)
        Coefficient per evader perturbation (dimensionless; the means or a Monte Carlo draw).
    costs : numpy.ndarray, shape (2, 2)
        Expected distance ``beta_b * d_t(b)`` [m]; the team payoff is ``-costs``.
    cb_status : tuple of TacticStatus, length N
        What CB does for each pursuer at ``t = 0``.
    """

    formation: str
    distances: NDArray[np.float64]
    per_pursuer: NDArray[np.float64]
    beta: NDArray[np.float64]
    costs: NDArray[np.float64]
    cb_status: tuple[TacticStatus, ...]


def _aggregate(d: NDArray[np.float64], how: str) -> NDArray[np.float64]:
    if how == "mean":
        return d.sum(axis=-1) / d.shape[-1]
    if how == "max":
        return d.max(axis=-1)
    return d.sum(axis=-1)


@dataclass
class _Cache:
    state: PursuitState | None = None
    level1: FormationCosts | None = None
    level2: dict[str, TacticCosts] = field(default_factory=dict)
    plans: dict[str, tuple[FormationSlots, ...]] = field(default_factory=dict)


class PursuitUtilityModel:
    """Computes the pursuit GUT's payoff matrices from a :class:`PursuitState`.

    Results are cached for the last state object seen (by identity), so the three games of
    one decision share one computation.

    Parameters
    ----------
    coefficients : PursuitUtilityCoefficients, optional
        Payoff coefficients.
    formation_settings : FormationSettings, optional
        Formation geometry (the same the closed loop uses).
    evader_model : EvaderSettings, optional
        The team's model of the evader's approaches (its ``speed`` is ignored in favour of
        ``state.evader_speed``).
    rng : numpy.random.Generator, optional
        Required when ``coefficients.beta_samples > 0``.
    """

    def __init__(
        self,
        coefficients: PursuitUtilityCoefficients | None = None,
        formation_settings: FormationSettings | None = None,
        evader_model: EvaderSettings | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.coefficients = coefficients or PursuitUtilityCoefficients()
        self.formation_settings = formation_settings or DEFAULT_FORMATION_SETTINGS
        self.evader_model = evader_model or EvaderSettings()
        check_instance(self.coefficients, "coefficients", PursuitUtilityCoefficients)
        check_instance(self.formation_settings, "formation_settings", FormationSettings)
        check_instance(self.evader_model, "evader_model", EvaderSettings)
        if rng is not None or self.coefficients.beta_samples > 0:
            what = "a numpy.random.Generator (beta_samples > 0 draws from it)"
            check_instance(rng, "rng", np.random.Generator, what)
        self.rng = rng
        self._cache = _Cache()

    # ------------------------------------------------------------------ helpers

    def _check(self, state: PursuitState) -> None:
        check_instance(state, "state", PursuitState)
        if state is not self._cache.state:
            self._cache = _Cache(state=state)

    def _heading(self, state: PursuitState, approach: str) -> NDArray[np.float64]:
        """Return the unit heading the team predicts for the evader under ``approach``."""
        ev = self.evader_model
        e, p, box = state.evader_position, state.pursuer_positions, state.box
        if approach == "escape":
            u = escape_direction(
                e, p, box, state.evader_speed, ev.escape, ev.wall_margin, ev.wall_influence
            )
        else:
            v = state.evader_velocity
            speed = math.hypot(v[0], v[1])
            if speed >= STATIC_SPEED:
                goal = e + v / speed * (box.width + box.height)
                u = infiltrate_direction(e, p, goal, ev.infiltrate)
            else:  # at rest: no course to keep, slip through the widest gap
                gap = widest_gap_direction(e, p, ev.infiltrate.sensing_range)
                u = gap if gap is not None else self._heading(state, "escape")
        return slide_off_walls(e, u, box, ev.wall_margin, ev.wall_influence)

    def _plans(
        self, state: PursuitState, kind: str, predicted: NDArray[np.float64] | None = None
    ) -> tuple[FormationSlots, ...]:
        """Plan ``kind`` around the predicted positions and, last, the current one (cached)."""
        if predicted is None and kind not in self._cache.plans:
            self.formation_costs(state)  # fills the cache for every formation
        cached = self._cache.plans.get(kind)
        if cached is None:
            assert predicted is not None
            centers = np.column_stack((predicted, state.evader_position))
            cached = plan_formations(
                kind,
                state.pursuer_positions,
                centers,
                state.time,
                self.formation_settings,
                state.box,
            )
            self._cache.plans[kind] = cached
        return cached

    # ------------------------------------------------------------------ level 1

    def formation_costs(self, state: PursuitState) -> FormationCosts:
        """Level-1 distances and expected energies at ``state`` (see the module notes)."""
        self._check(state)
        if self._cache.level1 is not None:
            return self._cache.level1
        c = self.coefficients
        step = state.evader_speed * c.formation_lookahead
        inner = shrunk(state.box, self.evader_model.wall_margin)
        predicted = np.column_stack(
            [inner.clip(state.evader_position + step * self._heading(state, a)) for a in APPROACHES]
        )
        slots, d = [], np.empty((len(FORMATIONS), len(APPROACHES)))
        for i, kind in enumerate(FORMATIONS):
            plans = self._plans(state, kind, predicted)
            for j, fs in enumerate(plans[: len(APPROACHES)]):
                slots.append(fs)
                d[i, j] = _aggregate(fs.assignment.travel, c.aggregate)
        result = FormationCosts(
            distances=d,
            alpha=c.alpha,
            costs=d * c.alpha,
            predicted_evader=predicted,
            formations=tuple(slots),
        )
        self._cache.level1 = result
        return result

    # ------------------------------------------------------------------ level 2

    def _scenarios(self, state: PursuitState) -> NDArray[np.float64]:
        """Perturbed evader velocities ``v1`` [m/s], shape (2, 4): dir+, dir-, slow, fast."""
        c = self.coefficients
        v0 = np.asarray(state.evader_velocity, dtype=float)
        speed = math.hypot(v0[0], v0[1])
        if speed < STATIC_SPEED:
            v0 = state.evader_speed * self._heading(state, "escape")
            speed = state.evader_speed
        fast = min(speed * (1.0 + c.speed_change), state.evader_speed) / speed
        return np.column_stack(
            (
                rotate(v0, c.expected_turn),
                rotate(v0, -c.expected_turn),
                v0 * (1.0 - c.speed_change),
                v0 * max(fast, 1.0 - c.speed_change),
            )
        )

    def _level2_all(self, state: PursuitState) -> dict[str, TacticCosts]:
        c = self.coefficients
        n, vp, box = state.n_pursuers, state.pursuer_speed, state.box
        formations = [self._plans(state, k)[-1] for k in FORMATIONS]
        # Axes: coordinate, F formations, S scenarios, N pursuers (broadcast where constant).
        p0 = state.pursuer_positions[:, None, None, :]
        q0 = np.stack([fs.positions for fs in formations], axis=1)[:, :, None, :]
        v0 = state.evader_velocity
        moving = math.hypot(v0[0], v0[1]) >= STATIC_SPEED
        v_est = (v0 if moving else np.zeros(2))[:, None, None]  # what the loop believes
        v1 = self._scenarios(state)[:, None, :, None]
        # PP: exact pursuit-curve time against v1.
        dx, dy = q0[0] - p0[0], q0[1] - p0[1]
        r0 = np.hypot(dx, dy)
        along1 = (dx * v1[0] + dy * v1[1]) / np.where(r0 > 0.0, r0, 1.0)
        t_pp = pure_pursuit_capture_time(r0, along1, np.hypot(v1[0], v1[1]), vp)
        # CB phase 1: hold the course computed from the lagging estimate (F x N).
        sol0 = constant_bearing_solution(p0[:, :, 0], q0[:, :, 0], v_est, vp, box)
        tau = np.minimum(c.estimation_delay, sol0.capture_times)[:, None, :]
        h0 = sol0.headings[:, None, :]
        p1 = np.empty((2, *np.broadcast_shapes(tau.shape, v1.shape[1:])))
        p1[0] = p0[0] + (vp * tau) * np.cos(h0)
        p1[1] = p0[1] + (vp * tau) * np.sin(h0)
        q1 = q0 + v1 * tau
        # CB phase 2: re-solved with the correct velocity (F x S x N).
        sol2 = constant_bearing_solution(p1, q1, v1, vp, box)
        t_cb = tau + sol2.capture_times
        fell0 = is_fallback(sol0.codes)[:, None, :]
        fell2 = is_fallback(sol2.codes)
        t_cb = np.where(fell0 & fell2, t_pp, t_cb)
        d_pp = vp * np.minimum(t_pp, c.horizon)
        d_cb = vp * np.minimum(t_cb, c.horizon)
        d_cb = np.where(np.abs(d_cb - d_pp) <= _SAME_DISTANCE, d_pp, d_cb)
        by_tactic = {"pp": d_pp, "cb": d_cb}
        dist = np.stack([by_tactic[t] for t in TACTICS], axis=1)  # F x T x S x N
        per = dist.reshape(2, 2, 2, 2, n).mean(axis=3)  # scenario pairs -> F x T x B x N
        beta = self._beta()
        out = {}
        for i, kind in enumerate(FORMATIONS):
            d = _aggregate(per[i], c.aggregate)
            out[kind] = TacticCosts(
                formation=kind,
                distances=d,
                per_pursuer=per[i],
                beta=beta[i],
                costs=d * beta[i],
                cb_status=statuses(sol0.codes[i]),
            )
        return out

    def _beta(self) -> NDArray[np.float64]:
        """Beta per (formation, perturbation), shape (2, 2): means or Monte Carlo draws."""
        c = self.coefficients
        if c.beta_samples == 0:
            return np.tile(c.beta_mean, (len(FORMATIONS), 1))
        assert self.rng is not None
        size = (len(FORMATIONS), len(PERTURBATIONS), c.beta_samples)
        draws = self.rng.normal(c.beta_mean[None, :, None], c.beta_std[None, :, None], size)
        return np.clip(draws, 0.0, None).mean(axis=2)

    def tactic_costs(self, state: PursuitState, formation: str) -> TacticCosts:
        """Level-2 distances and expected distances under ``formation`` at ``state``."""
        check_choice(formation, "formation", FORMATIONS)
        self._check(state)
        if not self._cache.level2:
            self._cache.level2 = self._level2_all(state)
        return self._cache.level2[formation]

    # ------------------------------------------------------------------ payoffs

    def level1_payoff(self, state: PursuitState) -> NDArray[np.float64]:
        """Team payoff of level 1, ``-alpha_a d_s(a)``, shape (2, 2)."""
        return -self.formation_costs(state).costs

    def level2_payoff(self, state: PursuitState, formation: str) -> NDArray[np.float64]:
        """Team payoff of level 2 under ``formation``, ``-beta_b d_t(b)``, shape (2, 2)."""
        return -self.tactic_costs(state, formation).costs

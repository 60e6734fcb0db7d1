"""The scripted evaders of many environments, batched: the reactive policies as arrays.

:class:`BatchedEvader` gives the evader of each of ``E`` environments the velocity its own
policy (:func:`gutopt.episode.components.make_evader` of the same configuration) would give,
to the bit (tested), with the per-step arithmetic vectorised over the environments:

* the reactive policies (``"switching"`` and the fixed ``"approach+perturbation"`` pairs of
  :mod:`gutopt.pursuit.evaders`): their clocks (mode switches, perturbation events) are
  arrays, and only an environment whose clock fires runs the policy's event code (in
  Python, drawing from that environment's own generator in the policy's order: mode, goal,
  perturbation); the ``escape`` and ``infiltrate`` headings (the angular gaps padded with
  ``inf``: their counts differ between environments), the turns and the wall slide are
  computed for all environments at once, with the policy's operations in its order (its
  ``math`` functions where it calls them, element by element);
* the waypoint evaders (``"waypoint"``, ``"authors-waypoint"``): one policy object per
  environment, called in turn (they are a few arithmetic operations each).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from gutopt.episode.components import make_evader
from gutopt.episode.config import EpisodeConfig
from gutopt.geometry import Box, shrunk
from gutopt.pursuit.evaders import (
    APPROACHES,
    PERTURBATIONS,
    EvaderMode,
    EvaderSettings,
    InfiltrateSettings,
    ReactiveEvader,
    SwitchingEvader,
    heading_units,
    slide_off_walls,
)

__all__ = ["BatchedEvader"]

_MODES = [EvaderMode(approach=a, perturbation=b) for a in APPROACHES for b in PERTURBATIONS]
_ESCAPE = APPROACHES.index("escape")
_TURN = PERTURBATIONS.index("change_direction")


class BatchedEvader:
    """The scripted evaders of ``n_envs`` environments of one configuration (module notes).

    Parameters
    ----------
    n_envs : int
        Environments E.
    config : EpisodeConfig
        Their settings (``config.evader`` names the policy).
    """

    def __init__(self, n_envs: int, config: EpisodeConfig) -> None:
        self.n_envs = int(n_envs)
        template = make_evader(config)
        self.reactive = isinstance(template, ReactiveEvader)
        self._policies = [make_evader(config) for _ in range(self.n_envs)]
        if not self.reactive:
            return
        assert isinstance(template, ReactiveEvader)
        self.settings = template.settings
        self.switching = isinstance(template, SwitchingEvader)
        self._initial = _MODES.index(template.mode)
        E = self.n_envs
        self.mode = np.full(E, self._initial, dtype=np.intp)
        self.next_switch = np.full(E, np.nan)  # NaN: not drawn yet
        self.goal = np.zeros((E, 2))
        self.has_goal = np.zeros(E, dtype=bool)
        # per perturbation kind (PERTURBATIONS' order): next event (NaN: none yet), end, value
        self.next_event = np.full((2, E), np.nan)
        self.until = np.full((2, E), -np.inf)
        self.value = np.zeros((2, E))
        p = self.settings.perturbation
        self._rates = (p.direction_rate, p.speed_rate)

    def reset(self, index: int) -> None:
        """Forget environment ``index``'s evader state (its policy's ``reset()``)."""
        if not self.reactive:
            self._policies[index].reset()
            return
        self.mode[index] = self._initial
        self.next_switch[index] = np.nan
        self.has_goal[index] = False
        self.next_event[:, index] = np.nan
        self.until[:, index] = -np.inf
        self.value[:, index] = 0.0

    # ------------------------------------------------------------------ events (per env)
    def _set_mode(self, e: int, mode: int) -> None:
        new = PERTURBATIONS.index(_MODES[mode].perturbation)
        if new != PERTURBATIONS.index(_MODES[self.mode[e]].perturbation):
            self.next_event[new, e] = np.nan
            self.until[new, e] = -np.inf
            self.value[new, e] = 0.0
        self.mode[e] = mode

    def _switch(self, e: int, t: float, rng: np.random.Generator) -> None:
        """:meth:`SwitchingEvader._update_mode` of environment ``e``."""
        rate = self.settings.switch_rate
        if math.isnan(self.next_switch[e]):
            self._set_mode(e, int(rng.integers(len(_MODES))))
            self.next_switch[e] = t + float(rng.exponential(1.0 / rate)) if rate > 0 else math.inf
        while t >= self.next_switch[e]:
            others = [m for m in range(len(_MODES)) if m != self.mode[e]]
            self._set_mode(e, others[int(rng.integers(len(others)))])
            self.next_switch[e] += float(rng.exponential(1.0 / rate))

    def _goals(
        self,
        envs: NDArray[np.intp],
        position: NDArray[np.float64],
        box: Box,
        rngs: list[np.random.Generator],
    ) -> NDArray[np.float64]:
        """:meth:`ReactiveEvader._goal_for` of environments ``envs`` (evaders at ``position``).

        The policy tests ``math.dist(position, goal) <= goal_radius``; ``numpy.hypot`` agrees
        with it to a few ulps, so only a distance that close to the radius is re-tested with
        ``math.dist`` itself.
        """
        s = self.settings.infiltrate
        if s.goal is not None:
            return np.tile(box.clip(np.array(s.goal)), (envs.size, 1))
        g = self.goal[envs] - position
        dist = np.hypot(g[:, 0], g[:, 1])
        reached = dist <= s.goal_radius
        for k in np.flatnonzero(np.abs(dist - s.goal_radius) <= 1e-12):
            reached[k] = math.dist(position[k], self.goal[envs[k]]) <= s.goal_radius
        for k in np.flatnonzero(~self.has_goal[envs] | reached):
            e, rng = int(envs[k]), rngs[envs[k]]
            region = shrunk(box, min(s.goal_margin, 0.49 * min(box.width, box.height)))
            self.goal[e] = [
                rng.uniform(region.xmin, region.xmax),
                rng.uniform(region.ymin, region.ymax),
            ]
            self.has_goal[e] = True
        return self.goal[envs]

    def _events(self, kind: int, e: int, t: float, rng: np.random.Generator) -> None:
        """Run the perturbation clock (kind ``kind``) of environment ``e``, as the policy does."""
        rate = self._rates[kind]
        s = self.settings.perturbation
        if math.isnan(self.next_event[kind, e]):
            self.next_event[kind, e] = t + float(rng.exponential(1.0 / rate))
        while t >= self.next_event[kind, e]:
            if kind == _TURN:
                self.value[kind, e] = float(rng.uniform(-s.max_turn, s.max_turn))
            else:
                self.value[kind, e] = float(rng.uniform(s.min_speed_factor, 1.0))
            self.until[kind, e] = self.next_event[kind, e] + s.hold
            self.next_event[kind, e] += float(rng.exponential(1.0 / rate))

    # ------------------------------------------------------------------ the step
    def velocities(
        self,
        evader: NDArray[np.float64],
        pursuers: NDArray[np.float64],
        times: NDArray[np.float64],
        box: Box,
        rngs: list[np.random.Generator],
        envs: NDArray[np.intp],
    ) -> NDArray[np.float64]:
        """Desired velocities [m/s] of the evaders of environments ``envs``, shape (k, 2).

        Parameters
        ----------
        evader : numpy.ndarray, shape (k, 3)
            Their poses.
        pursuers : numpy.ndarray, shape (k, 3, n)
            The pursuers' poses.
        times : numpy.ndarray, shape (k,)
            Each environment's time [s] (non-decreasing per environment).
        box : Box
            The arena.
        rngs : list of numpy.random.Generator
            Every environment's evader stream (indexed by environment).
        envs : numpy.ndarray of int, shape (k,)
            The environments.
        """
        if not self.reactive:
            return np.array(
                [
                    self._policies[e].velocity(
                        evader[k], pursuers[k], float(times[k]), box, rngs[e]
                    )
                    for k, e in enumerate(envs)
                ]
            ).reshape(-1, 2)
        s = self.settings
        if self.switching:
            due = np.isnan(self.next_switch[envs]) | (times >= self.next_switch[envs])
            for k in np.flatnonzero(due):
                self._switch(int(envs[k]), float(times[k]), rngs[envs[k]])
        approach = np.array([_MODES[m].approach == "escape" for m in self.mode[envs]])
        kinds = np.array([PERTURBATIONS.index(_MODES[m].perturbation) for m in self.mode[envs]])
        directions = np.empty((envs.size, 2))
        ex = evader[:, :2]
        inf = np.flatnonzero(~approach)
        if inf.size:
            goals = self._goals(envs[inf], ex[inf], box, rngs)
            directions[inf] = _infiltrate(ex[inf], pursuers[inf, :2], goals, s.infiltrate)
        esc = np.flatnonzero(approach)
        if esc.size:
            directions[esc] = _escape(ex[esc], pursuers[esc, :2], box, s)
        # the perturbations' clocks, then (turn, factor) as _Perturbation.update returns them
        rate = np.array(self._rates)[kinds]
        col = envs
        due = (rate > 0.0) & (
            np.isnan(self.next_event[kinds, col]) | (times >= self.next_event[kinds, col])
        )
        for k in np.flatnonzero(due):
            self._events(int(kinds[k]), int(envs[k]), float(times[k]), rngs[envs[k]])
        on = times < self.until[kinds, col]
        value = self.value[kinds, col]
        turn = np.where(on & (kinds == _TURN), value, 0.0)
        factor = np.where(on & (kinds != _TURN), value, 1.0)
        turning = np.flatnonzero(turn != 0.0)
        if turning.size:
            c = np.array([math.cos(a) for a in turn[turning]])  # as gutopt.geometry.rotate
            sn = np.array([math.sin(a) for a in turn[turning]])
            d = directions[turning]
            directions[turning] = np.column_stack(
                (c * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + c * d[:, 1])
            )
        directions = _slide(ex, directions, box, s.wall_margin, s.wall_influence)
        return (s.speed * factor)[:, None] * directions


def _infiltrate(
    position: NDArray[np.float64],
    pursuers: NDArray[np.float64],
    goals: NDArray[np.float64],
    settings: InfiltrateSettings,
) -> NDArray[np.float64]:
    """:func:`gutopt.pursuit.evaders.infiltrate_direction` of k evaders at once, (k, 2).

    The angular gaps of each evader (a different count of pursuers in range each) are its
    sorted bearings padded with ``inf``; every choice is the policy's own on the valid part.
    """
    k = position.shape[0]
    g = goals - position
    goal_bearing = np.array([math.atan2(b, a) for a, b in g])
    rel = pursuers - position[:, :, None]  # (k, 2, n)
    near = np.hypot(rel[:, 0], rel[:, 1]) < settings.sensing_range
    count = near.sum(axis=1)
    bearings = np.where(near, np.arctan2(rel[:, 1], rel[:, 0]), np.inf)
    starts = np.sort(bearings, axis=1)
    at = np.arange(k)
    last = np.maximum(count - 1, 0)
    widths = np.full(starts.shape, -np.inf)
    cols = np.arange(starts.shape[1])
    valid = cols[None, :] < count[:, None]
    with np.errstate(invalid="ignore"):  # inf - inf in the padding, never used
        inner = np.diff(starts, axis=1)  # valid where both ends are in range
        widths[:, :-1] = np.where(cols[None, :-1] < (count - 1)[:, None], inner, -np.inf)
        widths[at, last] = starts[at, 0] + 2.0 * np.pi - starts[at, last]
        offsets = np.mod(goal_bearing[:, None] - starts, 2.0 * np.pi)
    inside = valid & (offsets < widths)
    widest = widths.argmax(axis=1)
    j = np.where(inside.any(axis=1), inside.argmax(axis=1), widest)
    wj, oj, sj = widths[at, j], offsets[at, j], starts[at, j]
    angle = starts[at, widest] + widths[at, widest] / 2.0
    through = wj >= settings.min_gap
    c = np.minimum(settings.gap_clearance, wj / 2.0)
    clamped = sj + np.minimum(np.maximum(oj, c), wj - c)
    angle = np.where(through, clamped, angle)
    angle = np.where(count > 0, angle, goal_bearing)
    return np.array([[math.cos(a), math.sin(a)] for a in angle]).reshape(k, 2)


def _escape(
    position: NDArray[np.float64],
    pursuers: NDArray[np.float64],
    box: Box,
    settings: EvaderSettings,
) -> NDArray[np.float64]:
    """:func:`gutopt.pursuit.evaders.escape_direction` of k evaders at once, (k, 2)."""
    esc = settings.escape
    units = heading_units(esc.n_headings)
    pts = position[:, :, None] + settings.speed * esc.lookahead * units  # (k, 2, H)
    if pursuers.shape[2]:
        diff = pts[:, :, :, None] - pursuers[:, :, None, :]  # (k, 2, H, n)
        clear = np.hypot(diff[:, 0], diff[:, 1]).min(axis=2)
    else:
        clear = np.zeros((position.shape[0], units.shape[1]))
    inner = shrunk(box, settings.wall_margin)
    wall = np.minimum(
        np.minimum(pts[:, 0] - inner.xmin, inner.xmax - pts[:, 0]),
        np.minimum(pts[:, 1] - inner.ymin, inner.ymax - pts[:, 1]),
    )
    w = esc.wall_weight
    influence = settings.wall_influence
    score = clear + w * np.minimum(wall, influence) + 10.0 * w * np.minimum(wall, 0.0)
    return units[:, score.argmax(axis=1)].T.copy()


def _slide(
    position: NDArray[np.float64],
    direction: NDArray[np.float64],
    box: Box,
    margin: float,
    influence: float,
) -> NDArray[np.float64]:
    """:func:`gutopt.pursuit.evaders.slide_off_walls` of k evaders at once, (k, 2)."""
    inner = shrunk(box, margin)
    x, y = position[:, 0], position[:, 1]
    d = np.column_stack((x - inner.xmin, inner.xmax - x, y - inner.ymin, inner.ymax - y))
    scale = np.minimum(np.maximum(d / influence, 0.0), 1.0)
    out = direction.astype(float).copy()
    out[:, 0] *= np.where(out[:, 0] < 0.0, scale[:, 0], np.where(out[:, 0] > 0.0, scale[:, 1], 1.0))
    out[:, 1] *= np.where(out[:, 1] < 0.0, scale[:, 2], np.where(out[:, 1] > 0.0, scale[:, 3], 1.0))
    norm = np.array([math.hypot(a, b) for a, b in out])
    result = np.empty_like(out)
    big = norm > 1e-9
    result[big] = out[big] / norm[big, None]
    for k in np.flatnonzero(~big):  # straight into a wall: the policy's own rule
        result[k] = slide_off_walls(position[k], direction[k], box, margin, influence)
    return result

"""A pursuit experiment on an rps ``Robotarium`` object: the hardware version of an episode.

The same components as :class:`gutopt.episode.PursuitEpisode` where the platform allows:
the GUT / CB / PP controller and the evader policy from
:mod:`gutopt.episode.components`, the evader-velocity estimator, the paper's initial poses
(or seeded random ones), the capture rule, every random draw from the episode's seed.  What
the hardware imposes instead: the go-to-point :class:`~gutopt.control.ProportionalTracker`
in place of the CasADi MPC, and rps's own barrier certificate (handed in by the caller) in
place of the OSQP filter, both kept within the wheel-speed limits (each nominal scaled on
its own; the barrier's answer scaled for the whole team by one factor, which keeps it
safe: it is a convex combination with standing still).  The loop keeps the Robotarium's
discipline: one ``get_poses()`` per ``step()``, a command for every robot at every iteration
(the testbed pauses robots that get none for 0.5 s), a bounded number of iterations
(``config.max_steps``, 165 s of robot time by default, well under the testbed's 15
minutes), and ``debug()`` (``call_at_scripts_end()`` on the older rps) at the end.

Nothing here imports rps: the caller passes the ``Robotarium`` class and the barrier, so the
module is tested against the real rps in CI and runs unchanged on the testbed.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gutopt import constants
from gutopt.control.estimation import VelocityEstimator
from gutopt.control.tracking.proportional import ProportionalTracker
from gutopt.episode.components import (
    EVADER_PROJECTION_DISTANCE,
    is_captured,
    make_controller,
    make_evader,
)
from gutopt.episode.config import EpisodeConfig
from gutopt.geometry import ARENA
from gutopt.pursuit import PursuitState
from gutopt.scenarios import Scenario, default_scenario, random_scenario
from gutopt.unicycle import si_to_uni, wheel_factors

__all__ = ["HardwareResult", "initial_scenario", "run_experiment"]


Barrier = Callable[[NDArray[np.float64], NDArray[np.float64]], Any]


@dataclass(frozen=True)
class HardwareResult:
    """What one run measured (the exported script prints it as its last line, as JSON).

    Attributes
    ----------
    captured : bool
        Whether the capture rule held before the iteration limit.
    capture_time : float or None
        Experiment time of the capture [s], after the drive to the initial poses.
    steps : int
        Iterations of the experiment loop (the drive to the initial poses excluded).
    path_length : list of float
        Distance travelled by each robot [m], pursuers first, the evader last.
    errors : dict
        rps's error counts at the end (``Robotarium._errors``, integer entries).
    compute_ms_mean, compute_ms_max : float
        Wall time of this script's own work per iteration [ms]: decision, formations and
        tactics, tracking, evader, rps's barrier certificate, ``set_velocities``; rps's
        ``step()`` (simulation, plotting, real-time pacing) and ``get_poses()`` excluded.
    decision_ms_max : float
        Slowest iteration's controller share (ms; GUT decisions happen there).
    barrier_ms_max : float
        Slowest call of rps's own barrier certificate [ms] (cvxopt; in a crowded step it can
        take most of an iteration).
    decisions : dict
        How often each team path was chosen (GUT; empty for CB and PP).
    config : dict
        The episode configuration.
    rps : str
        Which rps API ran it (``"V2.0.0"`` or ``"v1"``) and from where.
    """

    captured: bool
    capture_time: float | None
    steps: int
    path_length: list[float]
    errors: dict[str, int]
    compute_ms_mean: float
    compute_ms_max: float
    decision_ms_max: float
    barrier_ms_max: float
    decisions: dict[str, int]
    config: dict[str, Any] = field(default_factory=dict)
    rps: str = ""

    def as_dict(self) -> dict[str, Any]:
        """Return the result as plain JSON-serialisable data."""
        return asdict(self)


def initial_scenario(config: EpisodeConfig) -> Scenario:
    """Return the initial poses a simulated episode with ``config`` would use.

    Parameters
    ----------
    config : EpisodeConfig
        ``initial_poses`` ``"paper"`` (1, 3 or 5 pursuers) or ``"random"`` (seeded from
        ``config.seed``; centres at least 0.3 m apart).

    Returns
    -------
    Scenario
    """
    if config.initial_poses == "paper":
        return default_scenario(config.n_pursuers)
    pose_seed, _ = np.random.SeedSequence(config.seed).spawn(2)
    return random_scenario(config.n_pursuers, np.random.default_rng(pose_seed))


def _errors(robotarium: Any) -> dict[str, int]:
    raw = getattr(robotarium, "_errors", {}) or {}
    return {str(k): int(v) for k, v in raw.items() if isinstance(v, int | np.integer)}


def run_experiment(
    config: EpisodeConfig,
    robotarium_class: Callable[..., Any],
    barrier: Barrier,
    *,
    show_figure: bool = True,
    sim_in_real_time: bool = True,
    rps_api: str = "",
    clock: Callable[[], float] = time.perf_counter,
    seed_rps: bool = True,
) -> HardwareResult:
    """Run one pursuit experiment on an rps ``Robotarium``.

    Parameters
    ----------
    config : EpisodeConfig
        Team, method, speeds, seed, capture rule, ``max_steps`` (the iteration bound).
    robotarium_class : callable
        ``rps.robotarium.Robotarium`` (V2.0.0 or v1).
    barrier : callable
        ``barrier(dxu, x) -> dxu`` over all robots, e.g. rps's
        ``create_uni_barrier_certificate_with_boundary(safety_radius=0.15)``.
    show_figure, sim_in_real_time : bool
        Passed to the ``Robotarium`` (the submission guide's examples set both True).
    rps_api : str
        Label stored in the result.
    clock : callable
        Wall clock for the compute times [s].
    seed_rps : bool
        rps draws from numpy's and Python's global generators (V2's charger poses, the
        deadlock waypoints of its drive to the start, sensor noise).  True (default) seeds
        them from ``config.seed`` first, so that a local run repeats exactly; this
        experiment's own draws always come from its own generators.

    Returns
    -------
    HardwareResult
    """
    n = config.n_pursuers
    scenario = initial_scenario(config)
    _, evader_seed = np.random.SeedSequence(config.seed).spawn(2)
    rng = np.random.default_rng(evader_seed)
    controller = make_controller(config)
    evader = make_evader(config)
    controller.reset()
    evader.reset()
    tracker = ProportionalTracker()
    limits = np.full(n, config.pursuer_speed)
    estimator = VelocityEstimator(config.velocity_time_constant, constants.DT)
    if seed_rps:
        random.seed(config.seed)
        np.random.seed(config.seed % 2**32)  # noqa: NPY002 (rps's own, global draws)
    r = robotarium_class(
        number_of_robots=n + 1,
        show_figure=show_figure,
        initial_conditions=scenario.poses(),
        sim_in_real_time=sim_in_real_time,
    )
    ids = np.arange(n + 1)
    travelled = np.zeros(n + 1)
    compute: list[float] = []
    decision_max = barrier_max = 0.0
    previous: NDArray[np.float64] | None = None
    capture_time: float | None = None
    steps = 0
    while True:
        x = np.array(r.get_poses(), dtype=np.float64)  # v1 returns its own array
        if previous is not None:
            travelled += np.hypot(*(x[:2] - previous[:2]))
        previous = x
        estimator.update(x[:2, n])
        distances = np.hypot(*(x[:2, :n] - x[:2, n : n + 1]))
        if is_captured(config, distances):
            capture_time = steps * constants.DT
            break
        if steps >= config.max_steps:
            break
        t0 = clock()
        state = PursuitState(
            x[:, :n],
            x[:, n],
            estimator.velocity,
            pursuer_speed=config.pursuer_speed,
            evader_speed=config.evader_speed,
            box=ARENA,
            time=steps * constants.DT,
        )
        command = controller.command(state)
        t1 = clock()
        dxu = np.empty((2, n + 1))
        dxu[:, :n] = tracker.track(x[:, :n], command.references, limits)
        v_evader = evader.velocity(x[:, n], x[:, :n], steps * constants.DT, ARENA, rng)
        dxu[:, n:] = si_to_uni(v_evader.reshape(2, 1), x[:, n:], EVADER_PROJECTION_DISTANCE)
        dxu *= wheel_factors(dxu)  # each nominal within the wheels
        t2 = clock()
        safe = np.array(barrier(dxu, x), dtype=np.float64)
        barrier_max = max(barrier_max, clock() - t2)
        # rps's barrier has no wheel rows: scale the whole team by one factor (a convex
        # combination with standing still keeps every barrier row of a safe state).
        safe *= wheel_factors(safe).min()
        r.set_velocities(ids, safe.copy())  # v1 clips the array it is given in place
        compute.append(clock() - t0)
        decision_max = max(decision_max, t1 - t0)
        r.step()
        steps += 1
    finish = getattr(r, "debug", None) or r.call_at_scripts_end
    finish()
    decisions: dict[str, int] = {}
    for record in getattr(controller, "decisions", ()):
        key = f"{record.formation}/{record.tactic}"
        decisions[key] = decisions.get(key, 0) + 1
    return HardwareResult(
        captured=capture_time is not None,
        capture_time=None if capture_time is None else round(capture_time, 6),
        steps=steps,
        path_length=[round(float(d), 6) for d in travelled],
        errors=_errors(r),
        compute_ms_mean=1e3 * float(np.mean(compute)) if compute else 0.0,
        compute_ms_max=1e3 * max(compute) if compute else 0.0,
        decision_ms_max=1e3 * decision_max,
        barrier_ms_max=1e3 * barrier_max,
        decisions=decisions,
        config=asdict(config),
        rps=rps_api,
    )

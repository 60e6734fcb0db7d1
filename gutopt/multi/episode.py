"""The closed loop of one multi-evader episode.

Per control step: test every free evader for capture, estimate every evader's velocity,
let the controller produce one reference per pursuer, track the references (MPC by
default), let each free evader's own policy choose its velocity (reacting to every
pursuer), filter the commands of the pursuers and the free evaders together through the
barrier certificate with every captured evader as a static obstacle, and step the arena.

A captured evader stops where it was caught (robots cannot vanish on the Robotarium): its
command is zero from then on and its projection point is a static obstacle of the filter,
kept ``safety_radius + 2 d`` away from every other robot's projection point, the same
distance the filter keeps between two robots (so centres stay >= 0.12 m apart). The
episode ends when every evader is captured or at the step limit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import check_instance
from gutopt.arena import Arena
from gutopt.control import Tracker, VelocityEstimator
from gutopt.episode.components import EVADER_PROJECTION_DISTANCE, make_evader
from gutopt.episode.factory import make_tracker
from gutopt.episode.timing import StageClock
from gutopt.metrics import EnergyMeter, pairwise_min_distance
from gutopt.multi.capture import CaptureBook
from gutopt.multi.config import MultiConfig
from gutopt.multi.controllers import MultiController
from gutopt.multi.factory import barrier_limits, make_multi_controller
from gutopt.multi.result import MultiResult
from gutopt.multi.scenario import initial_poses
from gutopt.multi.state import MultiState
from gutopt.pursuit import EvaderPolicy
from safety import UnicycleBarrier, WheelLimits, si_to_uni

__all__ = ["MultiEpisode", "run_multi_episode"]


class MultiEpisode:
    """One multi-evader episode, steppable: build, :meth:`step` until done, :meth:`result`.

    Parameters
    ----------
    config : MultiConfig
        What to run.
    controller : MultiController, optional
        Replace the controller ``config.method`` names.
    tracker : Tracker, optional
        Replace the tracking layer (e.g. a cached MPC tracker; it is ``reset()``).
    poses : array_like, shape (3, P + E), optional
        Initial poses replacing the seeded draw (pursuers first).

    Notes
    -----
    Randomness: ``SeedSequence(config.seed)`` is split into ``1 + E`` streams: the initial
    poses, then one per evader policy, so every evader has its own seeded policy.
    """

    def __init__(
        self,
        config: MultiConfig,
        *,
        controller: MultiController | None = None,
        tracker: Tracker | None = None,
        poses: NDArray[np.float64] | None = None,
    ) -> None:
        check_instance(config, "config", MultiConfig)
        self.config = config
        p, e = config.n_pursuers, config.n_evaders
        streams = np.random.SeedSequence(config.seed).spawn(1 + e)
        if poses is None:
            poses = initial_poses(p, e, np.random.default_rng(streams[0]))
        self._rngs = [np.random.default_rng(s) for s in streams[1:]]
        base = config.base
        self.controller = controller if controller is not None else make_multi_controller(config)
        self.tracker = tracker if tracker is not None else make_tracker(base)
        self.evaders: list[EvaderPolicy] = [make_evader(base) for _ in range(e)]
        for part in (self.controller, self.tracker, *self.evaders):
            part.reset()
        self.arena = Arena(p + e, initial_conditions=poses, skip_initialization=True)
        self._barriers: dict[int, UnicycleBarrier] = {}
        self._limits = np.full(p, config.pursuer_speed)
        dt = self.arena.dt
        # One VelocityEstimator per evader, run on all evaders' columns at once (the same
        # elementwise arithmetic, so the same numbers as E separate estimators).
        self._estimator = VelocityEstimator(config.velocity_time_constant, dt)
        self._poses = self.arena.get_poses()
        self._last_xy = self._poses[:2, p:].copy()
        self._velocities = np.zeros((2, e))
        self._ids: dict[int, NDArray[np.intp]] = {}
        self.captures = CaptureBook(e, base, config.capture_pursuers)
        self._meter = EnergyMeter(self._poses, dt)
        self._min_distance = pairwise_min_distance(self._poses[:2])
        self._min_obstacle = np.inf
        self._trajectory: list[NDArray[np.float64]] | None = (
            [self._poses.copy()] if config.record_trajectory else None
        )
        self._clock = StageClock()
        self._fallbacks = 0
        self._tracking_failures = 0
        self.last_assignment: NDArray[np.intp] | None = None
        self.done = self._check_capture()

    # ------------------------------------------------------------------ pieces

    def barrier(self, n_free: int) -> UnicycleBarrier:
        """Return the safety filter over the pursuers and ``n_free`` free evaders (cached)."""
        barrier = self._barriers.get(n_free)  # every evader is a point: free, or static
        if barrier is None:
            limits = barrier_limits(self.config, n_free)
            barrier = UnicycleBarrier(max_speed=limits, wheel_limits=WheelLimits())
            self._barriers[n_free] = barrier
        return barrier

    @property
    def free(self) -> NDArray[np.intp]:
        """Indices of the evaders not yet captured."""
        return np.flatnonzero(~self.captures.captured)

    def _check_capture(self) -> bool:
        p = self.config.n_pursuers
        # The loop's own finite arrays (P >= capture_pursuers is checked by the config).
        self.captures.trusted_update(self._poses[:2, :p], self._poses[:, p:], self.arena.time)
        return self.captures.all_captured or self.arena.iterations >= self.config.max_steps

    def state(self) -> MultiState:
        """Snapshot of the current poses and velocity estimates for the controller."""
        cfg = self.config
        velocities = self._velocities.copy()
        velocities[:, self.captures.captured] = 0.0
        # The loop's own arrays: snapshot without re-validating them (the box test is made).
        return MultiState.of_poses(
            self._poses,
            velocities,
            self.captures.captured,
            pursuer_speed=cfg.pursuer_speed,
            evader_speed=cfg.evader_speed,
            box=self.arena.box,
            time=self.arena.time,
        )

    def _evader_commands(self, free: NDArray[np.intp]) -> NDArray[np.float64]:
        p, poses, t, box = self.config.n_pursuers, self._poses, self.arena.time, self.arena.box
        out = np.empty((2, free.size))
        pursuers = poses[:, :p]
        for k, j in enumerate(free.tolist()):
            policy = self.evaders[j]
            fast = getattr(policy, "trusted_velocity", None)  # the loop's fast path
            call = policy.velocity if fast is None else fast
            out[:, k] = call(poses[:, p + j], pursuers, t, box, self._rngs[j])
        return si_to_uni(out, poses[:, p + free], EVADER_PROJECTION_DISTANCE)

    def _obstacles(self, captured: NDArray[np.intp]) -> NDArray[np.float64] | None:
        """Projection points [m] of the captured evaders (2, M), or None."""
        if captured.size == 0:
            return None
        d = self.barrier(0).projection_distance
        x = self._poses[:, self.config.n_pursuers + captured]
        return np.vstack((x[0] + d * np.cos(x[2]), x[1] + d * np.sin(x[2])))

    # ------------------------------------------------------------------ the loop

    def step(self) -> bool:
        """Advance one control period; return whether the episode is over."""
        if self.done:
            return True
        cfg, p = self.config, self.config.n_pursuers
        clock = self._clock
        clock.start()
        command = self.controller.command(self.state())
        self.last_assignment = command.assignment
        clock.lap("decision")
        dxu_p = self.tracker.track(self._poses[:, :p], command.references, self._limits)
        self._tracking_failures += int(self.tracker.last_failures)
        clock.lap("tracking")
        free = self.free
        captured = np.flatnonzero(self.captures.captured)
        dxu_e = self._evader_commands(free)
        clock.lap("other")
        ids = self._ids.get(free.size)  # captured stays captured: the size names the set
        if ids is None:
            ids = self._ids[free.size] = np.concatenate((np.arange(p), p + free))
        barrier = self.barrier(free.size)
        safe = barrier(np.hstack((dxu_p, dxu_e)), self._poses[:, ids], self._obstacles(captured))
        used = getattr(barrier, "last_fallback_used", None)  # (without building the report)
        self._fallbacks += int(barrier.last_report.fallback_used if used is None else used)
        clock.lap("safety")
        if ids.size == cfg.n_robots:  # every evader free: ids are 0..N-1
            dxu = safe
        else:
            dxu = np.zeros((2, cfg.n_robots))
            dxu[:, ids] = safe
        self.arena.set_all_velocities(dxu)
        self.arena.step()
        self._poses = self.arena.get_poses()
        clock.lap("arena")
        self.done = self._measure(captured)
        clock.lap("other")
        clock.stop()
        return self.done

    def _measure(self, captured: NDArray[np.intp]) -> bool:
        p, poses = self.config.n_pursuers, self._poses
        self._meter.update(poses, self.arena.applied_velocities)
        xy = poses[:2, p:]
        # VelocityEstimator.update on every evader's column: v + a ((x - x_last) / dt - v).
        est = self._estimator
        raw = (xy - self._last_xy) / est.dt
        self._velocities = self._velocities + est.gain * (raw - self._velocities)
        self._last_xy = xy.copy()
        self._min_distance = min(self._min_distance, pairwise_min_distance(poses[:2]))
        if captured.size:
            xy = poses[:2]
            others = np.ones(xy.shape[1], dtype=bool)
            for j in captured.tolist():
                others[:] = True
                others[p + j] = False
                d = np.hypot(*(xy[:, others] - xy[:, p + j : p + j + 1]))
                self._min_obstacle = min(self._min_obstacle, float(d.min()))
        if self._trajectory is not None:
            self._trajectory.append(poses.copy())
        return self._check_capture()

    def run(self) -> MultiResult:
        """Step until every evader is captured or the step limit; return the result."""
        while not self.step():
            pass
        return self.result()

    def result(self) -> MultiResult:
        """Return the metrics so far (final once :attr:`done`)."""
        p = self.config.n_pursuers
        report = self.arena.report()
        energy = self._meter.results()
        ctrl = self.controller
        decisions = tuple(ctrl.decisions)
        failures = list(ctrl.failures)
        group_records = getattr(ctrl, "group_records", None)
        n_group = 0
        if group_records is not None:
            n_group = len(group_records())
        return MultiResult(
            config=self.config,
            capture_times=tuple(self.captures.times),
            steps=self.arena.iterations,
            pursuer_energy=energy[:p],
            evader_energy=energy[p:],
            min_pair_distance=self._min_distance,
            min_obstacle_distance=float(self._min_obstacle),
            collisions=report.collisions,
            boundary_violations=report.boundary_violations,
            actuator_violations=report.actuator_violations,
            safety_fallbacks=self._fallbacks,
            tracking_failures=self._tracking_failures,
            regroupings=sum(r.regrouped for r in decisions),
            decisions=decisions,
            decision_failures=tuple(failures),
            n_group_decisions=n_group,
            timings=self._clock.timings(),
            wall_time=self._clock.wall,
            trajectory=None if self._trajectory is None else np.stack(self._trajectory),
        )


def run_multi_episode(config: MultiConfig, **components: object) -> MultiResult:
    """Run one multi-evader episode to the end (see :class:`MultiEpisode`)."""
    return MultiEpisode(config, **components).run()  # type: ignore[arg-type]

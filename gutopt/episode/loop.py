"""The closed loop of one pursuit episode.

Per control step: read the poses, test capture, estimate the evader's velocity, let the
controller (GUT, CB, PP, Voronoi, ...) produce one reference per pursuer, track the references (MPC,
speed-limited at ``speed_ratio * v_e``), let the evader policy choose its velocity, filter
every robot's command together through the barrier certificate, and step the arena.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import all_finite, check_instance, fail
from gutopt.arena import Arena
from gutopt.control import PursuitCommand, PursuitController, Tracker, VelocityEstimator
from gutopt.episode.components import (
    EVADER_PROJECTION_DISTANCE,
    evader_unicycle_floats,
    is_captured,
)
from gutopt.episode.config import EpisodeConfig
from gutopt.episode.factory import make_barrier, make_controller, make_evader, make_tracker
from gutopt.episode.result import EpisodeResult
from gutopt.episode.timing import StageClock
from gutopt.metrics import EnergyMeter, pair_distances, pairwise_min_distance
from gutopt.pursuit import EvaderMode, EvaderPolicy, PursuitState
from gutopt.scenarios import Scenario, default_scenario, random_scenario
from safety import UnicycleBarrier

__all__ = ["PursuitEpisode", "run_episode"]


#: What the loop uses of each component: the members of its protocol.
_CONTROLLER = (
    "gutopt.control.PursuitController",
    ("name", "decisions", "failures", "reset", "command"),
)
_TRACKER = ("gutopt.control.Tracker", ("name", "last_failures", "reset", "track"))
_EVADER = ("gutopt.pursuit.EvaderPolicy", ("mode", "reset", "velocity"))


def _check_protocol(part: object, name: str, protocol: tuple[str, tuple[str, ...]]) -> None:
    """Refuse a component that lacks a member of its protocol, naming what is missing."""
    kind, members = protocol
    missing = [m for m in members if not hasattr(part, m)]
    if missing:
        fail(name, f"a {kind} ({', '.join(members)})", part, shown=f"one without {missing}")


def _headings(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(numpy.cos(theta), numpy.sin(theta))`` (2, N) of the poses (3, N)."""
    heading = np.empty((2, poses.shape[1]))
    np.cos(poses[2], out=heading[0])
    np.sin(poses[2], out=heading[1])
    return heading


def _scenario(config: EpisodeConfig, rng: np.random.Generator) -> Scenario:
    if config.initial_poses == "paper":
        return default_scenario(config.n_pursuers)
    return random_scenario(config.n_pursuers, rng)


class PursuitEpisode:
    """One episode, steppable: build it, call :meth:`step` until it is done, read :meth:`result`.

    Parameters
    ----------
    config : EpisodeConfig
        What to run.
    controller, tracker, evader : optional
        Replace the components ``config`` would build (for research on new controllers);
        they must follow :class:`~gutopt.control.PursuitController`,
        :class:`~gutopt.control.Tracker` and :class:`~gutopt.pursuit.EvaderPolicy`.
    barrier : safety.UnicycleBarrier, optional
        Replace the default safety filter.
    scenario : Scenario, optional
        Initial poses replacing ``config.initial_poses`` (its pursuer count must equal
        ``config.n_pursuers``).

    Notes
    -----
    Randomness: one :class:`numpy.random.SeedSequence` from ``config.seed`` is split into
    independent streams for the initial poses and for the evader, so switching the initial
    poses between "paper" and "random" leaves the evader's draws unchanged.
    """

    def __init__(
        self,
        config: EpisodeConfig,
        *,
        controller: PursuitController | None = None,
        tracker: Tracker | None = None,
        evader: EvaderPolicy | None = None,
        barrier: UnicycleBarrier | None = None,
        scenario: Scenario | None = None,
    ) -> None:
        check_instance(config, "config", EpisodeConfig)
        self.config = config
        pose_seed, evader_seed = np.random.SeedSequence(config.seed).spawn(2)
        if scenario is None:
            scenario = _scenario(config, np.random.default_rng(pose_seed))
        else:
            check_instance(scenario, "scenario", Scenario, "a gutopt.scenarios.Scenario or None")
            if scenario.n_pursuers != config.n_pursuers:
                fail(
                    "scenario",
                    f"a scenario of config.n_pursuers = {config.n_pursuers} pursuers",
                    scenario,
                    shown=f"one of {scenario.n_pursuers}",
                )
        self.scenario = scenario
        self._rng = np.random.default_rng(evader_seed)
        self.controller = controller if controller is not None else make_controller(config)
        self.tracker = tracker if tracker is not None else make_tracker(config)
        self.evader = evader if evader is not None else make_evader(config)
        self.barrier = barrier if barrier is not None else make_barrier(config)
        for part, name, protocol in (
            (self.controller, "controller", _CONTROLLER),
            (self.tracker, "tracker", _TRACKER),
            (self.evader, "evader", _EVADER),
        ):
            _check_protocol(part, name, protocol)
            part.reset()
        n = config.n_pursuers
        # The paper's episodes start exactly at their poses (no drive from the chargers).
        self.arena = Arena(
            n + 1, initial_conditions=self.scenario.poses(), skip_initialization=True
        )
        self._ids = np.arange(n + 1)
        self._pursuer_limits = np.full(n, config.pursuer_speed)
        self._estimator = VelocityEstimator(config.velocity_time_constant, self.arena.dt)
        self._poses = self.arena.get_poses()
        self._heading = _headings(self._poses)  # (the barrier's and the arena's, once a step)
        self._estimator.update(self._poses[:2, n])
        self._meter = EnergyMeter(self._poses, self.arena.dt)
        self._min_distance = pairwise_min_distance(self._poses[:2])
        # Where each pursuer-evader pair sits in pair_distances' order: (k, n) for k < n.
        self._evader_pairs = np.flatnonzero(np.triu_indices(n + 1, 1)[1] == n)
        self._trajectory: list[NDArray[np.float64]] | None = (
            [self._poses.copy()] if config.record_trajectory else None
        )
        self._modes: list[tuple[float, EvaderMode]] = []
        self._clock = StageClock()
        self._fallbacks = 0
        self._tracking_failures = 0
        self._capture_time: float | None = None
        self.done = self._check_capture()

    @property
    def distances(self) -> NDArray[np.float64]:
        """Current pursuer-to-evader distances [m], shape (n_pursuers,)."""
        n = self.config.n_pursuers
        return np.hypot(*(self._poses[:2, :n] - self._poses[:2, n : n + 1]))

    def _check_capture(self, distances: NDArray[np.float64] | None = None) -> bool:
        """Test capture on ``distances`` (:attr:`distances` if None); return whether done."""
        if is_captured(self.config, self.distances if distances is None else distances):
            self._capture_time = self.arena.time
            return True
        return self.arena.iterations >= self.config.max_steps

    def step(self) -> bool:
        """Advance one control period; return whether the episode is over.

        ``step()`` is ``advance(track(decide()))``. The six stages of a step, each timed by
        one :class:`StageClock` lap: the decision (controller), the tracking layer, the
        evader's command, the safety filter, the arena step and the measurements (metrics,
        capture test).
        """
        if self.done:
            return True
        return self.advance(self.track(self.decide()))

    def decide(self) -> PursuitCommand:
        """Run the controller on the current state: the first stage of a step.

        Starts the step's clock. The command's ``references`` (2, n_pursuers) are what the
        tracking layer steers at.
        """
        self._clock.start()
        command = self.controller.command(self._state())
        self._clock.lap("decision")
        return command

    def track(self, command: PursuitCommand) -> NDArray[np.float64]:
        """Track the command's references: the pursuers' commands (2, n_pursuers).

        The second stage of a step (``(v [m/s], omega [rad/s])`` per pursuer, within their
        top speed); tracking failures are counted.
        """
        dxu = self._track(command)
        self._clock.lap("tracking")
        return dxu

    def advance(self, pursuer_commands: NDArray[np.float64]) -> bool:
        """Finish the step with these pursuer commands; return whether the episode is over.

        The evader's command, the safety filter over every robot, the arena step and the
        measurements.

        Parameters
        ----------
        pursuer_commands : numpy.ndarray, shape (2, n_pursuers)
            ``(v [m/s], omega [rad/s])`` per pursuer: :meth:`track`'s answer, or a batch's
            (:class:`gutopt.episode.EpisodeBatch`).
        """
        if self.done:
            return True
        clock = self._clock
        v, omega = self._evader_command()
        n = self.config.n_pursuers
        if (
            isinstance(pursuer_commands, np.ndarray)
            and pursuer_commands.dtype == np.float64
            and pursuer_commands.shape == (2, n)
        ):
            # every robot's command, the evader's last: np.hstack's value, without its calls
            dxu = np.empty((2, n + 1))
            dxu[:, :n] = pursuer_commands
            dxu[0, n] = v
            dxu[1, n] = omega
        else:  # (other input as before: np.hstack's promotion, the barrier's checks)
            dxu = np.concatenate((pursuer_commands, np.array(((v,), (omega,)))), axis=1)
        clock.lap("other")
        dxu = self._filter(dxu)
        clock.lap("safety")
        self._advance(dxu)
        clock.lap("arena")
        self.done = self._measure()
        clock.lap("other")
        clock.stop()
        return self.done

    def _state(self) -> PursuitState:
        """Snapshot the current poses and the evader-velocity estimate for the controller."""
        cfg = self.config
        # The loop's own arrays (finite, never modified in place): snapshot without
        # re-validating them; the one check a loop can fail (a robot off the arena) is made.
        return PursuitState.of_poses(
            self._poses,
            self._estimator.velocity,
            pursuer_speed=cfg.pursuer_speed,
            evader_speed=cfg.evader_speed,
            box=self.arena.box,
            time=self.arena.time,
        )

    def _track(self, command: PursuitCommand) -> NDArray[np.float64]:
        """Return the pursuers' commands (2 x n) towards the references, within their top speed."""
        n = self.config.n_pursuers
        dxu = self.tracker.track(self._poses[:, :n], command.references, self._pursuer_limits)
        self._tracking_failures += int(self.tracker.last_failures)
        return dxu

    def _tracked_elsewhere(self, seconds: float, failures: int) -> None:
        """Account for a tracking stage run by a batch: its time share and its failures."""
        self._clock.charge("tracking", seconds)
        self._clock.resume()
        self._tracking_failures += failures

    def _evader_command(self) -> tuple[float, float]:
        """Return the evader policy's velocity as a unicycle command ``(v, omega)``; log modes."""
        n, poses = self.config.n_pursuers, self._poses
        # The loop's own finite arrays: the policy's trusted fast path where it has one
        # (the numbers of ``velocity``, tested), else the validating call.
        fast = getattr(self.evader, "trusted_velocity", None)
        call = self.evader.velocity if fast is None else fast
        velocity = call(poses[:, n], poses[:, :n], self.arena.time, self.arena.box, self._rng)
        mode = self.evader.mode
        modes = self._modes
        # (the policies hand out the same mode objects: identity first, equality decides)
        if not modes or (modes[-1][1] is not mode and modes[-1][1] != mode):
            modes.append((self.arena.time, mode))
        # si_to_uni(velocity.reshape(2, 1), poses[:, n : n + 1], EVADER_PROJECTION_DISTANCE)
        return evader_unicycle_floats(velocity, float(poses[2, n]), EVADER_PROJECTION_DISTANCE)

    def _filter(self, dxu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Filter every robot's command through the barrier certificate together."""
        barrier = self.barrier
        # The loop's own arrays (poses finite, commands checked here): the barrier's fast
        # path where it has one (the numbers of its call, tested), else the validating call.
        trusted = getattr(barrier, "trusted_call", None)
        if trusted is not None and all_finite(dxu):
            safe = trusted(dxu, self._poses, self._heading)
        else:
            safe = barrier(dxu, self._poses)
        # (``last_report.fallback_used``, without building the report where the barrier can)
        used = getattr(barrier, "last_fallback_used", None)
        if used is None:
            used = barrier.last_report.fallback_used
        self._fallbacks += int(used)
        return safe

    def _advance(self, dxu: NDArray[np.float64]) -> None:
        """Command the arena, step it and read the new poses (and their headings)."""
        arena = self.arena
        arena.set_all_velocities(dxu)
        arena.step(heading=self._heading)  # (the poses' headings, computed once a step)
        self._poses = poses = arena.get_poses()
        self._heading = _headings(poses)

    def _measure(self) -> bool:
        """Update the metrics and the velocity estimate; return whether the episode is over."""
        poses = self._poses
        self._meter.update(poses, self.arena.applied_velocities)
        n = self.config.n_pursuers
        self._estimator.trusted_update(float(poses[0, n]), float(poses[1, n]))
        # One hypot over every pair: the minimum pair distance and, among them, the
        # pursuer-evader distances (the values of `distances`: the same differences)
        pairs = pair_distances(poses[:2])
        # (the same minimum either way; Python's is cheaper on a few numbers)
        low = min(pairs.tolist()) if pairs.size <= 32 else float(pairs.min())
        self._min_distance = min(self._min_distance, low)
        if self._trajectory is not None:
            self._trajectory.append(poses.copy())
        return self._check_capture(pairs[self._evader_pairs])

    def run(self) -> EpisodeResult:
        """Step until capture or the step limit and return the result."""
        while not self.step():
            pass
        return self.result()

    def result(self) -> EpisodeResult:
        """Return the metrics so far (final once :attr:`done`)."""
        n = self.config.n_pursuers
        report = self.arena.report()
        energy = self._meter.results()
        return EpisodeResult(
            config=self.config,
            captured=self._capture_time is not None,
            capture_time=self._capture_time,
            steps=self.arena.iterations,
            pursuer_energy=energy[:n],
            evader_energy=energy[n],
            min_pair_distance=self._min_distance,
            collisions=report.collisions,
            boundary_violations=report.boundary_violations,
            actuator_violations=report.actuator_violations,
            safety_fallbacks=self._fallbacks,
            tracking_failures=self._tracking_failures,
            final_distances=tuple(float(d) for d in self.distances),
            decisions=tuple(self.controller.decisions),
            evader_modes=tuple(self._modes),
            timings=self._clock.timings(),
            wall_time=self._clock.wall,
            trajectory=None if self._trajectory is None else np.stack(self._trajectory),
            decision_failures=tuple(self.controller.failures),
        )


def run_episode(config: EpisodeConfig, **components: object) -> EpisodeResult:
    """Run one episode to capture or the step limit.

    Parameters
    ----------
    config : EpisodeConfig
        What to run.
    **components
        Optional ``controller``, ``tracker``, ``evader``, ``barrier`` or ``scenario``
        replacing the defaults (see :class:`PursuitEpisode`).

    Returns
    -------
    EpisodeResult
    """
    return PursuitEpisode(config, **components).run()  # type: ignore[arg-type]

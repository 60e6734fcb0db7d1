"""Several independent episodes stepped in lockstep, one MPC solve per step serving all.

:class:`EpisodeBatch` holds K :class:`~gutopt.episode.PursuitEpisode` objects. One
:meth:`EpisodeBatch.step` runs, for every episode that is not done, the decision stage, then
one batched MPC solve over all their pursuers (each robot warm-started from its own plan),
then each episode's evader, safety filter (its own barrier certificate), arena step and
measurements. Every robot's problem is independent, so an episode stepped in a batch gives
exactly the numbers it gives stepped alone (tested bit for bit); what the batch saves is the
solver's per-call overhead, once per step instead of once per episode, and each stage's code
runs K times in a row while it is hot in the processor's caches.

The phases are public for callers who drive the episodes themselves (a vectorised
environment, say): :meth:`EpisodeBatch.decide` (the controllers' commands),
:meth:`EpisodeBatch.track` (the one solve) and :meth:`EpisodeBatch.advance` (the rest);
:meth:`EpisodeBatch.step` is ``advance(track(decide()))``. Finished episodes are skipped;
:meth:`EpisodeBatch.replace` puts a new episode in a slot (auto-reset).
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from gutopt._validation import check_instance, fail
from gutopt.control import PursuitCommand
from gutopt.episode.config import EpisodeConfig
from gutopt.episode.loop import PursuitEpisode
from gutopt.episode.result import EpisodeResult

if TYPE_CHECKING:
    from gutopt.control.tracking.mpc_tracker import MPCTracker

__all__ = ["EpisodeBatch"]

_KEYS = itertools.count()


class EpisodeBatch:
    """K independent episodes stepped together (see the module notes).

    Parameters
    ----------
    configs : sequence of EpisodeConfig
        One configuration per episode (K >= 1). Episodes with ``tracking="mpc"`` share one
        solver and must then have the same ``mpc_horizon`` and ``mpc_real_time``; the others
        track on their own.
    tracker : MPCTracker, optional
        The shared tracker (built for the configurations' horizon and scheme when omitted,
        compiled
        where a C compiler is found, as :class:`~gutopt.control.MPCTracker` does).

    Attributes
    ----------
    episodes : list of PursuitEpisode
        The episodes, in slot order; their controllers, evaders and barriers are their own.

    Examples
    --------
    >>> from gutopt.episode import EpisodeBatch, EpisodeConfig
    >>> batch = EpisodeBatch([EpisodeConfig(n_pursuers=3, seed=s, max_steps=50) for s in (0, 1)])
    >>> [r.steps for r in batch.run()]
    [50, 50]
    """

    def __init__(
        self, configs: Sequence[EpisodeConfig], *, tracker: MPCTracker | None = None
    ) -> None:
        configs = list(configs)
        if not configs:
            fail("configs", "a non-empty sequence of EpisodeConfig", configs)
        for i, config in enumerate(configs):
            check_instance(config, f"configs[{i}]", EpisodeConfig)
        if tracker is not None:
            from gutopt.control.tracking.mpc_tracker import MPCTracker

            check_instance(tracker, "tracker", MPCTracker, "a gutopt.control.MPCTracker or None")
        self._shared = tracker if tracker is not None else self._make_tracker(configs)
        self.episodes: list[PursuitEpisode] = [self._episode(c) for c in configs]

    # ------------------------------------------------------------------ building
    @staticmethod
    def mpc_scheme(configs: Sequence[EpisodeConfig]) -> tuple[int, bool] | None:
        """Return the ``(mpc_horizon, mpc_real_time)`` the MPC episodes of ``configs`` share.

        Returns
        -------
        tuple of (int, bool) or None
            The shared tracker's horizon [steps] and scheme; None if no episode tracks with
            the MPC.

        Raises
        ------
        ValueError
            If the MPC episodes differ in either (they cannot share one solver).
        """
        schemes = {(c.mpc_horizon, c.mpc_real_time) for c in configs if c.tracking == "mpc"}
        if len(schemes) > 1:
            fail("configs", "MPC episodes of one mpc_horizon and mpc_real_time", sorted(schemes))
        return schemes.pop() if schemes else None

    @classmethod
    def _make_tracker(cls, configs: list[EpisodeConfig]) -> MPCTracker | None:
        scheme = cls.mpc_scheme(configs)
        if scheme is None:
            return None
        from gutopt.control.tracking.mpc_tracker import MPCTracker

        horizon, real_time = scheme
        return MPCTracker(horizon=horizon, real_time=real_time)

    def _episode(self, config: EpisodeConfig) -> PursuitEpisode:
        shared = self._shared
        if config.tracking != "mpc" or shared is None:
            return PursuitEpisode(config)
        horizon = getattr(getattr(shared, "settings", None), "horizon", None)
        if horizon != config.mpc_horizon:
            fail(
                "configs",
                f"MPC episodes of the shared tracker's horizon {horizon}",
                config.mpc_horizon,
            )
        real_time = getattr(shared, "real_time", None)
        if real_time != config.mpc_real_time:
            fail(
                "configs",
                f"MPC episodes of the shared tracker's scheme (mpc_real_time={real_time})",
                config.mpc_real_time,
            )
        return PursuitEpisode(config, tracker=shared.slot(next(_KEYS)))  # type: ignore[attr-defined]

    def replace(self, index: int, config: EpisodeConfig) -> PursuitEpisode:
        """Put a new episode of ``config`` in slot ``index`` (the old one's warm starts go).

        Returns
        -------
        PursuitEpisode
            The new episode.
        """
        check_instance(config, "config", EpisodeConfig)
        if not 0 <= index < len(self.episodes):
            fail("index", f"a slot in [0, {len(self.episodes) - 1}]", index)
        old = self.episodes[index]
        if self._slot(old) is not None:
            old.tracker.reset()
        self.episodes[index] = self._episode(config)
        return self.episodes[index]

    def _slot(self, episode: PursuitEpisode) -> object | None:
        """Return the episode's slot in the shared tracker, or None if it tracks on its own."""
        slot = episode.tracker
        return slot if getattr(slot, "shared", None) is self._shared and self._shared else None

    # ------------------------------------------------------------------ stepping
    @property
    def done(self) -> tuple[bool, ...]:
        """Per slot, whether its episode is over."""
        return tuple(e.done for e in self.episodes)

    def decide(self) -> list[PursuitCommand | None]:
        """Return the controllers' commands of the running episodes (None for finished ones)."""
        return [None if e.done else e.decide() for e in self.episodes]

    def track(self, commands: Sequence[PursuitCommand | None]) -> list[NDArray[np.float64] | None]:
        """Track every command: one solve for all the shared-solver episodes.

        Parameters
        ----------
        commands : sequence of PursuitCommand or None
            :meth:`decide`'s answer (None: the slot's episode is over).

        Returns
        -------
        list of numpy.ndarray or None
            Per slot, the pursuers' commands (2, n_pursuers).
        """
        out: list[NDArray[np.float64] | None] = [None] * len(self.episodes)
        shared: list[int] = []
        for i, (episode, command) in enumerate(zip(self.episodes, commands, strict=True)):
            if command is None:
                continue
            if self._slot(episode) is None:
                episode._clock.resume()  # the other episodes' decisions are not its time
                out[i] = episode.track(command)
            else:
                shared.append(i)
        if shared:
            self._track_shared(shared, commands, out)
        return out

    def _track_shared(
        self,
        slots: list[int],
        commands: Sequence[PursuitCommand | None],
        out: list[NDArray[np.float64] | None],
    ) -> None:
        episodes = [self.episodes[i] for i in slots]
        counts = [e.config.n_pursuers for e in episodes]
        poses = np.hstack([e._poses[:, :n] for e, n in zip(episodes, counts, strict=True)])
        refs = np.hstack([commands[i].references for i in slots])  # type: ignore[union-attr]
        limits = np.concatenate([e._pursuer_limits for e in episodes])
        ids = tuple(
            robot for e, n in zip(episodes, counts, strict=True) for robot in e.tracker.ids(n)
        )
        shared = self._shared
        start = time.perf_counter()
        u0 = shared.track(poses, refs, limits, ids=ids)  # type: ignore[union-attr, call-arg]
        elapsed = time.perf_counter() - start
        failed = shared.last_solution.fallback  # type: ignore[union-attr]
        total, offset = sum(counts), 0
        for i, episode, n in zip(slots, episodes, counts, strict=True):
            part = slice(offset, offset + n)
            offset += n
            failures = int(np.count_nonzero(failed[part]))
            episode.tracker.last_failures = failures
            episode._tracked_elsewhere(elapsed * n / total, failures)
            out[i] = u0[:, part]

    def advance(self, pursuer_commands: Sequence[NDArray[np.float64] | None]) -> tuple[bool, ...]:
        """Finish the step of every running episode; return :attr:`done`."""
        for episode, dxu in zip(self.episodes, pursuer_commands, strict=True):
            if dxu is not None and not episode.done:
                episode._clock.resume()  # nor are the other episodes' stages
                episode.advance(dxu)
        return self.done

    def step(self) -> tuple[bool, ...]:
        """Advance every running episode by one control period; return :attr:`done`."""
        return self.advance(self.track(self.decide()))

    def run(self) -> list[EpisodeResult]:
        """Step until every episode is over; return their results in slot order."""
        while not all(self.step()):
            pass
        return [e.result() for e in self.episodes]

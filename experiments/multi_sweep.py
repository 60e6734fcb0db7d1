"""The ``multi`` grid: teams (P, E) x speed ratios x multi-evader methods x seeded trials.

Seeds follow :mod:`experiments.sweep` (common random numbers): trial ``k`` of team
``(P, E)`` at ratio ``r`` is seeded from ``SeedSequence(base_seed, spawn_key=(P, E,
round(r * 1e6), k))`` whatever the method, so every method faces the same initial poses and
the same evader random streams. Rows go through the same store, lock and resume machinery
as the ``paper`` grid (:class:`experiments.store.ResultStore`, :func:`results_lock`,
:func:`experiments.runner.pending_specs`); only the rows' columns differ.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

import gutopt
from experiments.backends import Backend, LocalBackend
from experiments.platform_info import platforms_of
from experiments.runner import (
    ResultsExistError,
    RunSummary,
    check_layout,
    layout_probe,
    pending_specs,
    settings_diff,
)
from experiments.store import RESULTS_FILE, ResultsError, ResultStore, results_lock, write_atomic
from experiments.sweep import RATIO_RESOLUTION, config_hash, in_layout, missing_column
from experiments.worker import Row, cached_tracker
from gutopt._validation import (
    check_choice,
    check_distinct,
    check_integer,
    check_positive,
    fail,
)
from gutopt.episode import TRACKERS
from gutopt.multi import MULTI_METHODS, MultiConfig, MultiResult

__all__ = [
    "MULTI_SWEEP",
    "QUICK_MULTI_SWEEP",
    "MultiSpec",
    "MultiSweep",
    "multi_config_from_row",
    "multi_seed",
    "run_multi_recorded",
    "run_multi_spec",
    "run_multi_sweep",
]

#: MultiConfig fields the sweep sets itself.
_SWEEP_FIELDS = (
    "n_pursuers",
    "n_evaders",
    "speed_ratio",
    "method",
    "seed",
    "max_steps",
    "tracking",
)
SWEEP_FILE = "sweep.json"


def multi_seed(
    base_seed: int, n_pursuers: int, n_evaders: int, speed_ratio: float, trial: int
) -> int:
    """Seed of one trial of team (P, E) at ``speed_ratio``, the same for every method."""
    check_integer(base_seed, "base_seed", minimum=0)
    check_integer(trial, "trial", minimum=0)
    key = (n_pursuers, n_evaders, round(speed_ratio / RATIO_RESOLUTION), trial)
    sequence = np.random.SeedSequence(base_seed, spawn_key=key)
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def multi_key(config: MultiConfig) -> str:
    """Identity of an episode: a hash of every field but ``record_trajectory`` (16 hex).

    A field at its legacy value (:data:`experiments.sweep.LEGACY_FIELDS`) is left out, so
    converged-MPC episodes keep the keys they had before ``mpc_real_time`` existed.
    """
    return config_hash(config.as_dict())


@dataclass(frozen=True)
class MultiSpec:
    """One episode of the grid: its configuration and trial index."""

    config: MultiConfig
    trial: int

    @property
    def key(self) -> str:
        """:func:`multi_key` of the config."""
        return multi_key(self.config)

    @property
    def cell(self) -> tuple[int, int, float, str]:
        """(P, E, ratio, method)."""
        c = self.config
        return (c.n_pursuers, c.n_evaders, c.speed_ratio, c.method)


@dataclass(frozen=True)
class MultiSweep:
    """A grid of multi-evader episodes.

    Parameters
    ----------
    teams : tuple of (int, int)
        (P, E) pairs, P + E <= 20.
    speed_ratios : tuple of float
        Vp : Ve values.
    methods : tuple of str
        From :data:`gutopt.multi.MULTI_METHODS`.
    trials : int
        Trials per cell.
    base_seed : int
        Seed of every trial's seed (:func:`multi_seed`).
    max_steps : int
        Step limit per episode (0.033 s each).
    tracking : str
        ``"mpc"`` or ``"proportional"``.
    overrides : tuple of (str, object)
        Further :class:`~gutopt.multi.MultiConfig` fields for every episode.
    """

    teams: tuple[tuple[int, int], ...] = ((4, 2), (6, 2), (6, 3), (9, 3), (12, 4), (16, 4))
    speed_ratios: tuple[float, ...] = (0.8, 1.05, 1.5)
    methods: tuple[str, ...] = MULTI_METHODS
    trials: int = 4
    base_seed: int = 0
    max_steps: int = 1500
    tracking: str = "mpc"
    overrides: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        teams = tuple(tuple(int(x) for x in t) for t in check_distinct(self.teams, "teams"))
        for t in teams:
            if len(t) != 2:
                fail("teams", "(P, E) pairs", self.teams)
        ratios = tuple(
            check_positive(r, "speed_ratios", "Vp/Ve")
            for r in check_distinct(self.speed_ratios, "speed_ratios")
        )
        methods = check_distinct(self.methods, "methods")
        for m in methods:
            check_choice(m, "methods", MULTI_METHODS)
        check_choice(self.tracking, "tracking", TRACKERS)
        for name in ("trials", "max_steps"):
            check_integer(getattr(self, name), name, minimum=1)
        check_integer(self.base_seed, "base_seed", minimum=0)
        overrides = tuple(tuple(item) for item in self.overrides)
        known = {f.name for f in fields(MultiConfig)}
        for item in overrides:
            if len(item) != 2 or item[0] not in known or item[0] in _SWEEP_FIELDS:
                fail(
                    "overrides",
                    f"(field, value) pairs of MultiConfig fields but {_SWEEP_FIELDS}",
                    item,
                )
        object.__setattr__(self, "teams", teams)
        object.__setattr__(self, "speed_ratios", ratios)
        object.__setattr__(self, "methods", methods)
        object.__setattr__(self, "overrides", overrides)
        for p, e in teams:
            for r in ratios:
                for m in methods:
                    self.config(p, e, r, m, 0)

    @property
    def n_episodes(self) -> int:
        """Episodes in the grid."""
        return len(self.teams) * len(self.speed_ratios) * len(self.methods) * self.trials

    def config(self, p: int, e: int, ratio: float, method: str, trial: int) -> MultiConfig:
        """Build the :class:`MultiConfig` of one episode (ValueError if invalid)."""
        return MultiConfig(
            n_pursuers=p,
            n_evaders=e,
            speed_ratio=ratio,
            method=method,
            seed=multi_seed(self.base_seed, p, e, ratio, trial),
            max_steps=self.max_steps,
            tracking=self.tracking,
            **dict(self.overrides),
        )

    def specs(self) -> list[MultiSpec]:
        """Every episode, ordered by team, ratio, method, trial."""
        return [
            MultiSpec(self.config(p, e, r, m, k), k)
            for p, e in self.teams
            for r in self.speed_ratios
            for m in self.methods
            for k in range(self.trials)
        ]

    def shared_settings(self) -> dict[str, object]:
        """Return the fields every episode shares (all but the grid's)."""
        return _shared(self.config(*self.teams[0], self.speed_ratios[0], self.methods[0], 0))

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON description (``sweep.json``)."""
        return {
            "teams": [list(t) for t in self.teams],
            "speed_ratios": list(self.speed_ratios),
            "methods": list(self.methods),
            "trials": self.trials,
            "base_seed": self.base_seed,
            "max_steps": self.max_steps,
            "tracking": self.tracking,
            "overrides": dict(self.overrides),
        }

    def with_changes(self, **changes: object) -> MultiSweep:
        """Return a validated copy with some fields replaced."""
        return replace(self, **changes)  # type: ignore[arg-type]


#: The ``multi`` command's defaults: the issue's six teams x the paper's three ratios x the
#: six multi-evader methods (with the ``gut-split-pp`` ablation), four trials (432
#: episodes), a 1,500-step (49.5 s) cap, MPC tracking (README, "Several evaders", for the
#: measured time).
MULTI_SWEEP = MultiSweep()
#: ``multi --quick``: two teams, the two extreme ratios, one trial, 600 steps.
QUICK_MULTI_SWEEP = MultiSweep(
    teams=((4, 2), (12, 4)), speed_ratios=(0.8, 1.5), trials=1, max_steps=600
)


def _shared(config: MultiConfig) -> dict[str, object]:
    data = config.as_dict()
    for name in ("n_pursuers", "n_evaders", "speed_ratio", "method", "seed", "record_trajectory"):
        data.pop(name)
    return data


_PARSERS = {
    "int": int,
    "float": float,
    "str": str,
    "bool": lambda s: {"True": True, "False": False}[s],
}


def multi_config_from_row(row: dict[str, str]) -> MultiConfig:
    """Rebuild the :class:`MultiConfig` of a saved row (ValueError if a field is bad)."""
    values: dict[str, object] = {}
    for f in fields(MultiConfig):
        if f.name == "record_trajectory":
            continue
        if f.name not in row:
            values[f.name] = missing_column(f.name)
            continue
        try:
            values[f.name] = _PARSERS[str(f.type)](row[f.name])
        except (KeyError, ValueError) as exc:
            raise ValueError(f"column {f.name!r}: {exc}") from None
    return MultiConfig(**values)  # type: ignore[arg-type]


def result_row(spec: MultiSpec, result: MultiResult) -> Row:
    """One CSV row: key, trial, version, then :meth:`MultiResult.summary` (wall time last)."""
    row: Row = {"episode_key": spec.key, "trial": spec.trial, "gutopt_version": gutopt.__version__}
    row.update(result.summary())
    return row


def run_multi_spec(spec: MultiSpec) -> Row:
    """Run one episode (reusing this process's tracker) and return its row."""
    from gutopt.multi.episode import run_multi_episode

    tracker = cached_tracker(spec.config.base)
    return result_row(spec, run_multi_episode(spec.config, tracker=tracker))


def _probe_row(spec: MultiSpec) -> Row:
    """Return the row of a one-step, proportional-tracker run of ``spec`` (its columns)."""
    from gutopt.multi.episode import run_multi_episode

    probe = layout_probe(spec.config)
    return result_row(replace(spec, config=probe), run_multi_episode(probe))


def run_multi_recorded(config: MultiConfig) -> MultiResult:
    """Run one episode with its trajectory recorded (figures, animations)."""
    from gutopt.multi.episode import run_multi_episode

    recorded = replace(config, record_trajectory=True)
    return run_multi_episode(recorded, tracker=cached_tracker(config.base))


def _check_store(store: ResultStore, sweep: MultiSweep) -> None:
    wanted = sweep.shared_settings()
    for index, row in enumerate(store.rows()):
        where = f"{store.path}:{index + 2}"
        try:
            config = multi_config_from_row(row)
        except ValueError as exc:
            raise ResultsError(f"{where}: {exc}") from None
        if row.get("gutopt_version") != gutopt.__version__:
            raise ResultsExistError(
                f"{where} is a row of gutopt {row.get('gutopt_version')!r}, this is "
                f"{gutopt.__version__}; resume into a new --out directory instead"
            )
        found = _shared(config)
        if found != wanted:
            raise ResultsExistError(
                f"{store.path} holds episodes with other settings "
                f"({settings_diff(found, wanted)}); resume with the "
                "same settings or use another --out directory"
            )
        seed = multi_seed(
            sweep.base_seed,
            config.n_pursuers,
            config.n_evaders,
            config.speed_ratio,
            int(row["trial"]),
        )
        if config.seed != seed:
            raise ResultsExistError(
                f"{store.path} holds episodes of another base seed; resume with the --seed "
                "of the first run or use another --out directory"
            )


def run_multi_sweep(
    sweep: MultiSweep,
    out_dir: str | os.PathLike[str],
    *,
    backend: Backend | None = None,
    resume: bool = False,
    progress: bool = True,
    log: Callable[[str], None] | None = None,
) -> RunSummary:
    """Run every episode of ``sweep`` not yet in ``out_dir``; append each row as it ends.

    The guarantees are those of :func:`experiments.runner.run_sweep`: one writer per
    directory (lock), rows appended atomically and durably, a partial last line discarded,
    resume refusing rows of another version, other shared settings or another base seed.

    Raises
    ------
    ResultsExistError
        Results exist and ``resume`` is false, or they do not belong to this sweep.
    experiments.backends.TaskFailed
        An episode raised (every row finished before is saved).
    """
    from tqdm import tqdm

    with results_lock(out_dir) as out:
        start = time.perf_counter()
        store = ResultStore(out / RESULTS_FILE, repair=resume)
        if len(store) and not resume:
            raise ResultsExistError(
                f"{store.path} already holds {len(store)} episodes; pass --resume to continue "
                "it or choose another --out directory"
            )
        _check_store(store, sweep)
        specs = sweep.specs()
        todo = pending_specs(specs, store)  # type: ignore[arg-type]
        if len(store) and todo:  # refuse another build's header before any episode runs
            check_layout(store, _probe_row(todo[0]))
        meta = {
            "gutopt_version": gutopt.__version__,
            "multi": sweep.as_dict(),
            "platforms": platforms_of(out / SWEEP_FILE),
        }
        write_atomic(out / SWEEP_FILE, json.dumps(meta, indent=2) + "\n")
        own = backend is None
        backend = backend if backend is not None else LocalBackend()
        episode_time, steps = 0.0, 0
        bar = tqdm(
            total=len(todo),
            unit="episode",
            file=sys.stderr,
            disable=None if progress and todo else True,
        )
        try:
            with store:
                for _, row in backend.map_unordered(run_multi_spec, todo):
                    store.append(in_layout(row, store.columns))
                    episode_time += float(row["wall_time"])
                    steps += int(row["steps"])
                    bar.update(1)
        finally:
            bar.close()
            if own:
                backend.close()
        return RunSummary(
            out_dir=Path(out),
            planned=len(specs),
            skipped=len(specs) - len(todo),
            completed=len(todo),
            discarded_bytes=store.discarded_bytes,
            wall_time=time.perf_counter() - start,
            episode_time=episode_time,
            steps=steps,
            repaired_duplicates=store.dropped_duplicates,
        )

"""Sweeps: a grid of team sizes x speed ratios x methods x trials, with per-trial seeds.

The paper's grid and the quick grid are the two presets :data:`PAPER_SWEEP` and
:data:`QUICK_SWEEP`; change the defaults of the ``paper`` command here, in one place.

Seeds (common random numbers)
-----------------------------
The seed of trial ``k`` of team size ``n`` at speed ratio ``r`` is drawn from
``numpy.random.SeedSequence(base_seed, spawn_key=(n, round(r * 1e6), k))``. It does not
depend on the method, so CB, PP and GUT of one (team size, ratio, trial) face the same
evader random stream and the same initial poses: the comparison between methods is paired
(common random numbers) and its variance is lower than with independent seeds. The realised
evader paths still differ between methods, because the evader reacts to the pursuers.
Adding trials, team sizes or ratios never changes the seeds of the existing episodes, so a
sweep can be extended with ``--resume``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, fields, replace

import numpy as np

from gutopt._validation import (
    check_choice,
    check_distinct,
    check_integer,
    check_positive,
    fail,
)
from gutopt.episode import METHODS, TRACKERS, EpisodeConfig

__all__ = [
    "GRID_FIELDS",
    "LEGACY_COLUMNS",
    "LEGACY_FIELDS",
    "PAPER_SWEEP",
    "QUICK_SWEEP",
    "RATIO_RESOLUTION",
    "EpisodeSpec",
    "SweepConfig",
    "config_from_row",
    "config_hash",
    "episode_key",
    "in_layout",
    "missing_column",
    "scheme_overrides",
    "shared_settings",
    "trial_seed",
]

#: Speed ratios are identified to this resolution when deriving seeds (Vp/Ve units).
RATIO_RESOLUTION = 1e-6

#: EpisodeConfig fields that vary across a sweep's grid; every other field is a shared setting.
GRID_FIELDS: tuple[str, ...] = ("n_pursuers", "speed_ratio", "method", "seed")

#: EpisodeConfig fields a sweep sets itself (not allowed in ``SweepConfig.overrides``).
_SWEEP_FIELDS = ("n_pursuers", "speed_ratio", "method", "seed", "max_steps", "tracking")


def trial_seed(base_seed: int, n_pursuers: int, speed_ratio: float, trial: int) -> int:
    """Seed of one trial, the same for every method (common random numbers).

    Parameters
    ----------
    base_seed : int
        The sweep's seed (>= 0).
    n_pursuers : int
        Team size (>= 1).
    speed_ratio : float
        Vp / Ve (> 0), identified to :data:`RATIO_RESOLUTION`.
    trial : int
        Trial index (>= 0).

    Returns
    -------
    int
        A seed in [0, 2**63), from ``SeedSequence(base_seed, spawn_key=(n, ratio, trial))``.
    """
    check_integer(base_seed, "base_seed", minimum=0)
    check_integer(n_pursuers, "n_pursuers", minimum=1)
    check_integer(trial, "trial", minimum=0)
    check_positive(speed_ratio, "speed_ratio", "Vp/Ve")
    ratio_key = round(speed_ratio / RATIO_RESOLUTION)
    sequence = np.random.SeedSequence(base_seed, spawn_key=(n_pursuers, ratio_key, trial))
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def episode_key(config: EpisodeConfig) -> str:
    """Identity of an episode: a hash of every config field except ``record_trajectory``.

    Two configurations with the same key run the same episode (the seed is a field), so
    ``--resume`` skips an episode whose key is already in the results. A field added later
    is left out of the hash while it has the value of :data:`LEGACY_FIELDS` (what earlier
    versions ran), so such an episode keeps the key it had before the field existed.

    Returns
    -------
    str
        16 hexadecimal digits (the head of a SHA-256).
    """
    return config_hash(config.as_dict())


def config_hash(data: dict[str, object]) -> str:
    """Return 16 hex digits of a SHA-256 of a config's fields (an episode's identity).

    ``record_trajectory`` is left out, and so is each field of :data:`LEGACY_FIELDS` while it
    has its legacy value. Shared by :func:`episode_key` and the multi-evader sweep's key.
    """
    data = dict(data)
    data.pop("record_trajectory", None)
    for name, legacy in LEGACY_FIELDS.items():
        if data.get(name) == legacy:
            del data[name]
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode of a sweep: its configuration and its trial index.

    Attributes
    ----------
    config : EpisodeConfig
        What to run (the seed is in it).
    trial : int
        Trial index within its (team size, ratio, method) cell.
    """

    config: EpisodeConfig
    trial: int

    @property
    def key(self) -> str:
        """The episode's identity, :func:`episode_key` of its config."""
        return episode_key(self.config)

    @property
    def cell(self) -> tuple[int, float, str]:
        """(team size, speed ratio, method)."""
        c = self.config
        return (c.n_pursuers, c.speed_ratio, c.method)


@dataclass(frozen=True)
class SweepConfig:
    """A grid of episodes: team sizes x speed ratios x methods x trials.

    Parameters
    ----------
    team_sizes : tuple of int
        Numbers of pursuers (each >= 1; the paper's initial poses exist for 1, 3 and 5).
    speed_ratios : tuple of float
        Vp : Ve values (each > 0, and ``ratio * evader_speed <= 0.2 m/s``).
    methods : tuple of str
        Pursuit methods (from :data:`gutopt.episode.METHODS`).
    trials : int
        Trials per (team size, ratio, method) cell (>= 1).
    base_seed : int
        Seed from which every trial's seed is derived (:func:`trial_seed`).
    max_steps : int
        Step limit per episode (one step = 0.033 s); 5,000 is the authors' 165 s cap.
    tracking : str
        Tracking layer, ``"mpc"`` or ``"proportional"``.
    overrides : tuple of (str, object)
        Further :class:`~gutopt.episode.EpisodeConfig` fields for every episode, e.g.
        ``(("evader", "waypoint"),)``; the fields above cannot be overridden here.
    """

    team_sizes: tuple[int, ...] = (1, 3, 5)
    speed_ratios: tuple[float, ...] = (0.8, 1.05, 1.5)
    methods: tuple[str, ...] = ("cb", "pp", "gut")
    trials: int = 10
    base_seed: int = 0
    max_steps: int = 5000
    tracking: str = "mpc"
    overrides: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        sizes = check_distinct(self.team_sizes, "team_sizes")
        ratios = check_distinct(self.speed_ratios, "speed_ratios")
        methods = check_distinct(self.methods, "methods")
        sizes = tuple(check_integer(n, "team_sizes", minimum=1) for n in sizes)
        ratios = tuple(check_positive(r, "speed_ratios", "Vp/Ve") for r in ratios)
        for m in methods:
            check_choice(m, "methods", METHODS)
        check_choice(self.tracking, "tracking", TRACKERS)
        for name in ("trials", "max_steps"):
            check_integer(getattr(self, name), name, minimum=1)
        check_integer(self.base_seed, "base_seed", minimum=0)
        overrides = tuple(tuple(item) for item in self.overrides)
        known = {f.name for f in fields(EpisodeConfig)}
        for item in overrides:
            if len(item) != 2 or item[0] not in known or item[0] in _SWEEP_FIELDS:
                expectation = f"(field, value) pairs of EpisodeConfig fields but {_SWEEP_FIELDS}"
                fail("overrides", expectation, item)
        object.__setattr__(self, "team_sizes", sizes)
        object.__setattr__(self, "speed_ratios", ratios)
        object.__setattr__(self, "methods", methods)
        object.__setattr__(self, "overrides", overrides)
        # Validate every cell once (speed limit, initial poses per team size, ...).
        for n in self.team_sizes:
            for r in self.speed_ratios:
                for m in self.methods:
                    self.episode_config(n, r, m, trial=0)

    @property
    def n_episodes(self) -> int:
        """Episodes in the grid."""
        return len(self.team_sizes) * len(self.speed_ratios) * len(self.methods) * self.trials

    def episode_config(
        self, n_pursuers: int, speed_ratio: float, method: str, trial: int
    ) -> EpisodeConfig:
        """Build the :class:`EpisodeConfig` of one episode of the grid (ValueError if invalid)."""
        return EpisodeConfig(
            n_pursuers=n_pursuers,
            speed_ratio=speed_ratio,
            method=method,
            seed=trial_seed(self.base_seed, n_pursuers, speed_ratio, trial),
            max_steps=self.max_steps,
            tracking=self.tracking,
            **dict(self.overrides),
        )

    def shared_settings(self) -> dict[str, object]:
        """Return the configuration fields every episode shares (all but :data:`GRID_FIELDS`)."""
        n, r, m = self.team_sizes[0], self.speed_ratios[0], self.methods[0]
        return shared_settings(self.episode_config(n, r, m, trial=0))

    def specs(self) -> list[EpisodeSpec]:
        """Every episode, ordered by team size, ratio, method, trial."""
        return [
            EpisodeSpec(config=self.episode_config(n, r, m, k), trial=k)
            for n in self.team_sizes
            for r in self.speed_ratios
            for m in self.methods
            for k in range(self.trials)
        ]

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON description (written to ``sweep.json``)."""
        return {
            "team_sizes": list(self.team_sizes),
            "speed_ratios": list(self.speed_ratios),
            "methods": list(self.methods),
            "trials": self.trials,
            "base_seed": self.base_seed,
            "max_steps": self.max_steps,
            "tracking": self.tracking,
            "overrides": {k: v for k, v in self.overrides},
        }

    def with_changes(self, **changes: object) -> SweepConfig:
        """Return a copy with some fields replaced (validated again)."""
        return replace(self, **changes)  # type: ignore[arg-type]


#: The ``paper`` command's defaults: the paper's grid and methods plus the cooperative Voronoi
#: baseline, ten trials, and the authors' scripts' 5,000-step (165 s) cap. Uncaptured episodes
#: run to the cap and cost most of the time, so ``--max-steps 2000`` (66 s) roughly halves a
#: run (measured times: the README's "Benchmarks").
PAPER_SWEEP = SweepConfig(methods=("cb", "pp", "gut", "voronoi"), max_steps=5000)

#: ``paper --quick``: every team size, the two extreme ratios, two trials, a 49.5 s cap.
QUICK_SWEEP = SweepConfig(
    methods=("cb", "pp", "gut", "voronoi"), speed_ratios=(0.8, 1.5), trials=2, max_steps=1500
)


def shared_settings(config: EpisodeConfig) -> dict[str, object]:
    """Return the fields of ``config`` outside :data:`GRID_FIELDS` and ``record_trajectory``."""
    data = config.as_dict()
    for name in (*GRID_FIELDS, "record_trajectory"):
        data.pop(name)
    return data


def _parse_bool(text: str) -> bool:
    if text in ("True", "true", "1"):
        return True
    if text in ("False", "false", "0"):
        return False
    raise ValueError(f"expected True or False, got {text!r}")


#: Config fields added after results were first written, with the value that reproduces what
#: a row without the column ran: before ``mpc_real_time`` the MPC always converged.
LEGACY_FIELDS: dict[str, object] = {"mpc_real_time": False}

#: Every column added after results were first written, with the value a row can hold while
#: its file's header lacks the column (:func:`in_layout`): the :data:`LEGACY_FIELDS`, and the
#: ``decision_failures`` count, which an older file's rows can only say when it is 0.
LEGACY_COLUMNS: dict[str, object] = {**LEGACY_FIELDS, "decision_failures": 0}


def scheme_overrides(mpc_real_time: bool) -> tuple[tuple[str, object], ...]:
    """Return the :attr:`SweepConfig.overrides` of an MPC scheme.

    None for the default real-time iteration, so default runs keep their sweep description;
    ``mpc_real_time=False`` for the converged solve.
    """
    return () if mpc_real_time else (("mpc_real_time", False),)


def missing_column(name: str) -> object:
    """Return the value a row without column ``name`` ran with (:data:`LEGACY_FIELDS`).

    Raises
    ------
    ValueError
        If ``name`` is not a legacy field (the row is not a results row of any version).
    """
    if name not in LEGACY_FIELDS:
        raise ValueError(f"result row has no {name!r} column")
    return LEGACY_FIELDS[name]


def in_layout(row: dict[str, object], columns: list[str] | None) -> dict[str, object]:
    """Return ``row`` in the layout of a results file written before some fields existed.

    A column of :data:`LEGACY_COLUMNS` that the file's header lacks is dropped where the row
    holds the legacy value (reading the row back restores a config field's value,
    :func:`config_from_row`), so a converged episode without decision failures resumed into an
    older directory is written as its rows were. Any other row is returned unchanged (the
    store then refuses a mismatch, naming the columns).

    Parameters
    ----------
    row : dict
        A result row.
    columns : list of str or None
        The file's header (None: a new file, any layout).
    """
    if columns is None or list(row) == columns:
        return row
    drop = {k for k, v in LEGACY_COLUMNS.items() if k in row and k not in columns and row[k] == v}
    return {k: v for k, v in row.items() if k not in drop} if drop else row


_PARSERS = {"int": int, "float": float, "str": str, "bool": _parse_bool}


def config_from_row(row: dict[str, str]) -> EpisodeConfig:
    """Rebuild the :class:`EpisodeConfig` of a saved result row (strings from the CSV).

    Raises
    ------
    ValueError
        If a config field is missing from the row or does not parse.

    Notes
    -----
    Rows written before a field existed are read with that field's behaviour of the time
    (:data:`LEGACY_FIELDS`): a row without ``mpc_real_time`` came from the converged MPC.
    """
    values: dict[str, object] = {}
    for f in fields(EpisodeConfig):
        if f.name not in row:
            if f.name == "record_trajectory":
                continue
            values[f.name] = missing_column(f.name)
            continue
        parse = _PARSERS[str(f.type)]
        try:
            values[f.name] = parse(row[f.name])
        except ValueError as exc:
            raise ValueError(f"column {f.name!r}: {exc}") from None
    return EpisodeConfig(**values)  # type: ignore[arg-type]

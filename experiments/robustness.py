"""The robustness study's configuration: the paper's grid under varied settings.

A *variant* is one setting of the factors capture rule x evader x capture distance (plus,
by default, the authors' scenario as a whole). Around the centre -- the first level of each
factor, by default the paper's setting (every pursuer within 0.3 m, the switching evader) --
one factor is varied at a time; ``factorial=True`` runs every combination instead. Every
variant is an ordinary sweep (:class:`experiments.SweepConfig`) run by
:func:`experiments.run_sweep` into its own results directory ``DIR/<variant>/``, so each
keeps the guarantees of ``paper``: kill-safe rows, ``resume``, the same rows on any backend.
Trial ``k`` of a (team size, ratio) has the same seed in every method and every variant
(common random numbers). Afterwards :mod:`experiments.claims` tests the paper's claims on
every variant (``DIR/claims.md``, ``claims.csv``, ``claim_verdicts.csv``), every variant
gets its ``summary.md``, and :mod:`experiments.game_stats` re-runs the centre's GUT episodes
to count mixed equilibria (``DIR/games.md``, ``games.csv``; per episode in
``game-episodes.csv``, also resumable). Running it: :mod:`experiments.robustness_run`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field, fields, replace

from experiments.scenarios import SCENARIOS
from experiments.sweep import SweepConfig, scheme_overrides
from gutopt._validation import (
    check_choice,
    check_distinct,
    check_flag,
    check_integer,
    check_positive,
    check_probability,
)
from gutopt.episode import CAPTURE_RULES, EVADERS, EpisodeConfig

__all__ = [
    "DEFAULT_TRIALS",
    "QUICK_ROBUSTNESS",
    "ROBUSTNESS",
    "ROBUSTNESS_METHODS",
    "RobustnessConfig",
    "Variant",
]

#: Methods of the study: the paper's, the cooperative baseline, the GUT's two ablations.
ROBUSTNESS_METHODS: tuple[str, ...] = (
    "cb",
    "pp",
    "gut",
    "voronoi",
    "gut-greedy",
    "gut-maximin-pure",
)
#: Trials per cell of the default run, chosen so that the default study fits about 30 minutes
#: on 2 cores (measured times: docs/experiments.md).
DEFAULT_TRIALS = 3

_DEFAULTS = {f.name: f.default for f in fields(EpisodeConfig)}
_PAPER_SETTING = {"capture_rule": "all", "evader": "switching", "capture_distance": 0.3}
_SHORT = {"capture_rule": "rule", "evader": "evader", "capture_distance": "distance"}
#: Short evader names in variant names (table columns).
_EVADER_ALIAS = {
    "authors-waypoint": "authors-wp",
    **{
        f"{a}+change_{p}": f"{a}-{p[:3]}"
        for a in ("infiltrate", "escape")
        for p in ("direction", "speed")
    },
}


@dataclass(frozen=True)
class Variant:
    """One setting of the study.

    Attributes
    ----------
    name : str
        Its directory name and table column, e.g. ``"paper"``, ``"rule-mean"``.
    label : str
        Human-readable description.
    overrides : tuple of (str, object)
        ``EpisodeConfig`` fields that differ from their defaults.
    """

    name: str
    label: str
    overrides: tuple[tuple[str, object], ...]


def _describe(values: dict[str, object]) -> str:
    rule = {"all": "every pursuer", "mean": "mean distance", "sum": "sum of distances"}
    distance = float(str(values["capture_distance"]))
    speed = float(str(values.get("evader_speed", _DEFAULTS["evader_speed"])))
    return (
        f"{rule[str(values['capture_rule'])]} <= {distance:g} m, "
        f"evader {values['evader']} at {speed:g} m/s"
    )


def _variant(name: str, values: dict[str, object], note: str = "") -> Variant:
    overrides = tuple((k, v) for k, v in values.items() if v != _DEFAULTS[k])
    label = (note + ": " if note else "") + _describe(values)
    return Variant(name=name, label=label, overrides=overrides)


@dataclass(frozen=True)
class RobustnessConfig:
    """The study: grid, methods, trials, factors and the claims' test settings.

    Parameters
    ----------
    team_sizes, speed_ratios, methods :
        The grid of every variant (see :class:`~experiments.SweepConfig`).
    trials : int
        Trials per (team size, ratio, method) cell of every variant (>= 1).
    base_seed, max_steps, tracking :
        As for :class:`~experiments.SweepConfig`.
    mpc_real_time : bool
        The MPC's solve scheme in every episode
        (:attr:`gutopt.episode.EpisodeConfig.mpc_real_time`; True: one real-time SQP
        iteration per step, False: converged).
    capture_rules, evaders, capture_distances : tuple
        Factor levels; the first of each is the centre. Capture distances in m, in
        (0, the arena's diagonal].
    factorial : bool
        Every combination of the levels instead of one factor at a time.
    authors : bool
        Add the authors' scenario (``--scenario authors``) as one more variant.
    game_trials : int or None
        GUT episodes per (team size, ratio) of the centre re-run for the game statistics
        (``None``: ``trials``; 0: none).
    alpha : float
        Family-wise significance level of the claims, in (0, 1).
    margin : float
        Equivalence margin of "alike" claims, a fraction of the two methods' mean (> 0).

    Raises
    ------
    ValueError
        On any invalid value (every variant's every cell is validated).
    """

    team_sizes: tuple[int, ...] = (1, 3, 5)
    speed_ratios: tuple[float, ...] = (0.8, 1.05, 1.5)
    methods: tuple[str, ...] = ROBUSTNESS_METHODS
    trials: int = DEFAULT_TRIALS
    base_seed: int = 0
    max_steps: int = 5000
    tracking: str = "mpc"
    mpc_real_time: bool = True
    capture_rules: tuple[str, ...] = ("all", "mean")
    evaders: tuple[str, ...] = ("switching", "escape+change_direction", "authors-waypoint")
    capture_distances: tuple[float, ...] = (0.3, 0.2)
    factorial: bool = False
    authors: bool = True
    game_trials: int | None = None
    alpha: float = 0.05
    margin: float = 0.1
    _sweeps: tuple[tuple[Variant, SweepConfig], ...] = field(
        default=(), init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        rules = check_distinct(self.capture_rules, "capture_rules")
        evaders = check_distinct(self.evaders, "evaders")
        distances = check_distinct(self.capture_distances, "capture_distances")
        for r in rules:
            check_choice(r, "capture_rules", CAPTURE_RULES)
        for e in evaders:
            check_choice(e, "evaders", EVADERS)
        distances = tuple(check_positive(d, "capture_distances", "m") for d in distances)
        if self.game_trials is not None:
            check_integer(self.game_trials, "game_trials", minimum=0)
        check_probability(self.alpha, "alpha")
        check_positive(self.margin, "margin", "fraction of the mean")
        object.__setattr__(self, "capture_rules", rules)
        object.__setattr__(self, "evaders", evaders)
        object.__setattr__(self, "capture_distances", distances)
        sweeps = []
        for variant in self._variants():
            sweep = SweepConfig(
                team_sizes=self.team_sizes,
                speed_ratios=self.speed_ratios,
                methods=self.methods,
                trials=self.trials,
                base_seed=self.base_seed,
                max_steps=self.max_steps,
                tracking=self.tracking,
                overrides=variant.overrides + self._scheme(),
            )  # validates every cell (capture distance, speeds, poses)
            sweeps.append((variant, sweep))
        object.__setattr__(self, "_sweeps", tuple(sweeps))

    def _scheme(self) -> tuple[tuple[str, object], ...]:
        check_flag(self.mpc_real_time, "mpc_real_time")
        return scheme_overrides(self.mpc_real_time)

    def _levels(self) -> dict[str, tuple[object, ...]]:
        return {
            "capture_rule": self.capture_rules,
            "evader": self.evaders,
            "capture_distance": self.capture_distances,
        }

    def _name(self, values: dict[str, object]) -> str:
        centre = {k: v[0] for k, v in self._levels().items()}
        if values == centre:
            return "paper" if centre == _PAPER_SETTING else "centre"
        parts = []
        for key, value in values.items():
            if value != centre[key]:
                text = f"{value:g}" if isinstance(value, float) else str(value)
                text = _EVADER_ALIAS.get(text, text)
                parts.append(f"{_SHORT[key]}-{text}")
        return "-".join(parts)

    def _variants(self) -> list[Variant]:
        levels = self._levels()
        centre = {k: v[0] for k, v in levels.items()}
        combos: list[dict[str, object]] = [dict(centre)]
        if self.factorial:
            combos += [
                dict(zip(levels, values, strict=True))
                for values in itertools.product(*levels.values())
                if dict(zip(levels, values, strict=True)) != centre
            ]
        else:
            for key, values in levels.items():
                combos += [{**centre, key: value} for value in values[1:]]
        out = [_variant(self._name(v), v, "centre" if v == centre else "") for v in combos]
        if self.authors:
            values = {**centre, **dict(SCENARIOS["authors"])}
            out.append(_variant("authors", values, "the authors' scripts"))
        return out

    @property
    def variants(self) -> tuple[Variant, ...]:
        """Every variant, the centre first."""
        return tuple(v for v, _ in self._sweeps)

    @property
    def sweeps(self) -> tuple[tuple[Variant, SweepConfig], ...]:
        """Every variant with its sweep."""
        return self._sweeps

    @property
    def n_episodes(self) -> int:
        """Episodes of every variant together (without the game statistics' re-runs)."""
        return sum(s.n_episodes for _, s in self._sweeps)

    @property
    def centre(self) -> tuple[Variant, SweepConfig]:
        """The centre variant (the paper's setting by default) and its sweep."""
        return self._sweeps[0]

    def game_configs(self) -> list[EpisodeConfig]:
        """Return the centre's GUT episodes that the game statistics re-run."""
        if "gut" not in self.methods:
            return []
        limit = self.trials if self.game_trials is None else self.game_trials
        _, sweep = self.centre
        return [s.config for s in sweep.specs() if s.config.method == "gut" and s.trial < limit]

    def as_dict(self) -> dict[str, object]:
        """Plain-JSON description (``robustness.json``)."""
        return {
            "team_sizes": list(self.team_sizes),
            "speed_ratios": list(self.speed_ratios),
            "methods": list(self.methods),
            "trials": self.trials,
            "base_seed": self.base_seed,
            "max_steps": self.max_steps,
            "tracking": self.tracking,
            "mpc_real_time": self.mpc_real_time,
            "capture_rules": list(self.capture_rules),
            "evaders": list(self.evaders),
            "capture_distances": list(self.capture_distances),
            "factorial": self.factorial,
            "authors": self.authors,
            "game_trials": self.game_trials,
            "alpha": self.alpha,
            "margin": self.margin,
            "variants": {
                v.name: {"label": v.label, "overrides": dict(v.overrides)} for v in self.variants
            },
        }

    def with_changes(self, **changes: object) -> RobustnessConfig:
        """Return a copy with some fields replaced (validated again)."""
        return replace(self, **changes)  # type: ignore[arg-type]


#: The ``robustness`` command's defaults (one factor at a time around the paper's setting).
ROBUSTNESS = RobustnessConfig()
#: ``robustness --quick``: two trials and a 49.5 s cap; every claim stays testable.
QUICK_ROBUSTNESS = RobustnessConfig(trials=2, max_steps=1500)

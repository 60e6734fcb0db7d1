"""Per-cell statistics of a sweep and the GUT-vs-baseline tests (scipy.stats).

Definitions
-----------
* A *cell* is one (team size, speed ratio, method); its samples are its episodes.
* ``mean_path_length`` [m] (the pursuers' average path length: the paper's "energy per
  round") and ``mean_actuation_energy`` [m^2/s] are taken over **every** episode of the
  cell; an uncaptured episode contributes what it travelled until the step limit.
* ``capture_time`` [s] is taken over the **captured** episodes only; the capture rate
  (captured / episodes, Wilson 95 % interval) is reported beside it, and a cell with few
  captures has a wide or undefined interval. Because a method that fails on the hard
  episodes then looks fast, ``time_censored`` [s] also averages every episode, counting an
  uncaptured one at its length ``steps * 0.033 s`` (the step limit): a lower bound on its
  mean time to capture, comparable across methods that capture at different rates.
* Mean, sample standard deviation (ddof = 1) and the two-sided confidence interval
  ``mean +- t_{(1+c)/2, n-1} * std / sqrt(n)`` (Student t).
* Tests of the reference method (GUT) against each other method of the same team size and
  ratio: Welch's unequal-variance t-test and the Mann-Whitney U test (two-sided) for the
  continuous metrics; Fisher's exact test for the capture rate.

Degenerate cases (documented values, never an exception or a warning)
---------------------------------------------------------------------
* No sample: mean, std and interval are ``None``. One sample: the mean is that value,
  std and interval are ``None``. Zero spread (n >= 2): std 0 and the interval is the point.
* Welch: ``None`` if either group has fewer than 2 samples; if both groups have zero
  spread, p = 1.0 when the means are equal and 0.0 when they differ (the limit of
  ``|t| -> inf``). Mann-Whitney: ``None`` if either group is empty. Fisher: ``None`` if
  either cell has no episode. A result scipy reports as NaN becomes ``None``.
* ``None`` is written as an empty field in CSV files and as ``n/a`` in tables.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from experiments.cells import cell_of
from gutopt._validation import check_integer, check_probability
from gutopt.constants import DT

__all__ = [
    "CENSORED_TIME",
    "METRICS",
    "CellSummary",
    "Comparison",
    "Estimate",
    "Metric",
    "Summary",
    "cell_line",
    "compare_samples",
    "describe",
    "fmt",
    "proportion",
    "summarize",
]

#: The method the tests compare against every other method.
REFERENCE_METHOD = "gut"
_ORDER = ("cb", "pp", "gut", "voronoi", "gut-greedy", "gut-maximin-pure")


@dataclass(frozen=True)
class Metric:
    """A per-episode metric summarised per cell.

    Attributes
    ----------
    column : str
        Column of the results file.
    label : str
        Human-readable name.
    unit : str
        Unit of the values.
    captured_only : bool
        Summarise over the captured episodes only.
    """

    column: str
    label: str
    unit: str
    captured_only: bool


#: Name of the derived metric "time to capture, or the episode's length if not captured".
CENSORED_TIME = "time_censored"

#: The continuous metrics, in table order.
METRICS: tuple[Metric, ...] = (
    Metric(
        column="mean_path_length",
        label="pursuer path length (energy per round)",
        unit="m",
        captured_only=False,
    ),
    Metric(column="capture_time", label="time to capture", unit="s", captured_only=True),
    Metric(
        column=CENSORED_TIME,
        label="time to capture, step limit if not captured",
        unit="s",
        captured_only=False,
    ),
    Metric(
        column="mean_actuation_energy",
        label="pursuer actuation energy",
        unit="m^2/s",
        captured_only=False,
    ),
)


@dataclass(frozen=True)
class Estimate:
    """Mean, spread and confidence interval of one metric in one cell.

    Attributes
    ----------
    n : int
        Samples.
    mean, std : float or None
        Sample mean and sample standard deviation (ddof = 1), in the metric's unit.
    ci_low, ci_high : float or None
        Confidence interval of the mean (default 95 %), in the metric's unit.
    """

    n: int
    mean: float | None
    std: float | None
    ci_low: float | None
    ci_high: float | None

    @classmethod
    def empty(cls, n: int = 0) -> Estimate:
        """No estimate: no sample (or, for a rate, no trial)."""
        return cls(n=n, mean=None, std=None, ci_low=None, ci_high=None)

    @classmethod
    def point(cls, n: int, value: float) -> Estimate:
        """``n`` equal samples: the value, no spread (no std and no interval for one sample)."""
        if n == 1:
            return cls(n=1, mean=value, std=None, ci_low=None, ci_high=None)
        return cls(n=n, mean=value, std=0.0, ci_low=value, ci_high=value)

    @property
    def half_width(self) -> float | None:
        """Half the interval's width, or ``None``."""
        if self.ci_low is None or self.ci_high is None:
            return None
        return (self.ci_high - self.ci_low) / 2.0


def _confidence(confidence: float) -> float:
    return check_probability(confidence, "confidence")


def describe(values: Iterable[float], confidence: float = 0.95) -> Estimate:
    """Mean, sample std and Student-t interval of ``values`` (degenerate cases: module notes).

    Raises
    ------
    ValueError
        If a value is NaN or infinite, or ``confidence`` is not in (0, 1).
    """
    _confidence(confidence)
    x = np.asarray(list(values), dtype=float)
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite numbers, got NaN or inf")
    n = int(x.size)
    if n == 0:
        return Estimate.empty()
    if np.ptp(x) == 0:  # constant: exactly that value (the float mean may round)
        return Estimate.point(n, float(x[0]))
    mean, std = float(x.mean()), float(x.std(ddof=1))
    half = float(stats.t.ppf(0.5 + confidence / 2.0, n - 1)) * std / math.sqrt(n)
    return Estimate(n=n, mean=mean, std=std, ci_low=mean - half, ci_high=mean + half)


def proportion(successes: int, n: int, confidence: float = 0.95) -> Estimate:
    """Estimate a rate ``successes / n`` with its Wilson score interval (std is ``None``).

    Raises
    ------
    ValueError
        If not ``0 <= successes <= n``.
    """
    _confidence(confidence)
    n = check_integer(n, "n", minimum=0)
    check_integer(successes, "successes", minimum=0, maximum=n)
    if n == 0:
        return Estimate.empty()
    ci = stats.binomtest(successes, n).proportion_ci(confidence_level=confidence, method="wilson")
    return Estimate(n=n, mean=successes / n, std=None, ci_low=float(ci.low), ci_high=float(ci.high))


def _p(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def compare_samples(a: Sequence[float], b: Sequence[float]) -> tuple[float | None, float | None]:
    """Two-sided (Welch t-test p, Mann-Whitney U p) of samples ``a`` and ``b``.

    Degenerate cases follow the module notes; scipy's precision warnings for
    nearly-constant samples are silenced (the p-value is still reported).
    """
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    welch: float | None = None
    mwu: float | None = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if x.size >= 2 and y.size >= 2:
            if np.ptp(x) == 0 and np.ptp(y) == 0:
                welch = 1.0 if x[0] == y[0] else 0.0
            else:
                welch = _p(stats.ttest_ind(x, y, equal_var=False).pvalue)
        if x.size >= 1 and y.size >= 1:
            mwu = _p(stats.mannwhitneyu(x, y, alternative="two-sided").pvalue)
    return welch, mwu


def _fisher(k1: int, n1: int, k2: int, n2: int) -> float | None:
    if n1 == 0 or n2 == 0:
        return None
    return _p(stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue)


@dataclass(frozen=True)
class CellSummary:
    """Statistics of one (team size, ratio, method) cell.

    Attributes
    ----------
    n_pursuers : int
        Team size.
    speed_ratio : float
        Vp : Ve.
    method : str
        Pursuit method.
    episodes, captured : int
        Episodes in the cell, and how many ended in capture.
    capture_rate : Estimate
        Captured fraction with its Wilson interval.
    estimates : tuple of (str, Estimate)
        Per metric column of :data:`METRICS`.
    """

    n_pursuers: int
    speed_ratio: float
    method: str
    episodes: int
    captured: int
    capture_rate: Estimate
    estimates: tuple[tuple[str, Estimate], ...]

    def estimate(self, column: str) -> Estimate:
        """Return the :class:`Estimate` of one metric column (KeyError if unknown)."""
        for name, value in self.estimates:
            if name == column:
                return value
        raise KeyError(f"no metric {column!r}; have {[n for n, _ in self.estimates]}")


@dataclass(frozen=True)
class Comparison:
    """The reference method against one baseline, for one metric in one (team size, ratio).

    Attributes
    ----------
    n_pursuers : int
        Team size.
    speed_ratio : float
        Vp : Ve.
    method, baseline : str
        The reference method (GUT) and the method it is compared with.
    metric : str
        A column of :data:`METRICS` or ``"capture_rate"``.
    difference : float or None
        Mean of ``method`` minus mean of ``baseline`` (metric unit; negative = less).
    welch_p, mannwhitney_p : float or None
        Two-sided p-values (continuous metrics; ``None`` for the capture rate).
    fisher_p : float or None
        Fisher's exact two-sided p-value (capture rate only).
    """

    n_pursuers: int
    speed_ratio: float
    method: str
    baseline: str
    metric: str
    difference: float | None
    welch_p: float | None
    mannwhitney_p: float | None
    fisher_p: float | None


@dataclass(frozen=True)
class Summary:
    """Every cell and every comparison of a results set.

    Attributes
    ----------
    cells : tuple of CellSummary
        Ordered by team size, ratio, method (CB, PP, GUT).
    comparisons : tuple of Comparison
        Reference method vs each baseline, per team size, ratio and metric.
    episodes : int
        Rows summarised.
    versions : tuple of str
        ``gutopt`` versions found in the rows.
    confidence : float
        Confidence level of the intervals.
    """

    cells: tuple[CellSummary, ...]
    comparisons: tuple[Comparison, ...]
    episodes: int
    versions: tuple[str, ...]
    confidence: float

    def cell(self, n_pursuers: int, speed_ratio: float, method: str) -> CellSummary | None:
        """Return the cell with these coordinates, or ``None``."""
        for c in self.cells:
            if (c.n_pursuers, c.speed_ratio, c.method) == (n_pursuers, speed_ratio, method):
                return c
        return None

    @property
    def team_sizes(self) -> tuple[int, ...]:
        """Team sizes present, ascending."""
        return tuple(sorted({c.n_pursuers for c in self.cells}))

    @property
    def speed_ratios(self) -> tuple[float, ...]:
        """Speed ratios present, ascending."""
        return tuple(sorted({c.speed_ratio for c in self.cells}))

    @property
    def methods(self) -> tuple[str, ...]:
        """Methods present, in display order (CB, PP, GUT, then others)."""
        return _ordered({c.method for c in self.cells})


def _ordered(methods: Iterable[str]) -> tuple[str, ...]:
    found = set(methods)
    return tuple(m for m in _ORDER if m in found) + tuple(sorted(found - set(_ORDER)))


def _is_true(value: object) -> bool:
    return str(value) == "True"


def _values(rows: Sequence[Mapping[str, object]], metric: Metric) -> list[float]:
    chosen = [r for r in rows if _is_true(r["captured"])] if metric.captured_only else rows
    if metric.column == CENSORED_TIME:
        return [
            float(str(r["capture_time"])) if _is_true(r["captured"]) else int(str(r["steps"])) * DT
            for r in chosen
        ]
    return [float(str(r[metric.column])) for r in chosen]


def _cell(
    key: tuple[int, float, str], rows: Sequence[Mapping[str, object]], confidence: float
) -> CellSummary:
    captured = sum(_is_true(r["captured"]) for r in rows)
    return CellSummary(
        n_pursuers=key[0],
        speed_ratio=key[1],
        method=key[2],
        episodes=len(rows),
        captured=captured,
        capture_rate=proportion(captured, len(rows), confidence),
        estimates=tuple((m.column, describe(_values(rows, m), confidence)) for m in METRICS),
    )


def _difference(a: Estimate, b: Estimate) -> float | None:
    return None if a.mean is None or b.mean is None else a.mean - b.mean


def summarize(
    rows: Iterable[Mapping[str, object]],
    *,
    reference: str = REFERENCE_METHOD,
    confidence: float = 0.95,
) -> Summary:
    """Summarise result rows (CSV strings or worker rows) per cell, and test the reference.

    Parameters
    ----------
    rows : iterable of mapping
        Rows with at least ``n_pursuers``, ``speed_ratio``, ``method``, ``captured`` and
        the :data:`METRICS` columns.
    reference : str
        Method compared with every other method of the same team size and ratio.
    confidence : float
        Confidence level of the intervals, in (0, 1).

    Returns
    -------
    Summary
    """
    _confidence(confidence)
    groups: dict[tuple[int, float, str], list[Mapping[str, object]]] = {}
    versions: set[str] = set()
    total = 0
    for row in rows:
        groups.setdefault(cell_of(row), []).append(row)
        versions.add(str(row.get("gutopt_version", "")))
        total += 1
    order = {m: i for i, m in enumerate(_ordered(k[2] for k in groups))}
    keys = sorted(groups, key=lambda k: (k[0], k[1], order[k[2]]))
    cells = tuple(_cell(k, groups[k], confidence) for k in keys)
    comparisons: list[Comparison] = []
    for n, r, m in keys:
        if m != reference:
            continue
        for baseline in order:
            if baseline == reference or (n, r, baseline) not in groups:
                continue
            ours, theirs = groups[(n, r, m)], groups[(n, r, baseline)]
            for metric in METRICS:
                a, b = _values(ours, metric), _values(theirs, metric)
                welch, mwu = compare_samples(a, b)
                diff = _difference(describe(a), describe(b))
                comparisons.append(
                    Comparison(
                        n_pursuers=n,
                        speed_ratio=r,
                        method=m,
                        baseline=baseline,
                        metric=metric.column,
                        difference=diff,
                        welch_p=welch,
                        mannwhitney_p=mwu,
                        fisher_p=None,
                    )
                )
            ka = sum(_is_true(x["captured"]) for x in ours)
            kb = sum(_is_true(x["captured"]) for x in theirs)
            rate_diff = ka / len(ours) - kb / len(theirs)
            fisher = _fisher(ka, len(ours), kb, len(theirs))
            comparisons.append(
                Comparison(
                    n_pursuers=n,
                    speed_ratio=r,
                    method=m,
                    baseline=baseline,
                    metric="capture_rate",
                    difference=rate_diff,
                    welch_p=None,
                    mannwhitney_p=None,
                    fisher_p=fisher,
                )
            )
    return Summary(
        cells=cells,
        comparisons=tuple(comparisons),
        episodes=total,
        versions=tuple(sorted(versions)),
        confidence=confidence,
    )


def fmt(value: float | None, digits: int = 3) -> str:
    """Format a number for tables: ``digits`` significant decimals, ``n/a`` for ``None``."""
    if value is None:
        return "n/a"
    return f"{value:.{digits}f}"


def cell_line(rows: Sequence[Mapping[str, object]], confidence: float = 0.95) -> str:
    """One line about one cell's rows (for ``-v``): captures, path length, time to capture."""
    summary = summarize(rows, confidence=confidence)
    if len(summary.cells) != 1:
        raise ValueError(f"cell_line needs the rows of one cell, got {len(summary.cells)} cells")
    c = summary.cells[0]
    path, time = c.estimate("mean_path_length"), c.estimate("capture_time")
    return (
        f"{c.n_pursuers}v1 ratio {c.speed_ratio:g} {c.method.upper()}: "
        f"{c.captured}/{c.episodes} captured, path {fmt(path.mean)} +- {fmt(path.half_width)} m, "
        f"time {fmt(time.mean, 1)} +- {fmt(time.half_width, 1)} s"
    )

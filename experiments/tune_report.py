"""The held-out comparison of ``tune``: the tuned coefficients against the defaults.

Both arms run the same held-out seeds (common random numbers), so each metric is compared
on the per-trial differences ``d_k = tuned_k - default_k`` (the paired t-test and its
Student-t 95 % interval, :func:`experiments.claims.paired_difference`), per cell and over
every pair, with Holm's correction across the cells of each metric. The per-cell table and
the unpaired tests (Welch, Mann-Whitney, Fisher's exact test of the capture rate) are the
``paper`` command's own (:func:`experiments.stats.summarize`, the tuned arm as reference).
Metrics: ``time_censored`` (s; time to capture, an uncaptured episode at the step cap),
``mean_path_length`` (m) and the tuning objective ``time_censored + path_weight x path`` (s).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from experiments.claims import Difference, holm, paired_difference
from experiments.report import summary_markdown
from experiments.stats import Summary, fmt, summarize
from experiments.tune import DEFAULT_ARM, TUNED_ARM, TuneConfig
from gutopt.constants import DT

__all__ = [
    "COMPARISON_CSV",
    "COMPARISON_MD",
    "HELDOUT_CSV",
    "PairedComparison",
    "comparison_csv",
    "comparison_markdown",
    "paired_comparisons",
    "rows_csv",
]

HELDOUT_CSV, COMPARISON_CSV, COMPARISON_MD = "heldout.csv", "comparison.csv", "comparison.md"
#: The compared metrics and their units.
PAIRED_METRICS: tuple[tuple[str, str], ...] = (
    ("time_censored", "s"),
    ("mean_path_length", "m"),
    ("objective", "s"),
)


@dataclass(frozen=True)
class PairedComparison:
    """Tuned minus defaults on paired held-out episodes, in one cell or over all of them.

    Attributes
    ----------
    n_pursuers : int or None
        Team size (None: every cell pooled).
    speed_ratio : float or None
        Vp : Ve (None: pooled).
    metric : str
        One of :data:`PAIRED_METRICS`.
    default_mean, tuned_mean : float
        Each arm's mean over the pairs (metric unit).
    difference : Difference
        Mean of the paired differences, its 95 % interval and the paired t-test's p.
    holm_p : float or None
        Holm-adjusted p across the cells of the metric (None for the pooled line).
    """

    n_pursuers: int | None
    speed_ratio: float | None
    metric: str
    default_mean: float
    tuned_mean: float
    difference: Difference
    holm_p: float | None


def _value(row: Mapping[str, Any], metric: str, path_weight: float) -> float:
    time = float(row["capture_time"]) if _true(row["captured"]) else int(row["steps"]) * DT
    path = float(row["mean_path_length"])
    return {"time_censored": time, "mean_path_length": path}.get(metric, time + path_weight * path)


def _true(value: object) -> bool:
    return value is True or str(value) == "True"


def paired_comparisons(
    rows: Sequence[Mapping[str, Any]], path_weight: float
) -> list[PairedComparison]:
    """Every cell's and the pooled paired comparisons (module notes)."""
    arms: dict[str, dict[tuple[int, float, int], Mapping[str, Any]]] = {
        DEFAULT_ARM: {},
        TUNED_ARM: {},
    }
    for row in rows:
        key = (int(row["n_pursuers"]), float(row["speed_ratio"]), int(row["trial"]))
        arms[str(row["method"])][key] = row
    keys = sorted(set(arms[DEFAULT_ARM]) & set(arms[TUNED_ARM]))
    cells = sorted({k[:2] for k in keys})
    out: list[PairedComparison] = []
    for metric, _ in PAIRED_METRICS:
        lines = []
        for cell in [*cells, None]:
            chosen = [k for k in keys if cell is None or k[:2] == cell]
            a = [_value(arms[DEFAULT_ARM][k], metric, path_weight) for k in chosen]
            b = [_value(arms[TUNED_ARM][k], metric, path_weight) for k in chosen]
            lines.append(
                PairedComparison(
                    n_pursuers=None if cell is None else cell[0],
                    speed_ratio=None if cell is None else cell[1],
                    metric=metric,
                    default_mean=math.fsum(a) / len(a),
                    tuned_mean=math.fsum(b) / len(b),
                    difference=paired_difference([y - x for x, y in zip(a, b, strict=True)]),
                    holm_p=None,
                )
            )
        adjusted = holm([c.difference.p for c in lines[:-1]])
        out += [replace(c, holm_p=p) for c, p in zip(lines[:-1], adjusted, strict=True)]
        out.append(lines[-1])
    return out


def rows_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """Return the held-out episode rows as CSV (one per episode, both arms)."""
    buffer = io.StringIO()
    names = list(dict.fromkeys(k for row in rows for k in row))
    writer = csv.DictWriter(buffer, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow(row)
    return buffer.getvalue()


def _num(value: float | None) -> str:
    return "" if value is None else repr(float(value))


def comparison_csv(paired: Sequence[PairedComparison]) -> str:
    """Return the paired comparisons as CSV (``all`` for the pooled lines)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
            "n_pursuers",
            "speed_ratio",
            "metric",
            "pairs",
            "default_mean",
            "tuned_mean",
            "difference",
            "ci_low",
            "ci_high",
            "p_paired_t",
            "p_holm",
        ]
    )
    for c in paired:
        d = c.difference
        writer.writerow(
            [
                "all" if c.n_pursuers is None else c.n_pursuers,
                "all" if c.speed_ratio is None else c.speed_ratio,
                c.metric,
                d.n,
                repr(c.default_mean),
                repr(c.tuned_mean),
                _num(d.effect),
                _num(d.ci_low),
                _num(d.ci_high),
                _num(d.p),
                _num(c.holm_p),
            ]
        )
    return buffer.getvalue()


def _p(value: float | None) -> str:
    if value is None:
        return "n/a"
    return f"{value:.2g}" if value < 0.01 else f"{value:.3f}"


def comparison_markdown(
    rows: Sequence[Mapping[str, Any]],
    paired: Sequence[PairedComparison],
    config: TuneConfig,
    best: Mapping[str, Any],
) -> str:
    """Return the held-out comparison as Markdown: parameters, paired tests, cells."""
    summary: Summary = summarize(rows, reference=TUNED_ARM)
    lines = [
        "# Tuned GUT coefficients against the defaults, on held-out seeds",
        "",
        f"{config.test_trials} held-out trials per cell for each arm (the same seeds), "
        f"{config.max_steps}-step cap; the objective is time (uncaptured at the cap) + "
        f"{config.path_weight:g} s/m x path. Best trial {best['trial']} of "
        f"{best['finished']}: training J = {best['value']:.3f} s against the defaults' "
        f"{fmt(best['default_value'])} s.",
        "",
        "Parameters: "
        + ", ".join(
            f"`{k}` = {v:.4g}" if isinstance(v, float) else f"`{k}` = {v}"
            for k, v in sorted(best["params"].items())
        ),
        "",
        "## Paired differences (tuned minus defaults; negative = tuned better)",
        "",
        "| pursuers | Vp:Ve | metric | defaults | tuned | difference [95 % CI] | p (paired t) "
        "| p (Holm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    units = dict(PAIRED_METRICS)
    for c in paired:
        d = c.difference
        interval = "" if d.ci_low is None else f" [{d.ci_low:.3f}, {d.ci_high:.3f}]"
        lines.append(
            f"| {'all' if c.n_pursuers is None else c.n_pursuers} | "
            f"{'all' if c.speed_ratio is None else f'{c.speed_ratio:g}'} | {c.metric} "
            f"({units[c.metric]}) | {c.default_mean:.3f} | {c.tuned_mean:.3f} | "
            f"{fmt(d.effect)}{interval} | {_p(d.p)} | {_p(c.holm_p)} |"
        )
    lines += [
        "",
        "## Unpaired tests (tuned against defaults, the `paper` command's tests)",
        "",
        "| pursuers | Vp:Ve | metric | difference | Welch p | Mann-Whitney p | Fisher p |",
        "|---|---|---|---|---|---|---|",
    ]
    for c in summary.comparisons:
        lines.append(
            f"| {c.n_pursuers} | {c.speed_ratio:g} | {c.metric} | {fmt(c.difference)} | "
            f"{_p(c.welch_p)} | {_p(c.mannwhitney_p)} | {_p(c.fisher_p)} |"
        )
    cells = summary_markdown(replace(summary, comparisons=()), title="Held-out cells")
    lines += ["", *("#" + line if line.startswith("#") else line for line in cells.splitlines())]
    return "\n".join(lines) + "\n"

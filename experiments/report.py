"""``summary.csv`` and ``summary.md`` of a results directory.

``summary.csv`` is long-format: one line per (team size, ratio, method, metric), with the
GUT-vs-baseline p-values on the GUT lines. Empty fields are undefined values (see
:mod:`experiments.stats`). ``summary.md`` holds the same numbers as one table per team
size and a table of tests.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import fields
from pathlib import Path

from experiments.stats import (
    CENSORED_TIME,
    METRICS,
    CellSummary,
    Comparison,
    Estimate,
    Summary,
    fmt,
    summarize,
)
from experiments.store import load_results, write_atomic
from experiments.sweep import GRID_FIELDS
from gutopt.episode import EpisodeConfig

__all__ = [
    "SUMMARY_CSV",
    "SUMMARY_MD",
    "settings_of",
    "summary_csv",
    "summary_markdown",
    "write_report",
]

SUMMARY_CSV = "summary.csv"
SUMMARY_MD = "summary.md"

_UNITS = {m.column: m.unit for m in METRICS} | {"capture_rate": "1"}


def _cell_value(value: float | None) -> str:
    return "" if value is None else repr(float(value))


def _p_columns(baselines: tuple[str, ...]) -> list[str]:
    return [f"p_{test}_vs_{b}" for b in baselines for test in ("welch", "mannwhitney", "fisher")]


def summary_csv(summary: Summary) -> str:
    """Return the long-format summary table as CSV text."""
    baselines = tuple(m for m in summary.methods if m != "gut")
    header = [
        "n_pursuers",
        "speed_ratio",
        "method",
        "metric",
        "unit",
        "n",
        "mean",
        "std",
        "ci_low",
        "ci_high",
        "confidence",
        *_p_columns(baselines),
    ]
    tests: dict[tuple[int, float, str, str], Comparison] = {
        (c.n_pursuers, c.speed_ratio, c.metric, c.baseline): c for c in summary.comparisons
    }
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for cell in summary.cells:
        metrics: list[tuple[str, Estimate]] = [*cell.estimates, ("capture_rate", cell.capture_rate)]
        for name, e in metrics:
            line = [cell.n_pursuers, cell.speed_ratio, cell.method, name, _UNITS[name], e.n]
            line += [_cell_value(v) for v in (e.mean, e.std, e.ci_low, e.ci_high)]
            line.append(summary.confidence)
            for b in baselines:
                test = tests.get((cell.n_pursuers, cell.speed_ratio, name, b))
                if test is None or cell.method != test.method:
                    line += ["", "", ""]
                else:
                    line += [
                        _cell_value(v) for v in (test.welch_p, test.mannwhitney_p, test.fisher_p)
                    ]
            writer.writerow(line)
    return buffer.getvalue()


def _mean_ci(e: Estimate, digits: int) -> str:
    if e.mean is None:
        return "n/a"
    if e.half_width is None:
        return f"{fmt(e.mean, digits)} (n={e.n})"
    return f"{fmt(e.mean, digits)} +- {fmt(e.half_width, digits)}"


def _rate(cell: CellSummary) -> str:
    r = cell.capture_rate
    return f"{cell.captured}/{cell.episodes} [{fmt(r.ci_low, 2)}, {fmt(r.ci_high, 2)}]"


def _p(value: float | None) -> str:
    if value is None:
        return "n/a"
    return f"{value:.2g}" if value < 0.001 else f"{value:.3f}"


def settings_of(rows: Sequence[Mapping[str, str]]) -> dict[str, tuple[str, ...]]:
    """Collect the distinct values of every shared setting (field outside the grid) in ``rows``."""
    names = [
        f.name for f in fields(EpisodeConfig) if f.name not in (*GRID_FIELDS, "record_trajectory")
    ]
    return {n: tuple(sorted({str(r[n]) for r in rows if n in r})) for n in names}


def summary_markdown(
    summary: Summary,
    settings: Mapping[str, tuple[str, ...]] | None = None,
    title: str = "Results",
) -> str:
    """Return the summary as Markdown: settings, one table per team size, then the tests."""
    pct = f"{100 * summary.confidence:g} %"
    lines = [
        f"# {title}",
        "",
        f"{summary.episodes} episodes, gutopt {', '.join(summary.versions) or 'n/a'}. "
        f"Values are mean +- half-width of the {pct} Student-t confidence interval "
        f"(capture: captured/episodes [Wilson {pct} interval]). Path length (the paper's "
        "energy per round) and actuation energy average the pursuers over every episode; "
        "time to capture averages the captured episodes only; the next column averages "
        "every episode, an uncaptured one counted at the step limit (a lower bound).",
        "",
    ]
    if settings:
        text = ", ".join(f"{k} = {' / '.join(v)}" for k, v in settings.items() if v)
        lines += [f"Settings: {text}.", ""]
        mixed = [k for k, v in settings.items() if len(v) > 1]
        if mixed:
            lines += [
                f"**Warning: mixed settings ({', '.join(mixed)}) are pooled in the cells.**",
                "",
            ]
    for n in summary.team_sizes:
        lines += [
            f"## {n} pursuer{'s' if n > 1 else ''} vs 1 evader",
            "",
            "| Vp:Ve | method | capture | path length (m) | time to capture (s) | "
            "time, uncaptured at limit (s) | actuation energy (m^2/s) |",
            "|---|---|---|---|---|---|---|",
        ]
        for cell in (c for c in summary.cells if c.n_pursuers == n):
            lines.append(
                f"| {cell.speed_ratio:g} | {cell.method.upper()} | {_rate(cell)} | "
                f"{_mean_ci(cell.estimate('mean_path_length'), 3)} | "
                f"{_mean_ci(cell.estimate('capture_time'), 1)} | "
                f"{_mean_ci(cell.estimate(CENSORED_TIME), 1)} | "
                f"{_mean_ci(cell.estimate('mean_actuation_energy'), 4)} |"
            )
        lines.append("")
    if summary.comparisons:
        lines += [
            "## GUT vs baselines (two-sided p-values)",
            "",
            "Welch t-test / Mann-Whitney U; capture rate: Fisher exact. Difference = GUT minus "
            "baseline (negative = GUT lower).",
            "",
            "| pursuers | Vp:Ve | vs | path diff (m) | path p | time diff (s) | time p | "
            "time at limit diff (s) | time at limit p | capture p |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        tests = {
            (c.n_pursuers, c.speed_ratio, c.baseline, c.metric): c for c in summary.comparisons
        }
        pairs = sorted({(c.n_pursuers, c.speed_ratio, c.baseline) for c in summary.comparisons})
        for n, r, b in sorted(pairs, key=lambda k: (k[0], k[1], summary.methods.index(k[2]))):
            path = tests[(n, r, b, "mean_path_length")]
            time = tests[(n, r, b, "capture_time")]
            limit = tests[(n, r, b, CENSORED_TIME)]
            rate = tests[(n, r, b, "capture_rate")]
            lines.append(
                f"| {n} | {r:g} | {b.upper()} | {fmt(path.difference, 3)} | "
                f"{_p(path.welch_p)} / {_p(path.mannwhitney_p)} | {fmt(time.difference, 1)} | "
                f"{_p(time.welch_p)} / {_p(time.mannwhitney_p)} | {fmt(limit.difference, 1)} | "
                f"{_p(limit.welch_p)} / {_p(limit.mannwhitney_p)} | {_p(rate.fisher_p)} |"
            )
        lines.append("")
    return "\n".join(lines)


def write_report(directory: str | os.PathLike[str], confidence: float = 0.95) -> Summary:
    """Summarise ``DIR/results.csv`` into ``DIR/summary.csv`` and ``DIR/summary.md``.

    Returns
    -------
    Summary
        The statistics written.
    """
    out = Path(directory)
    rows = load_results(out)
    summary = summarize(rows, confidence=confidence)
    write_atomic(out / SUMMARY_CSV, summary_csv(summary))
    write_atomic(out / SUMMARY_MD, summary_markdown(summary, settings_of(rows)))
    return summary

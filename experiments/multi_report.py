"""Summary, table and figures of a ``multi`` results directory.

Per cell (P, E, speed ratio, method), over its episodes (:mod:`experiments.stats`):

* ``all_captured``: the fraction of episodes in which every evader was captured (Wilson
  interval);
* ``time_all`` [s]: time until the last evader was captured, over those episodes only;
* ``time_censored`` [s]: the same over every episode, an episode with an evader left
  counted at its length (the step limit): a lower bound comparable across methods;
* ``evaders_captured``: the fraction of evaders captured;
* ``evader_time`` [s]: mean capture time of the captured evaders (per-evader times);
* ``path`` [m]: the pursuers' mean path length (energy per round);
* safety: collisions, boundary violations and barrier fallbacks summed over the cell.

GUT against each baseline of the same team and ratio: the Mann-Whitney p-value of
``time_censored`` (:func:`experiments.stats.compare_samples`). Pooled over the grid
(:func:`paired_comparisons`): each of ``gut`` and ``gut-split-pp`` against every other
method on the episodes they share (same team, ratio and trial, hence the same seed: common
random numbers), the mean paired difference of ``time_censored``, the pairs it wins, and the
Wilcoxon signed-rank test (two-sided; zero differences dropped).
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from experiments.figures import draw_arena, new_figure, save_figure
from experiments.stats import Estimate, compare_samples, describe, fmt, proportion
from experiments.store import RESULTS_FILE, ResultStore, write_atomic
from gutopt import constants
from gutopt.multi import MULTI_METHODS, MultiResult

__all__ = [
    "MULTI_SUMMARY_CSV",
    "MULTI_SUMMARY_MD",
    "MultiCell",
    "multi_cells",
    "multi_markdown",
    "paired_comparisons",
    "paired_markdown",
    "trajectory_figure",
    "write_multi_report",
]

MULTI_SUMMARY_CSV = "summary.csv"
MULTI_SUMMARY_MD = "summary.md"

Cell = tuple[int, int, float, str]

#: Method colours of the multi figures.
COLORS = {
    "gut": "#55a868",
    "greedy-cb": "#4c72b0",
    "greedy-pp": "#dd8452",
    "hungarian-pp": "#c44e52",
    "voronoi": "#8172b3",
    "gut-split-pp": "#937860",
}


@dataclass(frozen=True)
class MultiCell:
    """The statistics of one cell (see the module notes)."""

    cell: Cell
    episodes: int
    all_captured: Estimate
    time_all: Estimate
    time_censored: Estimate
    evaders_captured: Estimate
    evader_time: Estimate
    path: Estimate
    collisions: int
    boundary_violations: int
    safety_fallbacks: int
    censored: tuple[float, ...]


def _cell(row: dict[str, str]) -> Cell:
    return (int(row["n_pursuers"]), int(row["n_evaders"]), float(row["speed_ratio"]), row["method"])


def _stats(cell: Cell, rows: Sequence[dict[str, str]]) -> MultiCell:
    done = [r for r in rows if r["captured"] == "True"]
    censored = [
        float(r["capture_time"]) if r["captured"] == "True" else int(r["steps"]) * constants.DT
        for r in rows
    ]
    times = [float(t) for r in rows for t in r["capture_times"].split(";") if t != ""]
    n_ev = sum(int(r["n_evaders"]) for r in rows)
    caught = sum(int(r["n_captured"]) for r in rows)
    return MultiCell(
        cell=cell,
        episodes=len(rows),
        all_captured=proportion(len(done), len(rows)),
        time_all=describe(float(r["capture_time"]) for r in done),
        time_censored=describe(censored),
        evaders_captured=proportion(caught, n_ev),
        evader_time=describe(times),
        path=describe(float(r["mean_path_length"]) for r in rows),
        collisions=sum(int(r["collisions"]) for r in rows),
        boundary_violations=sum(int(r["boundary_violations"]) for r in rows),
        safety_fallbacks=sum(int(r["safety_fallbacks"]) for r in rows),
        censored=tuple(censored),
    )


def _order(cell: Cell) -> tuple[int, int, float, int]:
    p, e, r, m = cell
    rank = MULTI_METHODS.index(m) if m in MULTI_METHODS else len(MULTI_METHODS)
    return (e, p, r, rank)


def multi_cells(rows: Sequence[dict[str, str]]) -> list[MultiCell]:
    """Statistics of every cell of ``rows`` in table order (E, P, ratio, method)."""
    groups: dict[Cell, list[dict[str, str]]] = {}
    for row in rows:
        groups.setdefault(_cell(row), []).append(row)
    return [_stats(c, groups[c]) for c in sorted(groups, key=_order)]


def _ci(e: Estimate, digits: int = 1) -> str:
    if e.mean is None:
        return "n/a"
    if e.half_width is None:
        return f"{e.mean:.{digits}f}"
    return f"{e.mean:.{digits}f} ± {e.half_width:.{digits}f}"


def _rate(e: Estimate) -> str:
    return "n/a" if e.mean is None else f"{e.mean:.2f}"


def _p_vs_gut(cells: Sequence[MultiCell]) -> dict[Cell, float | None]:
    gut = {c.cell[:3]: c for c in cells if c.cell[3] == "gut"}
    out: dict[Cell, float | None] = {}
    for c in cells:
        ref = gut.get(c.cell[:3])
        if ref is None or c.cell[3] == "gut":
            continue
        out[c.cell] = compare_samples(ref.censored, c.censored)[1]
    return out


def multi_markdown(cells: Sequence[MultiCell]) -> str:
    """Return the results table (Markdown), one line per cell."""
    p_values = _p_vs_gut(cells)
    lines = [
        "| team | Vp:Ve | method | n | all caught | time all [s] | time censored [s] | "
        "evaders caught | per-evader time [s] | path [m] | coll. / bound. / fallb. | "
        "MWU p vs GUT |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|---:|",
    ]
    for c in cells:
        p, e, r, m = c.cell
        pv = p_values.get(c.cell)
        lines.append(
            f"| {p}v{e} | {r:g} | {m} | {c.episodes} | {_rate(c.all_captured)} | "
            f"{_ci(c.time_all)} | {_ci(c.time_censored)} | {_rate(c.evaders_captured)} | "
            f"{_ci(c.evader_time)} | {_ci(c.path, 2)} | {c.collisions} / "
            f"{c.boundary_violations} / {c.safety_fallbacks} | "
            f"{'' if c.cell[3] == 'gut' else fmt(pv)} |"
        )
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class PairedComparison:
    """``reference`` against ``other`` over the episodes they share (see the module notes)."""

    reference: str
    other: str
    pairs: int
    mean_difference: float
    wins: int
    losses: int
    p_value: float | None


def _censored(row: dict[str, str]) -> float:
    if row["captured"] == "True":
        return float(row["capture_time"])
    return int(row["steps"]) * constants.DT


def paired_comparisons(rows: Sequence[dict[str, str]]) -> list[PairedComparison]:
    """Pooled paired comparisons of ``gut`` and ``gut-split-pp`` with every other method."""
    times: dict[tuple[str, str, str, str], dict[str, float]] = {}
    for r in rows:
        key = (r["n_pursuers"], r["n_evaders"], r["speed_ratio"], r["trial"])
        times.setdefault(key, {})[r["method"]] = _censored(r)
    methods = [m for m in MULTI_METHODS if any(m in v for v in times.values())]
    out = []
    for ref in ("gut", "gut-split-pp"):
        if ref not in methods:
            continue
        for other in methods:
            if other == ref:
                continue
            d = np.array([v[ref] - v[other] for v in times.values() if ref in v and other in v])
            if d.size == 0:
                continue
            p = None
            if np.any(d != 0.0):
                p = float(stats.wilcoxon(d, zero_method="wilcox").pvalue)
            out.append(
                PairedComparison(
                    reference=ref,
                    other=other,
                    pairs=int(d.size),
                    mean_difference=float(d.mean()),
                    wins=int(np.count_nonzero(d < 0)),
                    losses=int(np.count_nonzero(d > 0)),
                    p_value=p,
                )
            )
    return out


def _p(value: float | None) -> str:
    if value is None:
        return "n/a"
    return f"{value:.1e}" if value < 1e-3 else f"{value:.3f}"


def paired_markdown(comparisons: Sequence[PairedComparison]) -> str:
    """Return the pooled paired comparisons as a Markdown table."""
    lines = [
        "| method | against | pairs | mean difference [s] | faster / slower | Wilcoxon p |",
        "|---|---|---:|---:|---|---:|",
    ]
    for c in comparisons:
        lines.append(
            f"| {c.reference} | {c.other} | {c.pairs} | {c.mean_difference:+.2f} | "
            f"{c.wins} / {c.losses} | {_p(c.p_value)} |"
        )
    return "\n".join(lines) + "\n"


def _csv(cells: Sequence[MultiCell]) -> str:
    buffer = io.StringIO()
    w = csv.writer(buffer, lineterminator="\n")
    w.writerow(
        [
            "n_pursuers",
            "n_evaders",
            "speed_ratio",
            "method",
            "episodes",
            "all_captured",
            "time_all_mean",
            "time_all_ci",
            "time_censored_mean",
            "time_censored_ci",
            "evaders_captured",
            "evader_time_mean",
            "path_mean",
            "collisions",
            "boundary_violations",
            "safety_fallbacks",
            "mwu_p_vs_gut",
        ]
    )
    p_values = _p_vs_gut(cells)
    for c in cells:

        def num(x: float | None) -> str:
            return "" if x is None else repr(float(x))

        w.writerow(
            [
                *c.cell,
                c.episodes,
                num(c.all_captured.mean),
                num(c.time_all.mean),
                num(c.time_all.half_width),
                num(c.time_censored.mean),
                num(c.time_censored.half_width),
                num(c.evaders_captured.mean),
                num(c.evader_time.mean),
                num(c.path.mean),
                c.collisions,
                c.boundary_violations,
                c.safety_fallbacks,
                num(p_values.get(c.cell)),
            ]
        )
    return buffer.getvalue()


def _bars(cells: Sequence[MultiCell], team: tuple[int, int]):
    mine = [c for c in cells if c.cell[:2] == team]
    ratios = sorted({c.cell[2] for c in mine})
    methods = [m for m in MULTI_METHODS if any(c.cell[3] == m for c in mine)]
    figure = new_figure(9.0, 3.2)
    axes = figure.subplots(1, 2)
    width = 0.8 / max(len(methods), 1)
    for ax, what, label in (
        (axes[0], "time_censored", "time until all caught (s, censored)"),
        (axes[1], "path", "pursuers' mean path (m)"),
    ):
        for k, m in enumerate(methods):
            est = [
                next((getattr(c, what) for c in mine if c.cell[2:] == (r, m)), None) for r in ratios
            ]
            means = [e.mean if e is not None and e.mean is not None else math.nan for e in est]
            err = [e.half_width if e is not None and e.half_width is not None else 0.0 for e in est]
            x = np.arange(len(ratios)) + (k - (len(methods) - 1) / 2) * width
            ax.bar(x, means, width, yerr=err, color=COLORS.get(m, "0.5"), label=m, capsize=2)
        ax.set_xticks(np.arange(len(ratios)), [f"{r:g}" for r in ratios])
        ax.set_xlabel("Vp:Ve")
        ax.set_ylabel(label)
    axes[0].legend(fontsize=7)
    figure.suptitle(f"{team[0]} pursuers vs {team[1]} evaders", fontsize=9)
    return figure


def trajectory_figure(result: MultiResult):
    """Paths of one recorded multi-evader episode: pursuers coloured by their first evader."""
    traj = result.trajectory
    if traj is None:
        raise ValueError("result must be recorded with record_trajectory=True")
    c = result.config
    p = c.n_pursuers
    figure = new_figure(6.4, 4.4)
    ax = figure.add_subplot()
    draw_arena(ax)
    for i in range(p):
        ax.plot(traj[:, 0, i], traj[:, 1, i], lw=0.8, color="0.55")
        ax.plot(traj[0, 0, i], traj[0, 1, i], "o", ms=3, color="0.4")
    for j in range(c.n_evaders):
        col = f"C{j}"
        ax.plot(traj[:, 0, p + j], traj[:, 1, p + j], "--", lw=1.2, color=col, label=f"evader {j}")
        t = result.capture_times[j]
        end = traj[-1 if t is None else round(t / constants.DT), :2, p + j]
        ax.plot(*end, "x" if t is not None else "s", ms=7, color=col)
    status = ", ".join("escaped" if t is None else f"{t:.1f} s" for t in result.capture_times)
    ax.set_title(
        f"{c.method} {p}v{c.n_evaders}, Vp:Ve = {c.speed_ratio:g}, seed {c.seed}: "
        f"captures {status}",
        fontsize=8,
    )
    ax.legend(fontsize=7, loc="upper right")
    return figure


def animate(result: MultiResult, path: str | os.PathLike[str], max_frames: int = 150) -> Path:
    """Write a GIF of a recorded episode (pursuers grey, evaders coloured, captured: ringed)."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle

    traj = result.trajectory
    if traj is None:
        raise ValueError("result must be recorded with record_trajectory=True")
    c = result.config
    p = c.n_pursuers
    stride = max(1, math.ceil((traj.shape[0] - 1) / max_frames))
    frames = list(range(0, traj.shape[0], stride))
    figure = new_figure(6.4, 4.4, layout=None)
    ax = figure.add_subplot()
    draw_arena(ax)
    colors = ["0.45"] * p + [f"C{j}" for j in range(c.n_evaders)]
    r = constants.ROBOT_DIAMETER / 2
    discs = [ax.add_patch(Circle(traj[0, :2, i], r, color=col)) for i, col in enumerate(colors)]
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.set_title(f"{c.method} {p}v{c.n_evaders}, Vp:Ve = {c.speed_ratio:g}", fontsize=9)

    def draw(k: int) -> list[object]:
        t = k * constants.DT
        for i, disc in enumerate(discs):
            disc.center = (traj[k, 0, i], traj[k, 1, i])
            if i >= p:
                ct = result.capture_times[i - p]
                disc.set_alpha(0.35 if ct is not None and ct <= t else 1.0)
        clock.set_text(f"t = {t:.1f} s")
        return [*discs, clock]

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    FuncAnimation(figure, draw, frames=frames, blit=False, repeat=False).save(
        out, writer=PillowWriter(fps=12), dpi=70
    )
    return out


def write_multi_report(
    directory: str | os.PathLike[str], *, figures: bool = True
) -> list[MultiCell]:
    """Write ``summary.csv``, ``summary.md`` and (unless not ``figures``) the bar figures."""
    out = Path(directory)
    rows = ResultStore(out / RESULTS_FILE, writable=False).rows()
    if not rows:
        raise FileNotFoundError(f"no rows in {out / RESULTS_FILE}")
    cells = multi_cells(rows)
    write_atomic(out / MULTI_SUMMARY_CSV, _csv(cells))
    pooled = paired_markdown(paired_comparisons(rows))
    text = multi_markdown(cells) + "\nPooled over the grid, time until all are caught "
    text += "(censored), paired by (team, ratio, trial):\n\n" + pooled
    write_atomic(out / MULTI_SUMMARY_MD, text)
    if figures:
        for team in sorted({c.cell[:2] for c in cells}, key=lambda t: (t[1], t[0])):
            save_figure(_bars(cells, team), out / "figures" / f"multi_{team[0]}v{team[1]}")
    return cells

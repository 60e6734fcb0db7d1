"""Benchmark the game layer against naive ``scipy.optimize.linprog`` in the same run.

    python benchmarks/bench_games.py            # full run
    python benchmarks/bench_games.py --quick    # fewer repeats (CI smoke)

Each case times one library call and a naive baseline, interleaved, and prints medians and
the ratio baseline / library (> 1 means the library is faster). Add a benchmark by writing
one more ``*_cases(quick) -> list[Case]`` function and listing it in ``CASE_FACTORIES``
(e.g. one pursuit-GUT decision, built on ``gutopt.tree``).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy
from scipy.optimize import linprog

from gutopt.games import available_backends, solve_zero_sum
from gutopt.tree import GameNode, UtilityTree


@dataclass(frozen=True)
class Case:
    """One benchmark: ``run`` (library) against ``baseline`` (naive), ``repeats`` times each."""

    name: str
    run: Callable[[], object]
    baseline: Callable[[], object] | None  # None: time the library call alone
    baseline_name: str
    repeats: int


def naive_zero_sum(A: np.ndarray) -> float:
    """Textbook maximin LP with one default ``linprog`` call; value only, nothing checked."""
    m, n = A.shape
    c = np.r_[np.zeros(m), -1.0]
    res = linprog(
        c,
        A_ub=np.c_[-A.T, np.ones(n)],
        b_ub=np.zeros(n),
        A_eq=np.r_[np.ones(m), 0.0][None, :],
        b_eq=[1.0],
        bounds=[(0, None)] * m + [(None, None)],
        method="highs",
    )
    return -res.fun


def zero_sum_cases(quick: bool) -> list[Case]:
    rng = np.random.default_rng(20240901)
    cases = []
    for k, repeats in ((2, 2000), (10, 1000), (100, 50)):
        A = rng.normal(size=(k, k))
        if quick:
            repeats = max(10, repeats // 20)
        for backend in available_backends():
            cases.append(
                Case(
                    name=f"solve_zero_sum {k}x{k} [{backend}]",
                    # the LP (a 2x2 game would otherwise take the closed form)
                    run=lambda A=A, b=backend: solve_zero_sum(A, backend=b, closed_form=False),
                    baseline=lambda A=A: naive_zero_sum(A),
                    baseline_name="naive linprog",
                    repeats=repeats,
                )
            )
    # 2x2 by formula (a mixed game and a saddle point) against the HiGHS LP of the same game
    two = {"mixed": [[3.0, -1.0], [-2.0, 1.0]], "saddle": [[3.0, 1.0], [4.0, 2.0]]}
    for label, A in ((k, np.array(v)) for k, v in two.items()):
        cases.append(
            Case(
                name=f"solve_zero_sum 2x2 closed form ({label})",
                run=lambda A=A: solve_zero_sum(A),
                baseline=lambda A=A: solve_zero_sum(A, backend="highspy", closed_form=False),
                baseline_name="the same with the HiGHS LP",
                repeats=100 if quick else 2000,
            )
        )
    return cases


def _two_level_tree() -> UtilityTree:
    """A pursuit-shaped two-level GUT with state-dependent 2x2 payoffs (no pursuit model)."""

    def level2(offset: float) -> Callable[[np.ndarray], np.ndarray]:
        return lambda state: np.array([[state[0] + offset, state[1]], [state[2], state[3]]])

    def tactic(name: str, offset: float) -> GameNode:
        return GameNode(name, ("cb", "pp"), ("change_direction", "change_speed"), level2(offset))

    root = GameNode(
        "formation",
        ("circle", "semicircle"),
        ("infiltrate", "escape"),
        lambda state: np.array([[state[0], state[1]], [state[2], state[3]]]),
        {"circle": tactic("tactic|circle", 0.5), "semicircle": tactic("tactic|semicircle", -0.5)},
    )
    return UtilityTree(root)


def gut_tree_cases(quick: bool) -> list[Case]:
    tree = _two_level_tree()
    state = np.array([1.0, -0.5, -0.3, 0.8])
    games = [np.array([[state[0] + d, state[1]], [state[2], state[3]]]) for d in (0.0, 0.5, -0.5)]
    return [
        Case(
            name="UtilityTree.decide, 2 levels (3 games, 16 paths)",
            run=lambda: tree.decide(state),
            baseline=lambda: [naive_zero_sum(g) for g in games],
            baseline_name="3 naive linprog",
            repeats=50 if quick else 1000,
        )
    ]


def pursuit_gut_cases(quick: bool) -> list[Case]:
    """One pursuit-GUT decision (``gutopt.pursuit``, built by another engineer) at the
    paper's 3v1 start poses, against naive linprog on the same decision's three games."""
    try:
        from gutopt.pursuit.gut import decide_pursuit
        from gutopt.pursuit.state import PursuitState

        state = PursuitState(
            pursuers=np.array([[0.0, -1.4, 1.4], [0.8, -0.8, -0.8], [0.0, 0.0, 0.0]]),
            evader=np.array([-0.5, 0.121, 0.0]),
            evader_velocity=np.array([0.1, 0.0]),
            pursuer_speed=0.15,
            evader_speed=0.1,
        )
        decision = decide_pursuit(state)
    except (ImportError, TypeError, ValueError) as exc:
        print(f"(pursuit-GUT decision skipped: {type(exc).__name__}: {exc})")
        return []
    games = [np.array(level.payoff) for level in decision.equilibria]
    return [
        Case(
            name=f"pursuit-GUT decision ({len(games)} games)",
            run=lambda: decide_pursuit(state),
            baseline=lambda: [naive_zero_sum(g) for g in games],
            baseline_name=f"{len(games)} naive linprog",
            repeats=50 if quick else 500,
        )
    ]


def _pairwise_unique(points: list[tuple[np.ndarray, np.ndarray]]) -> int:
    """The previous duplicate removal: compare each answer with every one kept so far."""
    kept: list[tuple[np.ndarray, np.ndarray]] = []
    for x, y in points:
        if not any(
            np.allclose(x, x0, rtol=0, atol=1e-9) and np.allclose(y, y0, rtol=0, atol=1e-9)
            for x0, y0 in kept
        ):
            kept.append((x, y))
    return len(kept)


def degenerate_cases(quick: bool) -> list[Case]:
    """nash_equilibria on a 10x10 all-zero game (every strategy pair is an equilibrium), and
    its duplicate removal against the pairwise one it replaced, on that game's answers."""
    import warnings

    from gutopt.games import nash_equilibria
    from gutopt.games.support_enumeration import DegenerateGameWarning, _Found

    zeros = np.zeros((10, 10))

    def solve() -> object:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DegenerateGameWarning)
            return nash_equilibria(zeros, zeros)

    eqs = solve()
    points = [(e.row_strategy, e.col_strategy) for e in eqs]

    def hashed() -> int:
        found = _Found(10, 10)
        for x, y in points:
            found.add(x, y, True)
        return len(found)

    return [
        Case(
            name=f"dedupe {len(points)} answers (10x10 all-zero game)",
            run=hashed,
            baseline=lambda: _pairwise_unique(points),
            baseline_name="pairwise allclose",
            repeats=1,  # the baseline takes seconds
        ),
        Case(
            name="nash_equilibria 10x10 all-zero (capped, 1,100 eq.)",
            run=solve,
            baseline=None,
            baseline_name="",
            repeats=1 if quick else 3,
        ),
    ]


#: Benchmark groups, run in order; add one more ``*_cases`` function here to extend.
CASE_FACTORIES: list[Callable[[bool], list[Case]]] = [
    zero_sum_cases,
    gut_tree_cases,
    pursuit_gut_cases,
    degenerate_cases,
]


def time_case(case: Case, block: int = 25) -> tuple[float, float]:
    """Median seconds per call of ``run`` and ``baseline`` after a warm-up.

    The two alternate in blocks of ``block`` calls, so both see the same machine state
    over the run while each block keeps its own caches warm.
    """
    calls = [(case.run, [])] + ([] if case.baseline is None else [(case.baseline, [])])
    for fn, _ in calls:
        for _ in range(min(20, case.repeats)):
            fn()
    done = 0
    while done < case.repeats:
        k = min(block, case.repeats - done)
        for fn, out in calls:
            for _ in range(k):
                t0 = time.perf_counter()
                fn()
                out.append(time.perf_counter() - t0)
        done += k
    run_t = calls[0][1]
    base_t = calls[1][1] if len(calls) > 1 else [float("nan")]
    return statistics.median(run_t), statistics.median(base_t)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few repeats (smoke test)")
    args = parser.parse_args(argv)
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"LP backends {available_backends()}{' (quick)' if args.quick else ''}"
    )
    header = f"{'case':<52} {'median':>10} {'baseline':>16} {'median':>10} {'ratio':>7}"
    print(header)
    print("-" * len(header))
    for factory in CASE_FACTORIES:
        for case in factory(args.quick):
            run, base = time_case(case)
            if case.baseline is None:
                print(f"{case.name:<52} {1e6 * run:>8.1f}us {'(no baseline)':>16}")
                continue
            print(
                f"{case.name:<52} {1e6 * run:>8.1f}us {case.baseline_name:>16} "
                f"{1e6 * base:>8.1f}us {base / run:>6.2f}x"
            )


if __name__ == "__main__":
    main()

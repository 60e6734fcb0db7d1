"""The paper's claims as hypothesis tests on paired episodes, with Holm's correction.

Definitions (docs/experiments.md, "Robustness of the claims", states the same)
-------------------------------------------------------------------------------
* Metrics: ``time_censored`` (s; time to capture, an uncaptured episode counted at the step
  limit: it rewards capturing and capturing fast, the paper's "time to catch") and
  ``mean_path_length`` (m; the pursuers' average path per episode, the paper's "energy per
  round"). Lower is better for both; every claim is tested on each metric separately.
* Pairing: trial ``k`` of every method in one (team size, ratio) has the same seed (common
  random numbers, :func:`experiments.sweep.trial_seed`), so methods are compared on the
  per-trial differences ``d_k = x_A,k - x_B,k`` over the trials both have.
* ``less`` (A better than B): the paired t-test of ``mean(d) = 0``, two-sided; the effect is
  ``mean(d)`` with its Student-t 95 % interval. Held: Holm-adjusted p < alpha and effect < 0;
  not held: Holm-adjusted p < alpha and effect > 0 (significantly the other way); otherwise
  not significant.
* ``alike`` (A and B alike): equivalence within a margin ``delta = margin x`` the mean of
  both methods over the paired trials, by two one-sided paired t-tests (TOST, p = the larger
  one-sided p), plus the two-sided paired t-test of a difference. Held: the TOST's
  Holm-adjusted p < alpha (the difference lies within +- delta); not held: the difference
  test's Holm-adjusted p < alpha (and equivalence not shown); otherwise not significant.
  "No significant difference" alone never counts as alike.
* ``larger_gap`` (A's advantage over B larger at ratio r1 than at r2): per trial the
  advantage ``g_k(r) = x_B,k - x_A,k`` at each ratio; ratios have different seeds, so
  Welch's t-test (two-sided) of ``mean g(r1) - mean g(r2)`` with its Welch-Satterthwaite
  95 % interval. Held / not held / not significant as for ``less`` with the sign reversed.
* Holm: within one family = one variant x one metric x one claim set (the paper's claims, or
  the added questions), over every p-value computed in it (an ``alike`` hypothesis adds two).
* A claim is held if every one of its hypotheses is held, not held if any is not held, and
  not significant otherwise; hypotheses whose methods or cells are absent are left out.

Degenerate cases: fewer than 2 pairs give no p-value (not significant, left out of Holm);
differences with zero spread give p = 1 if their mean is 0 and 0 otherwise (the TOST: 0 if
``|mean| < delta``, else 1), and a point interval.
"""

from __future__ import annotations

import enum
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from experiments.cells import Cell, cell_of
from gutopt._validation import check_choice, check_positive, check_probability
from gutopt.constants import DT

__all__ = [
    "ADDED_CLAIMS",
    "CLAIM_METRICS",
    "KINDS",
    "PAPER_CLAIMS",
    "VERDICTS",
    "Claim",
    "ClaimVerdict",
    "Difference",
    "Hypothesis",
    "TestResult",
    "Verdict",
    "equivalence",
    "evaluate_claims",
    "holm",
    "metric_value",
    "paired_difference",
    "welch_difference",
]

#: Metrics every claim is tested on (lower is better), in table order.
CLAIM_METRICS: tuple[str, ...] = ("time_censored", "mean_path_length")
#: Hypothesis kinds (module notes).
KINDS: tuple[str, ...] = ("less", "alike", "larger_gap")


class Verdict(str, enum.Enum):
    """What a test (or a claim, over its tests) concluded (module notes)."""

    HELD = "held"
    NOT_HELD = "not held"
    NOT_SIGNIFICANT = "not significant"
    #: A claim none of whose hypotheses could be tested.
    UNTESTED = "n/a"


#: A test's verdicts, in the order tables explain them.
VERDICTS: tuple[Verdict, ...] = (Verdict.HELD, Verdict.NOT_HELD, Verdict.NOT_SIGNIFICANT)


@dataclass(frozen=True)
class Hypothesis:
    """One test of a claim.

    Attributes
    ----------
    kind : str
        ``"less"``, ``"alike"`` or ``"larger_gap"`` (module notes).
    n_pursuers : int
        Team size.
    ratios : tuple of float
        ``(r,)``; for ``larger_gap`` ``(r1, r2)``.
    a, b : str
        The methods: A is claimed better than (``less``), alike to (``alike``), or to gain
        more over (``larger_gap``) B.
    """

    kind: str
    n_pursuers: int
    ratios: tuple[float, ...]
    a: str
    b: str

    @property
    def text(self) -> str:
        """Short human-readable statement, e.g. ``"3v1 0.8: GUT < CB"``."""
        a, b = _label(self.a), _label(self.b)
        if self.kind == "less":
            return f"{self.n_pursuers}v1 {self.ratios[0]:g}: {a} < {b}"
        if self.kind == "alike":
            return f"{self.n_pursuers}v1 {self.ratios[0]:g}: {a} ~ {b}"
        r1, r2 = self.ratios
        return f"{self.n_pursuers}v1: {a}'s gain over {b} at {r1:g} > at {r2:g}"


@dataclass(frozen=True)
class Claim:
    """A claim: one statement, tested by all of its hypotheses.

    Attributes
    ----------
    key : str
        Identifier, e.g. ``"3v1-best"``.
    family : str
        ``"paper"`` (the paper's claims) or ``"added"`` (questions this project adds).
    text : str
        The statement.
    hypotheses : tuple of Hypothesis
        Its tests.
    """

    key: str
    family: str
    text: str
    hypotheses: tuple[Hypothesis, ...]


_RATIOS = (0.8, 1.05, 1.5)


def _less(n: int, a: str, b: str, ratios: Iterable[float] = _RATIOS) -> tuple[Hypothesis, ...]:
    return tuple(Hypothesis(kind="less", n_pursuers=n, ratios=(r,), a=a, b=b) for r in ratios)


#: The paper's claims (Section V), as tests (module notes).
PAPER_CLAIMS: tuple[Claim, ...] = (
    Claim(
        key="1v1-alike",
        family="paper",
        text="1v1: PP and GUT alike",
        hypotheses=tuple(
            Hypothesis(kind="alike", n_pursuers=1, ratios=(r,), a="gut", b="pp") for r in _RATIOS
        ),
    ),
    Claim(
        key="1v1-beat-cb",
        family="paper",
        text="1v1: PP and GUT better than CB",
        hypotheses=tuple(
            h for r in _RATIOS for h in (*_less(1, "pp", "cb", (r,)), *_less(1, "gut", "cb", (r,)))
        ),
    ),
    Claim(
        key="3v1-best",
        family="paper",
        text="3v1: GUT better than CB and PP",
        hypotheses=tuple(
            h for r in _RATIOS for h in (*_less(3, "gut", "cb", (r,)), *_less(3, "gut", "pp", (r,)))
        ),
    ),
    Claim(
        key="3v1-most-at-0.8",
        family="paper",
        text="3v1: GUT's advantage largest at 0.8",
        hypotheses=tuple(
            Hypothesis(kind="larger_gap", n_pursuers=3, ratios=(0.8, r), a="gut", b=b)
            for b in ("cb", "pp")
            for r in (1.05, 1.5)
        ),
    ),
    Claim(
        key="5v1-cb-worst",
        family="paper",
        text="5v1: CB worst (PP and GUT better)",
        hypotheses=tuple(
            h for r in _RATIOS for h in (*_less(5, "pp", "cb", (r,)), *_less(5, "gut", "cb", (r,)))
        ),
    ),
    Claim(
        key="5v1-ahead",
        family="paper",
        text="5v1: GUT better than PP at 0.8 and 1.05",
        hypotheses=_less(5, "gut", "pp", (0.8, 1.05)),
    ),
    Claim(
        key="5v1-alike-1.5",
        family="paper",
        text="5v1: GUT and PP alike at 1.5",
        hypotheses=(Hypothesis(kind="alike", n_pursuers=5, ratios=(1.5,), a="gut", b="pp"),),
    ),
)

#: Questions this project adds: the cooperative baseline, and what the equilibrium adds.
ADDED_CLAIMS: tuple[Claim, ...] = tuple(
    Claim(
        key=f"{n}v1-vs-{other}",
        family="added",
        text=f"{n}v1: GUT better than {_name}",
        hypotheses=_less(n, "gut", other),
    )
    for other, _name in (
        ("voronoi", "the Voronoi baseline"),
        ("gut-greedy", "GUT-greedy (no equilibrium)"),
        ("gut-maximin-pure", "GUT-maximin-pure (no equilibrium)"),
    )
    for n in (1, 3, 5)
)


_LABELS = {"voronoi": "Voronoi", "gut-greedy": "GUT-greedy", "gut-maximin-pure": "GUT-maximin-pure"}


def _label(method: str) -> str:
    return _LABELS.get(method, method.upper())


# ----------------------------------------------------------------------------- tests


@dataclass(frozen=True)
class Difference:
    """An estimated difference with its interval and two-sided p-value.

    Attributes
    ----------
    n : int
        Samples (pairs; for Welch the smaller group).
    effect : float or None
        Estimated difference (metric unit).
    ci_low, ci_high : float or None
        Its confidence interval (default 95 %).
    p : float or None
        Two-sided p-value of ``effect = 0``; ``None`` with too few samples.
    """

    n: int
    effect: float | None
    ci_low: float | None
    ci_high: float | None
    p: float | None

    @classmethod
    def untestable(cls, n: int, effect: float | None = None) -> Difference:
        """Too few samples for an interval and a test (``effect`` as far as it is defined)."""
        return cls(n=n, effect=effect, ci_low=None, ci_high=None, p=None)

    @classmethod
    def exact(cls, n: int, effect: float) -> Difference:
        """No spread: the effect is known exactly; p is 1 if it is zero, else 0 (|t| -> inf)."""
        p = 1.0 if effect == 0 else 0.0
        return cls(n=n, effect=effect, ci_low=effect, ci_high=effect, p=p)


def paired_difference(d: Sequence[float], confidence: float = 0.95) -> Difference:
    """Paired t-test of the mean of the differences ``d`` (two-sided) and its t interval."""
    x = np.asarray(d, dtype=float)
    n = int(x.size)
    if n == 0:
        return Difference.untestable(0)
    mean = float(x.mean())
    if n < 2:
        return Difference.untestable(n, mean)
    if np.ptp(x) == 0:
        return Difference.exact(n, float(x[0]))
    sem = float(x.std(ddof=1)) / math.sqrt(n)
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1)) * sem
    with warnings.catch_warnings():  # scipy's precision note on nearly constant samples
        warnings.simplefilter("ignore", RuntimeWarning)
        p = float(stats.ttest_1samp(x, 0.0).pvalue)
    return Difference(n=n, effect=mean, ci_low=mean - half, ci_high=mean + half, p=p)


def equivalence(d: Sequence[float], delta: float) -> float | None:
    """TOST p-value that the mean of the paired differences ``d`` lies within ``+- delta``.

    The larger of the one-sided paired t-tests ``mean > -delta`` and ``mean < delta``;
    ``None`` with fewer than 2 differences; 1 if ``delta <= 0``.
    """
    x = np.asarray(d, dtype=float)
    if x.size < 2:
        return None
    if not delta > 0:
        return 1.0
    if np.ptp(x) == 0:
        return 0.0 if abs(float(x[0])) < delta else 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        lower = stats.ttest_1samp(x, -delta, alternative="greater").pvalue
        upper = stats.ttest_1samp(x, delta, alternative="less").pvalue
    return float(max(lower, upper))


def welch_difference(
    x: Sequence[float], y: Sequence[float], confidence: float = 0.95
) -> Difference:
    """Welch's t-test of ``mean(x) - mean(y)`` (two-sided), Welch-Satterthwaite interval."""
    a, b = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = int(min(a.size, b.size))
    if n == 0:
        return Difference.untestable(0)
    effect = float(a.mean() - b.mean())
    if n < 2:
        return Difference.untestable(n, effect)
    va, vb = float(a.var(ddof=1)) / a.size, float(b.var(ddof=1)) / b.size
    if va + vb == 0:
        return Difference.exact(n, effect)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    half = float(stats.t.ppf(0.5 + confidence / 2, df)) * math.sqrt(va + vb)
    p = float(2 * stats.t.sf(abs(effect) / math.sqrt(va + vb), df))
    return Difference(n=n, effect=effect, ci_low=effect - half, ci_high=effect + half, p=p)


def holm(pvalues: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjusted p-values (``None`` entries are not part of the family).

    ``p_(i)`` sorted ascending among the ``m`` given values becomes
    ``max_{j <= i} min(1, (m - j + 1) p_(j))``.
    """
    index = [i for i, p in enumerate(pvalues) if p is not None]
    order = sorted(index, key=lambda i: float(pvalues[i]))  # type: ignore[arg-type]
    m = len(order)
    out: list[float | None] = [None] * len(pvalues)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * float(pvalues[i])))  # type: ignore[arg-type]
        out[i] = running
    return out


# ----------------------------------------------------------------------------- evaluation


@dataclass(frozen=True)
class TestResult:
    """One hypothesis tested on one variant and metric.

    Attributes
    ----------
    variant, metric : str
        Where and on what it was tested.
    claim : Claim
        The claim it belongs to.
    hypothesis : Hypothesis
        What was tested.
    n : int
        Paired trials (``larger_gap``: the smaller of the two ratios' counts).
    effect, ci_low, ci_high : float or None
        ``less`` / ``alike``: mean of A - B; ``larger_gap``: A's mean gain over B at r1 minus
        at r2 (metric unit), with its 95 % interval.
    margin : float or None
        ``alike`` only: the equivalence margin delta (metric unit).
    p, p_holm : float or None
        Two-sided p-value of a difference, raw and Holm-adjusted in its family.
    p_equivalence, p_equivalence_holm : float or None
        ``alike`` only: the TOST p-value, raw and Holm-adjusted.
    verdict : Verdict
        One of :data:`VERDICTS`.
    """

    __test__ = False  # not a pytest test class

    variant: str
    metric: str
    claim: Claim
    hypothesis: Hypothesis
    n: int
    effect: float | None
    ci_low: float | None
    ci_high: float | None
    margin: float | None
    p: float | None
    p_holm: float | None
    p_equivalence: float | None
    p_equivalence_holm: float | None
    verdict: Verdict


@dataclass(frozen=True)
class ClaimVerdict:
    """A claim's verdict on one variant and metric (module notes).

    Attributes
    ----------
    variant, metric : str
        Where and on what.
    claim : Claim
        The claim.
    verdict : Verdict
        One of :data:`VERDICTS`, or ``UNTESTED`` when none of its hypotheses could be tested.
    held, tested : int
        Hypotheses held, and tested.
    """

    variant: str
    metric: str
    claim: Claim
    verdict: Verdict
    held: int
    tested: int


def metric_value(row: Mapping[str, str], metric: str) -> float:
    """One episode's value of a claim metric (``time_censored``: steps x 0.033 s if uncaptured)."""
    if metric == "time_censored":
        if str(row["captured"]) == "True":
            return float(row["capture_time"])
        return int(row["steps"]) * DT
    return float(row[metric])


def _samples(rows: Iterable[Mapping[str, str]], metric: str) -> dict[Cell, dict[int, float]]:
    out: dict[Cell, dict[int, float]] = {}
    for row in rows:
        out.setdefault(cell_of(row), {})[int(row["trial"])] = metric_value(row, metric)
    return out


def _pairs(
    data: Mapping[tuple[int, float, str], dict[int, float]], n: int, r: float, a: str, b: str
) -> tuple[np.ndarray, np.ndarray] | None:
    xa, xb = data.get((n, r, a)), data.get((n, r, b))
    if xa is None or xb is None:
        return None
    trials = sorted(set(xa) & set(xb))
    return np.array([xa[k] for k in trials]), np.array([xb[k] for k in trials])


def _raw(
    hypothesis: Hypothesis,
    data: Mapping[tuple[int, float, str], dict[int, float]],
    margin: float,
) -> tuple[Difference, float | None, float | None] | None:
    """(difference, margin delta, TOST p) of one hypothesis, or ``None`` if untestable."""
    h = hypothesis
    if h.kind == "larger_gap":
        gaps = []
        for r in h.ratios:
            pair = _pairs(data, h.n_pursuers, r, h.a, h.b)
            if pair is None:
                return None
            gaps.append(pair[1] - pair[0])
        return welch_difference(gaps[0], gaps[1]), None, None
    pair = _pairs(data, h.n_pursuers, h.ratios[0], h.a, h.b)
    if pair is None:
        return None
    diff = paired_difference(pair[0] - pair[1])
    if h.kind == "less":
        return diff, None, None
    delta = margin * float(np.mean(np.concatenate(pair))) if pair[0].size else 0.0
    return diff, delta, equivalence(pair[0] - pair[1], delta)


def _verdict(
    h: Hypothesis, diff: Difference, p_holm: float | None, q_holm: float | None, alpha: float
) -> Verdict:
    if h.kind == "alike":
        if q_holm is not None and q_holm < alpha:
            return Verdict.HELD
        if p_holm is not None and p_holm < alpha:
            return Verdict.NOT_HELD
        return Verdict.NOT_SIGNIFICANT
    if p_holm is None or p_holm >= alpha or diff.effect is None or diff.effect == 0:
        return Verdict.NOT_SIGNIFICANT
    better = diff.effect < 0 if h.kind == "less" else diff.effect > 0
    return Verdict.HELD if better else Verdict.NOT_HELD


def _family(
    variant: str,
    metric: str,
    claims: Sequence[Claim],
    data: Mapping[tuple[int, float, str], dict[int, float]],
    alpha: float,
    margin: float,
) -> list[TestResult]:
    tested = []
    for claim in claims:
        for h in claim.hypotheses:
            raw = _raw(h, data, margin)
            if raw is not None:
                tested.append((claim, h, *raw))
    pvalues: list[float | None] = []
    for _, _, diff, _, q in tested:
        pvalues += [diff.p, q]
    adjusted = holm(pvalues)
    results = []
    for k, (claim, h, diff, delta, q) in enumerate(tested):
        p_holm, q_holm = adjusted[2 * k], adjusted[2 * k + 1]
        results.append(
            TestResult(
                variant=variant,
                metric=metric,
                claim=claim,
                hypothesis=h,
                n=diff.n,
                effect=diff.effect,
                ci_low=diff.ci_low,
                ci_high=diff.ci_high,
                margin=delta,
                p=diff.p,
                p_holm=p_holm,
                p_equivalence=q,
                p_equivalence_holm=q_holm,
                verdict=_verdict(h, diff, p_holm, q_holm, alpha),
            )
        )
    return results


def evaluate_claims(
    variants: Mapping[str, Sequence[Mapping[str, str]]],
    *,
    claims: Sequence[Claim] = PAPER_CLAIMS + ADDED_CLAIMS,
    metrics: Sequence[str] = CLAIM_METRICS,
    alpha: float = 0.05,
    margin: float = 0.1,
) -> tuple[list[TestResult], list[ClaimVerdict]]:
    """Test every claim on every variant and metric.

    Parameters
    ----------
    variants : mapping
        Variant name -> its result rows (strings, as :func:`experiments.load_results` gives).
    claims : sequence of Claim
        What to test (default: the paper's claims and the added questions).
    metrics : sequence of str
        Metric columns (see :data:`CLAIM_METRICS`).
    alpha : float
        Family-wise significance level, in (0, 1).
    margin : float
        Equivalence margin of ``alike`` as a fraction of the two methods' mean, > 0.

    Returns
    -------
    tests : list of TestResult
        Every tested hypothesis, by variant, metric, claim.
    verdicts : list of ClaimVerdict
        Every claim's verdict, by variant, metric, claim.

    Raises
    ------
    ValueError
        On an invalid ``alpha``, ``margin`` or metric.
    """
    check_probability(alpha, "alpha")
    check_positive(margin, "margin", "fraction of the mean")
    for m in metrics:
        check_choice(m, "metric", CLAIM_METRICS)
    tests: list[TestResult] = []
    verdicts: list[ClaimVerdict] = []
    families = list(dict.fromkeys(c.family for c in claims))
    for variant, rows in variants.items():
        for metric in metrics:
            data = _samples(rows, metric)
            for family in families:
                chosen = [c for c in claims if c.family == family]
                results = _family(variant, metric, chosen, data, alpha, margin)
                tests += results
                for claim in chosen:
                    mine = [t for t in results if t.claim is claim]
                    verdicts.append(_roll_up(variant, metric, claim, mine))
    return tests, verdicts


def _roll_up(
    variant: str, metric: str, claim: Claim, results: Sequence[TestResult]
) -> ClaimVerdict:
    held = sum(t.verdict is Verdict.HELD for t in results)
    if not results:
        verdict = Verdict.UNTESTED
    elif any(t.verdict is Verdict.NOT_HELD for t in results):
        verdict = Verdict.NOT_HELD
    elif held == len(results):
        verdict = Verdict.HELD
    else:
        verdict = Verdict.NOT_SIGNIFICANT
    return ClaimVerdict(
        variant=variant,
        metric=metric,
        claim=claim,
        verdict=verdict,
        held=held,
        tested=len(results),
    )

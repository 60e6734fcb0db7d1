"""The claims' statistics against scipy and textbook values, and verdicts on built data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from experiments.claims import (
    ADDED_CLAIMS,
    PAPER_CLAIMS,
    Verdict,
    equivalence,
    evaluate_claims,
    holm,
    paired_difference,
    welch_difference,
)
from experiments.claims_report import claims_csv, claims_markdown, verdicts_csv


def test_holm_against_a_hand_computed_example():
    # sorted 0.005 (x4 = 0.02), 0.01 (x3 = 0.03), 0.03 (x2 = 0.06), 0.04 (x1, max -> 0.06)
    assert holm([0.01, 0.04, None, 0.03, 0.005]) == pytest.approx([0.03, 0.06, None, 0.06, 0.02])
    assert holm([0.5, 0.9]) == [1.0, 1.0]  # 2 x 0.5 capped at 1, then monotone
    assert holm([0.02, 0.9]) == pytest.approx([0.04, 0.9])
    assert holm([]) == [] and holm([None]) == [None]


def test_paired_difference_is_scipys_paired_t_test_with_its_interval():
    rng = np.random.default_rng(1)
    a, b = rng.normal(10, 2, 12), rng.normal(11, 2, 12)
    d = paired_difference(a - b)
    ref = stats.ttest_rel(a, b)
    assert d.p == pytest.approx(ref.pvalue, rel=1e-12)
    ci = ref.confidence_interval(0.95)
    assert (d.ci_low, d.ci_high) == pytest.approx((ci.low, ci.high), rel=1e-12)
    assert d.effect == pytest.approx(np.mean(a - b)) and d.n == 12


def test_paired_difference_degenerate_cases():
    assert paired_difference([]).p is None and paired_difference([]).n == 0
    one = paired_difference([2.5])
    assert (one.effect, one.p, one.ci_low) == (2.5, None, None)
    same = paired_difference([0.0, 0.0, 0.0])
    assert (same.p, same.ci_low, same.ci_high) == (1.0, 0.0, 0.0)
    shifted = paired_difference([-1.5, -1.5])
    assert shifted.p == 0.0 and shifted.effect == -1.5


def test_welch_difference_is_scipys_welch_test_with_its_interval():
    rng = np.random.default_rng(2)
    x, y = rng.normal(5, 1, 9), rng.normal(3, 3, 14)
    d = welch_difference(x, y)
    ref = stats.ttest_ind(x, y, equal_var=False)
    assert d.p == pytest.approx(ref.pvalue, rel=1e-10)
    ci = ref.confidence_interval(0.95)
    assert (d.ci_low, d.ci_high) == pytest.approx((ci.low, ci.high), rel=1e-10)
    assert welch_difference([1.0, 1.0], [1.0, 1.0]).p == 1.0
    assert welch_difference([1.0], [2.0, 3.0]).p is None


def test_equivalence_is_dual_to_the_90_percent_interval():
    # TOST at level 0.05 rejects exactly when the 90 % t interval lies inside +- delta.
    rng = np.random.default_rng(3)
    for _ in range(200):
        d = rng.normal(rng.uniform(-1, 1), rng.uniform(0.1, 2), int(rng.integers(3, 20)))
        delta = float(rng.uniform(0.2, 2.0))
        half = stats.t.ppf(0.95, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
        inside = -delta < d.mean() - half and d.mean() + half < delta
        assert (equivalence(d, delta) < 0.05) == inside
    assert equivalence([0.1, 0.1, 0.1], 0.5) == 0.0
    assert equivalence([0.6, 0.6], 0.5) == 1.0
    assert equivalence([0.1], 0.5) is None
    assert equivalence([0.1, 0.2], 0.0) == 1.0


def _rows(time_of, trials=12, seed=0):
    """Result rows whose censored time is time_of(n, ratio, method, trial) (path = time/10)."""
    rows = []
    for n in (1, 3, 5):
        for r in (0.8, 1.05, 1.5):
            for m in ("cb", "pp", "gut", "voronoi", "gut-greedy", "gut-maximin-pure"):
                for k in range(trials):
                    t = time_of(n, r, m, k)
                    rows.append(
                        {
                            "n_pursuers": str(n),
                            "speed_ratio": str(r),
                            "method": m,
                            "trial": str(k),
                            "captured": "True" if t < 165 else "False",
                            "capture_time": repr(t) if t < 165 else "",
                            "steps": str(round(t / 0.033)),
                            "mean_path_length": repr(t / 10),
                        }
                    )
    return rows


def test_verdicts_on_data_built_to_hold_to_fail_and_to_be_noise():
    rng = np.random.default_rng(4)
    noise = {key: rng.normal(0, 1) for key in range(10_000)}

    def paper_like(n, r, m, k):
        trial = 20 + 3 * noise[k]  # common random numbers: a shared per-trial part
        if n == 1:  # PP and GUT identical up to 1 %, CB 10 s slower
            return trial + (10.0 if m == "cb" else 0.01 * noise[100 + k] * (m == "gut"))
        if m == "gut":
            return trial
        gap = {0.8: 30.0, 1.05: 15.0, 1.5: 8.0}[r]
        if n == 5 and m == "pp" and r == 1.5:
            return trial + 0.05 * noise[200 + k]  # alike
        if n == 5 and m == "cb":
            return trial + 50.0
        return trial + gap + 2.0 * noise[300 + k]

    tests, verdicts = evaluate_claims({"built": _rows(paper_like)})
    by_claim = {(v.metric, v.claim.key): v.verdict for v in verdicts if v.claim.family == "paper"}
    for metric in ("time_censored", "mean_path_length"):
        assert by_claim[(metric, "1v1-alike")] is Verdict.HELD
        assert by_claim[(metric, "1v1-beat-cb")] is Verdict.HELD
        assert by_claim[(metric, "3v1-best")] is Verdict.HELD
        assert by_claim[(metric, "3v1-most-at-0.8")] is Verdict.HELD
        assert by_claim[(metric, "5v1-cb-worst")] is Verdict.HELD
        assert by_claim[(metric, "5v1-ahead")] is Verdict.HELD
        assert by_claim[(metric, "5v1-alike-1.5")] is Verdict.HELD
    # reversed: the GUT slower everywhere -> its claims are significantly contradicted
    tests, verdicts = evaluate_claims(
        {"reversed": _rows(lambda n, r, m, k: 20 + noise[k] + (25.0 if m == "gut" else 0.0))}
    )
    by_claim = {v.claim.key: v.verdict for v in verdicts if v.metric == "time_censored"}
    assert by_claim["3v1-best"] is Verdict.NOT_HELD
    assert by_claim["1v1-alike"] is Verdict.NOT_HELD
    assert by_claim["3v1-vs-voronoi"] is Verdict.NOT_HELD
    # pure noise, 5 trials: nothing is significant after Holm
    methods = ("cb", "pp", "gut", "voronoi", "gut-greedy", "gut-maximin-pure")

    def pure_noise(n, r, m, k):
        key = [n, round(100 * r), methods.index(m), k]
        return 30.0 + 5.0 * float(np.random.default_rng(key).normal())

    tests, verdicts = evaluate_claims({"noise": _rows(pure_noise, trials=5)})
    verdicts_seen = [t.verdict for t in tests]
    assert verdicts_seen.count(Verdict.NOT_SIGNIFICANT) == len(tests) == 110


def test_holm_families_and_untestable_hypotheses():
    rows = [r for r in _rows(lambda n, r, m, k: 10.0 + k) if r["method"] in ("cb", "gut")]
    tests, verdicts = evaluate_claims({"v": rows}, metrics=("time_censored",))
    # only GUT-vs-CB hypotheses are testable without PP, Voronoi and the ablations
    assert {(t.hypothesis.a, t.hypothesis.b) for t in tests} == {("gut", "cb")}
    assert {v.claim.key: v.verdict for v in verdicts}["1v1-alike"] is Verdict.UNTESTED
    # identical methods: every difference 0 -> p = 1, Holm keeps it at 1
    assert all(t.p == 1.0 and t.p_holm == 1.0 for t in tests)
    p = [t.p for t in tests if t.claim.family == "paper"]
    assert [t.p_holm for t in tests if t.claim.family == "paper"] == holm(p)


def test_reports_list_every_test_and_verdict():
    tests, verdicts = evaluate_claims({"a": _rows(lambda n, r, m, k: 10.0 + k + (m == "cb"))})
    text = claims_csv(tests)
    assert text.count("\n") == len(tests) + 1
    assert verdicts_csv(verdicts).count("\n") == len(verdicts) + 1
    md = claims_markdown(tests, verdicts, {"a": "a setting"}, intro=["Intro."])
    for claim in (*PAPER_CLAIMS, *ADDED_CLAIMS):
        assert claim.text in md
    assert "Intro." in md and "| a | a setting |" in md


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"alpha": 1.0}, "alpha"), ({"margin": 0.0}, "margin"), ({"metrics": ("x",)}, "metric")],
)
def test_bad_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        evaluate_claims({}, **kwargs)

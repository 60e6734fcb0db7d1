"""Per-cell statistics and tests against hand-computed values; degenerate cases are quiet."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from experiments import describe, summarize
from experiments.stats import cell_line, compare_samples, proportion

T_975_DF4 = 2.7764451051977987  # Student t quantile, 0.975, 4 degrees of freedom (tables)
Z_975 = 1.959963984540054


def test_describe_matches_the_textbook_interval():
    e = describe([1.0, 2.0, 3.0, 4.0, 5.0])
    assert e.n == 5 and e.mean == pytest.approx(3.0)
    assert e.std == pytest.approx(math.sqrt(2.5))
    half = T_975_DF4 * math.sqrt(2.5) / math.sqrt(5)
    assert (e.ci_low, e.ci_high) == pytest.approx((3.0 - half, 3.0 + half), rel=1e-12)
    assert e.half_width == pytest.approx(half)
    wider = describe([1.0, 2.0, 3.0, 4.0, 5.0], confidence=0.99)
    assert wider.half_width > e.half_width


def test_degenerate_samples_give_the_documented_values_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        empty, one, flat = describe([]), describe([2.5]), describe([0.7] * 6)
        assert (empty.n, empty.mean, empty.std, empty.ci_low, empty.half_width) == (
            0,
            None,
            None,
            None,
            None,
        )
        assert (one.mean, one.std, one.ci_low, one.ci_high) == (2.5, None, None, None)
        assert (flat.mean, flat.std, flat.ci_low, flat.ci_high) == (0.7, 0.0, 0.7, 0.7)
        assert compare_samples([1.0, 1.0], [1.0, 1.0]) == (1.0, 1.0)
        assert compare_samples([1.0, 1.0, 1.0], [2.0, 2.0])[0] == 0.0
        assert compare_samples([1.0], [2.0, 3.0])[0] is None
        assert compare_samples([], [2.0, 3.0]) == (None, None)
        # Nearly constant samples: scipy's precision warning is silenced and the p-value is
        # still reported, the Welch-Satterthwaite formula's on these floats (p = 0.60; a
        # None or a NaN would fail), and Mann-Whitney's is 1 (every rank but one ties).
        a, b = np.array([1.0, 1.0 + 1e-15, 1.0]), np.array([1.0, 1.0, 1.0 + 2e-15])
        va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
        t = (a.mean() - b.mean()) / math.sqrt(va + vb)
        df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
        welch, mwu = compare_samples(a, b)
        assert welch == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-9)
        assert 0.5 < welch < 0.7 and mwu == pytest.approx(1.0)
        zero = proportion(0, 0)
        assert zero.mean is None and zero.ci_low is None


def test_describe_rejects_non_finite_values_and_bad_levels():
    with pytest.raises(ValueError, match="finite"):
        describe([1.0, float("nan")])
    with pytest.raises(ValueError, match="confidence"):
        describe([1.0, 2.0], confidence=1.0)
    with pytest.raises(ValueError, match="successes"):
        proportion(4, 3)


def test_welch_matches_the_welch_satterthwaite_formula():
    a, b = np.array([1.2, 2.3, 2.9, 4.1, 3.3]), np.array([3.1, 4.7, 5.2, 6.9, 4.4, 5.5])
    va, vb = a.var(ddof=1) / a.size, b.var(ddof=1) / b.size
    t = (a.mean() - b.mean()) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (a.size - 1) + vb**2 / (b.size - 1))
    welch, _ = compare_samples(a, b)
    assert welch == pytest.approx(2 * stats.t.sf(abs(t), df), rel=1e-10)


def test_mann_whitney_and_fisher_exact_values_of_separated_samples():
    # Fully separated samples of 3 and 3: exact two-sided p = 2 / C(6, 3) = 0.1.
    assert compare_samples([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])[1] == pytest.approx(0.1)
    rows = synthetic_rows()
    fisher = {(c.baseline, c.metric): c for c in summarize(rows).comparisons}
    assert fisher[("cb", "capture_rate")].fisher_p == pytest.approx(0.1)  # [[3, 0], [0, 3]]
    assert fisher[("cb", "capture_rate")].difference == pytest.approx(1.0)


def test_wilson_interval_matches_the_formula():
    k, n = 7, 10
    p, z2 = k / n, Z_975**2
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = Z_975 / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    e = proportion(k, n)
    assert e.mean == pytest.approx(0.7)
    assert (e.ci_low, e.ci_high) == pytest.approx((centre - half, centre + half), rel=1e-9)


def synthetic_rows():
    rows = []
    for trial in range(3):
        rows.append(
            {
                "n_pursuers": "3",
                "speed_ratio": "1.05",
                "method": "gut",
                "captured": "True",
                "capture_time": str(10.0 + trial),
                "steps": str(303 + 30 * trial),
                "mean_path_length": str(1.0 + trial),
                "mean_actuation_energy": "0.1",
                "gutopt_version": "0.1.0",
            }
        )
        rows.append(
            {
                "n_pursuers": "3",
                "speed_ratio": "1.05",
                "method": "cb",
                "captured": "False",
                "capture_time": "",
                "steps": "1000",
                "mean_path_length": str(5.0 + trial),
                "mean_actuation_energy": "0.2",
                "gutopt_version": "0.1.0",
            }
        )
    return rows


def test_summarize_uses_every_episode_for_path_and_captured_ones_for_time():
    rows = synthetic_rows()
    rows.append(
        {
            "n_pursuers": "3",
            "speed_ratio": "1.05",
            "method": "gut",
            "captured": "False",
            "capture_time": "",
            "steps": "2000",
            "mean_path_length": "9.0",
            "mean_actuation_energy": "0.1",
            "gutopt_version": "0.1.0",
        }
    )
    summary = summarize(rows)
    assert summary.methods == ("cb", "gut") and summary.episodes == 7
    gut, cb = summary.cell(3, 1.05, "gut"), summary.cell(3, 1.05, "cb")
    assert (gut.episodes, gut.captured, cb.captured) == (4, 3, 0)
    assert gut.estimate("mean_path_length").mean == pytest.approx((1 + 2 + 3 + 9) / 4)
    assert gut.estimate("capture_time").n == 3
    assert gut.estimate("capture_time").mean == pytest.approx(11.0)
    assert cb.estimate("capture_time").n == 0 and cb.estimate("capture_time").mean is None
    assert gut.capture_rate.mean == pytest.approx(0.75)
    tests = {(c.baseline, c.metric): c for c in summary.comparisons}
    assert set(tests) == {
        ("cb", m)
        for m in (
            "mean_path_length",
            "capture_time",
            "time_censored",
            "mean_actuation_energy",
            "capture_rate",
        )
    }
    # Uncaptured episodes count at their length: 2000 steps of 0.033 s = 66 s; CB 33 s each.
    assert gut.estimate("time_censored").mean == pytest.approx((10 + 11 + 12 + 66) / 4)
    assert cb.estimate("time_censored").mean == pytest.approx(33.0)
    assert cb.estimate("time_censored").std == 0.0
    assert tests[("cb", "time_censored")].difference == pytest.approx(99 / 4 - 33)
    assert tests[("cb", "capture_time")].welch_p is None  # no captured CB episode
    assert tests[("cb", "mean_path_length")].difference == pytest.approx(15 / 4 - 6.0)
    assert all(c.method == "gut" for c in summary.comparisons)
    line = cell_line([r for r in rows if r["method"] == "cb"])
    assert line.startswith("3v1 ratio 1.05 CB: 0/3 captured") and "time n/a" in line

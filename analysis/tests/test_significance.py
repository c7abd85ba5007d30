"""analysis.significance against scipy's own results and against cases computed by hand."""

import itertools
import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from analysis import significance as sig
from analysis.errors import AnalysisError

RNG = np.random.default_rng(12345)
# Samples with and without ties, of sizes under and over scipy's exact-method limit (8).
SAMPLES = [
    ([0.1, 0.5, 0.3], [0.7, 0.2, 0.9, 0.4]),
    (list(RNG.normal(0, 1, 12)), list(RNG.normal(0.8, 1, 15))),
    ([1, 2, 2, 3, 3, 3, 4], [2, 3, 3, 5, 5]),
    (list(RNG.integers(0, 5, 30)), list(RNG.integers(1, 6, 25))),
]


def pairwise_a12(a, b):
    """A12 by counting every pair: P(x > y) + P(x = y) / 2."""
    pairs = list(itertools.product(a, b))
    return (sum(x > y for x, y in pairs) + 0.5 * sum(x == y for x, y in pairs)) / len(pairs)


def test_median_iqr_is_numpys_median_and_quartiles():
    for a, b in SAMPLES:
        for values in (a, b):
            assert sig.median_iqr(values) == pytest.approx(np.percentile(values, [50, 25, 75]))
    assert sig.median_iqr([4, 1, 3, 2]) == (2.5, 1.75, 3.25)
    assert sig.median_iqr([7]) == (7, 7, 7)


def test_quantiles_between_infinities_are_infinite_not_nan():
    # numpy gives NaN for these; a run that never reached the threshold is infinitely slow.
    assert sig.median_iqr([1, math.inf, math.inf]) == (math.inf, math.inf, math.inf)
    assert sig.median_iqr([1, 2, 3, math.inf]) == (2.5, 1.75, math.inf)


def test_bootstrap_ci_is_deterministic_and_scipys_percentile_bootstrap():
    for values in ([3.1, 0.4, 2.2, 5.0, 1.7, 4.4, 2.9, 0.8, 3.6], list(RNG.normal(0, 1, 40))):
        low, high = sig.bootstrap_median_ci(values)
        assert (low, high) == sig.bootstrap_median_ci(values)
        assert low < np.median(values) < high
        # scipy draws the same resamples from a Generator seeded alike.
        for seed, level in ((0, 0.95), (7, 0.8)):
            expected = scipy_stats.bootstrap(
                (values,), np.median, confidence_level=level, n_resamples=10000,
                method="percentile", random_state=np.random.default_rng(seed),
            ).confidence_interval  # fmt: skip
            ci = sig.bootstrap_median_ci(values, level=level, seed=seed)
            assert ci == pytest.approx((expected.low, expected.high))


def test_bootstrap_ci_by_hand():
    # Every resample of [1, 1] or of a constant sample has the same median.
    assert sig.bootstrap_median_ci([2.5, 2.5, 2.5]) == (2.5, 2.5)
    # Of [0, 1], a resample's median is 0, 0.5 or 1 with probabilities 1/4, 1/2, 1/4: the 95%
    # interval is (0, 1), the 40% one (0.5, 0.5).
    assert sig.bootstrap_median_ci([0, 1]) == (0, 1)
    assert sig.bootstrap_median_ci([0, 1], level=0.4) == (0.5, 0.5)


def test_mann_whitney_is_scipys_and_reports_the_first_samples_u():
    for a, b in SAMPLES:
        expected = scipy_stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
        assert sig.mann_whitney(a, b) == (expected.statistic, expected.pvalue)
        u_b, p_b = sig.mann_whitney(b, a)
        assert sig.mann_whitney(a, b)[0] + u_b == len(a) * len(b)
        assert p_b == pytest.approx(expected.pvalue)
    # By hand: every value of a is below every value of b, so U = 0; exactly, p = 2 / C(6, 3).
    assert sig.mann_whitney([1, 2, 3], [4, 5, 6]) == (0.0, pytest.approx(2 / 20))
    assert sig.mann_whitney([4, 5, 6], [1, 2, 3])[0] == 9.0


def test_a12_by_hand_and_against_pairwise_counts_and_scipys_u():
    assert sig.a12([1, 2, 3], [1, 2, 3]) == 0.5
    assert sig.a12([4, 5], [1, 2]) == 1.0
    assert sig.a12([1, 2], [4, 5]) == 0.0
    assert sig.a12([1, 2], [2, 3]) == pytest.approx(0.125)  # one tie of four pairs, none above
    assert sig.a12([1, math.inf], [5, math.inf]) == pytest.approx(0.375)
    for a, b in SAMPLES:
        assert sig.a12(a, b) == pytest.approx(pairwise_a12(a, b))
        u = scipy_stats.mannwhitneyu(a, b, alternative="two-sided").statistic
        assert sig.a12(a, b) == pytest.approx(u / (len(a) * len(b)))
        assert sig.a12(a, b) + sig.a12(b, a) == pytest.approx(1)


def test_holm_by_hand():
    # Sorted: 0.01 x 3 = 0.03, 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 raised to 0.06; in input order.
    assert sig.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert sig.holm([0.5, 0.4]) == pytest.approx([0.8, 0.8])
    assert sig.holm([0.02]) == pytest.approx([0.02])
    assert sig.holm([0.9, 0.001, 0.6, 0.6]) == pytest.approx([1.0, 0.004, 1.0, 1.0])
    assert sig.holm([]).size == 0


def test_holm_matches_its_definition_on_random_p_values():
    for _ in range(20):
        p = RNG.uniform(0, 0.2, RNG.integers(1, 12))
        m = p.size
        order = np.argsort(p)
        expected = np.empty(m)
        running = 0.0
        for rank, index in enumerate(order):
            running = max(running, min(1.0, (m - rank) * p[index]))
            expected[index] = running
        adjusted = sig.holm(p)
        assert adjusted == pytest.approx(expected)
        assert (adjusted >= p).all() and (adjusted <= 1).all()
        assert (np.diff(adjusted[order]) >= 0).all()


def test_holm_refuses_what_is_not_a_p_value():
    for bad in ([0.1, 1.5], [-0.1], [math.nan]):
        with pytest.raises(AnalysisError, match="p-values must lie between 0 and 1"):
            sig.holm(bad)


def test_pairwise_compares_every_pair_with_holm_over_all_of_them():
    groups = {"low": [1, 2, 3, 4], "mid": [3, 4, 5, 6, 7], "high": [8, 9, 10]}
    rows = sig.pairwise(groups)
    assert [(r.a, r.b) for r in rows] == [("low", "mid"), ("low", "high"), ("mid", "high")]
    raw = []
    for row in rows:
        a, b = groups[row.a], groups[row.b]
        expected = scipy_stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
        assert (row.n_a, row.n_b) == (len(a), len(b))
        assert (row.median_a, row.median_b) == (np.median(a), np.median(b))
        assert (row.u, row.p) == (expected.statistic, expected.pvalue)
        assert row.a12 == pytest.approx(pairwise_a12(a, b))
        raw.append(row.p)
    assert [r.p_holm for r in rows] == pytest.approx(sig.holm(raw))
    assert rows[1].a12 == 0.0 and rows[1].p_holm > rows[1].p


def test_pairwise_refuses_too_few_groups_or_values():
    with pytest.raises(AnalysisError, match="1 group: a comparison needs at least 2"):
        sig.pairwise({"a": [1, 2]})
    with pytest.raises(AnalysisError, match="group b has 1 value: at least 2 needed"):
        sig.pairwise({"a": [1, 2], "b": [3]})
    with pytest.raises(AnalysisError, match="group a holds NaN"):
        sig.pairwise({"a": [1, math.nan], "b": [3, 4]})


def test_too_small_samples_are_refused_with_what_is_wrong():
    with pytest.raises(AnalysisError, match="the bootstrap's sample has 1 value: at least 2"):
        sig.bootstrap_median_ci([1.0])
    with pytest.raises(AnalysisError, match="the sample has 0 values: at least 1"):
        sig.median_iqr([])
    with pytest.raises(AnalysisError, match="the second sample has 0 values"):
        sig.mann_whitney([1, 2], [])
    with pytest.raises(AnalysisError, match="the first sample has 0 values"):
        sig.a12([], [1])


def test_versus_best_tests_each_group_against_the_best_median():
    groups = {"a": [1, 2, 3, 4, 5], "b": [6, 7, 8, 9, 10], "c": [2, 3, 4, 5, 6], "d": [100]}
    best, p = sig.versus_best(groups)
    assert best == "b" and set(p) == {"a", "c"}  # d has fewer than 2 values
    raw = [scipy_stats.mannwhitneyu(groups[g], groups["b"], method="auto").pvalue for g in "ac"]
    assert [p["a"], p["c"]] == pytest.approx(sig.holm(raw))
    best, p = sig.versus_best(groups, larger_is_better=False)
    assert best == "a" and set(p) == {"b", "c"}
    assert sig.versus_best({"a": [1], "b": [2]}) == (None, {})
    assert sig.versus_best({"a": [math.inf] * 2, "b": [math.inf] * 3}, False) == (None, {})


def test_runtime_ecdf_counts_every_run_in_the_denominator():
    # One run of 4 never reached the target: the curve tops at 3/4.
    x, y = sig.runtime_ecdf([30, 10, None, 20])
    assert x.tolist() == [10, 20, 30] and y == pytest.approx([1 / 4, 2 / 4, 3 / 4])
    x, y = sig.runtime_ecdf([50, 50, 20, None, None])
    assert x.tolist() == [20, 50] and y == pytest.approx([1 / 5, 3 / 5])
    x, y = sig.runtime_ecdf([5, 7, 9])
    assert y[-1] == 1.0
    x, y = sig.runtime_ecdf([None, None])
    assert x.size == 0 and y.size == 0
    # scipy's ECDF of the runs that reached, scaled by the share that did.
    reached = [12, 40, 40, 7, 19, 33]
    x, y = sig.runtime_ecdf(reached + [None] * 3)
    expected = scipy_stats.percentileofscore(reached, x, kind="weak") / 100 * len(reached) / 9
    assert y == pytest.approx(expected)
    with pytest.raises(AnalysisError, match="at least one run"):
        sig.runtime_ecdf([])

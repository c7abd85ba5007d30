"""Comparing groups of runs soundly: medians with quartiles and bootstrap confidence intervals,
Mann-Whitney U tests, Holm-corrected p-values, Vargha-Delaney A12 and runtime distributions.

A sample is a sequence of numbers, never NaN; +inf is allowed and ranks above every finite value
(a run that never reached the fitness threshold has taken infinitely many evaluations).
"""

import itertools
import math
from dataclasses import dataclass

from .dependencies import missing_modules

try:
    import numpy as np
    from scipy import stats as scipy_stats
except ImportError as error:
    raise missing_modules(__name__, error) from None

from .errors import AnalysisError

LEVEL = 0.95
RESAMPLES = 10000
ALPHA = 0.05  # the significance level of the heatmaps' marks
_BLOCK_RESAMPLES = 1000  # bootstrap resamples drawn at a time, to bound memory


@dataclass(frozen=True)
class Comparison:
    """Two groups compared: sizes, medians, Mann-Whitney U of a, its p-value, the p-value
    Holm-adjusted over every comparison of its table, and A12 = P(a > b) + P(a = b) / 2."""

    a: str
    b: str
    n_a: int
    n_b: int
    median_a: float
    median_b: float
    u: float
    p: float
    p_holm: float
    a12: float


def sample(values, what="the sample", minimum=1):
    """The values as a float array, refused (AnalysisError naming `what`) if one is NaN or there
    are fewer than `minimum`."""
    array = np.asarray(values, dtype=float).ravel()
    if array.size < minimum:
        raise AnalysisError(
            f"{what} has {array.size} value{'s' * (array.size != 1)}: at least {minimum} needed"
        )
    if np.isnan(array).any():
        raise AnalysisError(f"{what} holds NaN, which no statistic here can rank")
    return array


def quantiles(values, q):
    """The q-quantiles (q in [0, 1]) of the values, interpolated linearly between order statistics
    as numpy.quantile does by default, except that a quantile between two infinities (or between a
    finite value and infinity) is infinite rather than NaN."""
    x = np.sort(sample(values))
    position = np.asarray(q, dtype=float) * (x.size - 1)
    low, high = x[np.floor(position).astype(int)], x[np.ceil(position).astype(int)]
    with np.errstate(invalid="ignore"):
        between = low + (position - np.floor(position)) * (high - low)
    return np.where(low == high, low, between)


def median_iqr(values):
    """(median, 25th percentile, 75th percentile) of at least one value."""
    median, q25, q75 = quantiles(values, [0.5, 0.25, 0.75])
    return float(median), float(q25), float(q75)


def bootstrap_median_ci(values, level=LEVEL, resamples=RESAMPLES, seed=0):
    """(low, high): the percentile bootstrap confidence interval of the median at `level`, from
    `resamples` resamples with replacement drawn by numpy's Generator seeded with `seed` (the same
    values give the same interval). Needs at least 2 values."""
    x = sample(values, "the bootstrap's sample", minimum=2)
    if not 0 < level < 1:
        raise AnalysisError(f"confidence level {level} is not between 0 and 1")
    if resamples < 1:
        raise AnalysisError(f"{resamples} bootstrap resamples: at least 1 needed")
    rng = np.random.default_rng(seed)
    medians = []
    for done in range(0, resamples, _BLOCK_RESAMPLES):
        rows = rng.integers(0, x.size, (min(_BLOCK_RESAMPLES, resamples - done), x.size))
        medians.append(np.median(x[rows], axis=1))
    tail = (1 - level) / 2
    low, high = quantiles(np.concatenate(medians), [tail, 1 - tail])
    return float(low), float(high)


def mann_whitney(a, b):
    """(U, p) of the two-sided Mann-Whitney U test of samples a and b (scipy.stats.mannwhitneyu,
    method "auto": exact for samples under 8 values without ties, else the normal approximation
    with tie and continuity corrections). U is a's statistic: the number of pairs (x of a, y of b)
    with x > y, plus half the pairs with x = y; b's is len(a) * len(b) - U."""
    a, b = sample(a, "the first sample"), sample(b, "the second sample")
    result = scipy_stats.mannwhitneyu(a, b, alternative="two-sided", method="auto")
    return float(result.statistic), float(result.pvalue)


def a12(a, b):
    """Vargha and Delaney's A12 = P(x > y) + P(x = y) / 2 for x drawn from a and y from b, exactly,
    from the ranks of the pooled samples (ties get their average rank): 0.5 is no difference, 1
    means every x exceeds every y."""
    a, b = sample(a, "the first sample"), sample(b, "the second sample")
    ranks = scipy_stats.rankdata(np.concatenate([a, b]))
    rank_sum = ranks[: a.size].sum()
    return float((rank_sum - a.size * (a.size + 1) / 2) / (a.size * b.size))


def holm(p_values):
    """The Holm-Bonferroni adjusted p-values, in the order given: the k-th smallest of m p-values is
    multiplied by m - k + 1, then each is raised to the largest before it in that order (so the
    adjusted values are monotone in the raw ones) and capped at 1."""
    p = np.asarray(p_values, dtype=float).ravel()
    if np.isnan(p).any() or (p < 0).any() or (p > 1).any():
        raise AnalysisError(f"p-values must lie between 0 and 1, got {p.tolist()}")
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, p[order] * np.arange(p.size, 0, -1))
    adjusted = np.empty_like(p)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted


def pairwise(groups):
    """A Comparison for every pair of groups (name -> values, at least 2 of each), in the order of
    the dict; the Holm correction is over all of them."""
    if len(groups) < 2:
        raise AnalysisError(f"{len(groups)} group{'s' * (len(groups) != 1)}: a comparison needs "
                            "at least 2")  # fmt: skip
    samples = {name: sample(values, f"group {name}", minimum=2) for name, values in groups.items()}
    pairs = list(itertools.combinations(samples, 2))
    tests = [mann_whitney(samples[a], samples[b]) for a, b in pairs]
    adjusted = holm([p for _, p in tests])
    return [
        Comparison(
            a, b, samples[a].size, samples[b].size, float(np.median(samples[a])),
            float(np.median(samples[b])), u, p, float(p_holm), a12(samples[a], samples[b]),
        )  # fmt: skip
        for (a, b), (u, p), p_holm in zip(pairs, tests, adjusted)
    ]


def versus_best(groups, larger_is_better=True):
    """The group with the best median among those with at least 2 values (the first of equals),
    and the Holm-adjusted p-value of the Mann-Whitney test of each other such group against it
    (the correction over those tests): (best name, {name: adjusted p}). Groups with fewer than 2
    values are left out; with no group of 2, or no finite median among them, (None, {})."""
    samples = {name: sample(values, name) for name, values in groups.items() if len(values) >= 2}
    medians = {name: float(np.median(values)) for name, values in samples.items()}
    if not any(math.isfinite(median) for median in medians.values()):
        return None, {}
    sign = 1 if larger_is_better else -1
    best = max(medians, key=lambda name: sign * medians[name])
    others = [name for name in samples if name != best]
    p = [mann_whitney(samples[name], samples[best])[1] for name in others]
    return best, dict(zip(others, holm(p).tolist()))


def runtime_ecdf(evaluations_to_target):
    """The runtime distribution of a group of runs (as COCO draws them): x, the distinct
    evaluation counts at which runs reached the target, ascending, and y, the fraction of ALL runs
    that had reached it within x evaluations. A run that never reached it (None) counts in the
    denominator only, so y ends below 1 unless every run reached the target; x and y are empty if
    none did."""
    runs = list(evaluations_to_target)
    if not runs:
        raise AnalysisError("a runtime distribution needs at least one run")
    reached = [count for count in runs if count is not None]
    if any(not math.isfinite(count) or count < 0 for count in reached):
        raise AnalysisError(f"evaluation counts must be finite and non-negative, got {reached}")
    x, counts = np.unique(np.asarray(reached, dtype=float), return_counts=True)
    return x, np.cumsum(counts) / len(runs)


"""Counting statistics of the trials: Wilson score intervals and Fisher's exact test.

Both are written out here (a few lines each) rather than taken from scipy, which stays a
test-only dependency; the tests check them against ``scipy.stats``.

* Wilson (1927) score interval of a proportion k/n at confidence ``1 - alpha``:
  ``(p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)``, z the normal quantile; the same as
  ``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``.
* Fisher's exact test of a 2x2 table, two-sided as scipy computes it: the sum of the
  hypergeometric probabilities of every table with the same margins that is no more likely
  than the observed one (with scipy's relative tolerance of 1e-7).
"""

from __future__ import annotations

import math
from statistics import NormalDist

from ilcrot._internal.validate import integer

__all__ = ["wilson_interval", "fisher_exact"]


def _count(name: str, value: object) -> int:
    return integer(name, value, 0)


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of ``successes / n``.

    Parameters
    ----------
    successes, n : int
        Successes and trials, ``0 <= successes <= n``, ``n >= 1``.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    (float, float)
        Lower and upper bound of the success proportion.
    """
    k, m = _count("successes", successes), _count("n", n)
    if m < 1 or k > m:
        raise ValueError(f"successes, n: expected 0 <= successes <= n and n >= 1, got {k} of {m}")
    if isinstance(confidence, bool) or not isinstance(confidence, (int, float)) or not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a level in (0, 1), got {confidence!r}")
    z = NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / m
    denom = 1.0 + z * z / m
    centre = (p + z * z / (2.0 * m)) / denom
    half = z * math.sqrt(p * (1.0 - p) / m + z * z / (4.0 * m * m)) / denom
    # exact at the ends (0 of n: the lower bound is 0; n of n: the upper is 1), not off by rounding
    return (0.0 if k == 0 else max(0.0, centre - half)), (1.0 if k == m else min(1.0, centre + half))


def _log_pmf(x: int, row1: int, col1: int, total: int) -> float:
    """log P(X = x) for the count in the first cell of a table with the given margins."""

    def log_comb(a: int, b: int) -> float:
        return math.lgamma(a + 1) - math.lgamma(b + 1) - math.lgamma(a - b + 1)

    return log_comb(row1, x) + log_comb(total - row1, col1 - x) - log_comb(total, col1)


def fisher_exact(table: tuple[tuple[int, int], tuple[int, int]] | list[list[int]]) -> float:
    """Two-sided p-value of Fisher's exact test of the 2x2 table ``[[a, b], [c, d]]``.

    Rows are the groups (e.g. arms), columns the outcome (e.g. success, failure).
    """
    try:
        (a, b), (c, d) = table
    except (TypeError, ValueError):
        raise ValueError(f"table: expected a 2x2 table of counts [[a, b], [c, d]], got {table!r}") from None
    a, b, c, d = (_count(f"table[{i}]", v) for i, v in enumerate((a, b, c, d)))
    row1, col1, total = a + b, a + c, a + b + c + d
    if total == 0:
        return 1.0
    lo, hi = max(0, col1 - (total - row1)), min(row1, col1)
    observed = _log_pmf(a, row1, col1, total)
    # scipy counts every table at most as probable as the observed one, with a 1e-7 relative slack
    limit = observed + math.log1p(1e-7)
    p = sum(math.exp(lp) for x in range(lo, hi + 1) if (lp := _log_pmf(x, row1, col1, total)) <= limit)
    return min(1.0, p)

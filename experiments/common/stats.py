"""The statistics the experiments report (scipy.stats): Student-t intervals, median CIs from
order statistics, Holm's adjustment, the log-rank and Mann-Whitney tests."""

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from horde._types import FloatArray


def t_quantile(n: int, confidence: float = 0.95) -> float:
    """t_{(1+c)/2, n−1}: the Student-t quantile of a two-sided interval over n values."""
    return float(stats.t.ppf(0.5 + confidence / 2, n - 1))


def t_half_width(values: ArrayLike, confidence: float = 0.95) -> float:
    """Half-width of the Student-t interval for the mean of ``values``, t_{(1+c)/2, n−1} · s / √n
    (s with ddof = 1)."""
    x = np.asarray(values, dtype=np.float64)
    n = x.shape[0]
    if n < 2:
        raise ValueError(f"a t-interval needs at least 2 values; got {n}")
    return t_quantile(n, confidence) * float(x.std(ddof=1)) / math.sqrt(n)


def mean_ci(x: Sequence[float]) -> tuple[float | None, list[float] | None]:
    """Mean and 95 % t-interval; the interval is None for fewer than 2 values (one value has no
    spread to estimate: no interval, not a zero-width one), both None for none."""
    a = np.asarray(x, dtype=np.float64)
    if a.size == 0:
        return None, None
    m = float(a.mean())
    if a.size < 2:
        return m, None
    half = t_half_width(a)
    return m, [m - half, m + half]


def median_ci(x: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Median over axis 1 of ``x`` (T, n) and its distribution-free 95 % CI from order
    statistics: the k-th smallest and largest values with k from Binomial(n, 1/2)."""
    n = x.shape[1]
    srt = np.sort(x, axis=1)
    lo = max(int(stats.binom.ppf(0.025, n, 0.5)) - 1, 0)
    hi = min(int(stats.binom.isf(0.025, n, 0.5)), n - 1)
    return np.median(x, axis=1), srt[:, lo], srt[:, hi]


def holm(p_values: dict[str, float | None]) -> dict[str, float | None]:
    """Holm's step-down adjustment over the family ``p_values`` (None: no test, left out):
    the i-th smallest of m p-values becomes max_{j ≤ i} min(1, (m − j + 1) p_(j))."""
    known = sorted((p, k) for k, p in p_values.items() if p is not None)
    out: dict[str, float | None] = dict.fromkeys(p_values)  # in the family's order
    running = 0.0
    for i, (p, k) in enumerate(known):
        running = max(running, min(1.0, (len(known) - i) * p))
        out[k] = running
    return out


def logrank(a: Sequence[int | None], b: Sequence[int | None], horizon: int) -> dict[str, Any]:
    """Log-rank test of two samples of convergence times; None is censored at ``horizon``."""
    if all(s is None for s in (*a, *b)):
        return {"statistic": None, "p_value": None}
    samples = [
        stats.CensoredData(
            uncensored=[float(s) for s in x if s is not None],
            right=[float(horizon)] * sum(s is None for s in x),
        )
        for x in (a, b)
    ]
    res = stats.logrank(*samples)
    return {"statistic": float(res.statistic), "p_value": float(res.pvalue)}


def mannwhitney_p(a: Sequence[float], b: Sequence[float]) -> float:
    """The two-sided Mann-Whitney U test's p-value for samples ``a`` and ``b``."""
    return float(stats.mannwhitneyu(a, b).pvalue)

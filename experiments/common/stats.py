"""The statistics the experiments report (scipy.stats): Student-t intervals, median CIs from
order statistics, Holm's adjustment, the log-rank, Mann-Whitney and paired sign tests,
Kaplan–Meier medians, restricted means, bootstrap intervals of ratios and cluster-bootstrap
intervals of statistics over clustered values."""

import math
import warnings
from collections.abc import Callable, Sequence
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
    """Log-rank test of two samples of convergence times; None is censored at ``horizon``.
    No test (None, None) when every time is censored, or when the statistic's variance is 0
    (every event at one time, where scipy divides by zero)."""
    if all(s is None for s in (*a, *b)):
        return {"statistic": None, "p_value": None}
    samples = [
        stats.CensoredData(
            uncensored=[float(s) for s in x if s is not None],
            right=[float(horizon)] * sum(s is None for s in x),
        )
        for x in (a, b)
    ]
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.logrank(*samples)
    if not (math.isfinite(res.statistic) and math.isfinite(res.pvalue)):
        return {"statistic": None, "p_value": None}
    return {"statistic": float(res.statistic), "p_value": float(res.pvalue)}


def mannwhitney_p(a: Sequence[float], b: Sequence[float]) -> float:
    """The two-sided Mann-Whitney U test's p-value for samples ``a`` and ``b``."""
    return float(stats.mannwhitneyu(a, b).pvalue)


def _censored(steps: Sequence[int | None], horizon: int) -> stats.CensoredData:
    """Convergence times as scipy's CensoredData: None is right-censored at ``horizon``."""
    done = [float(s) for s in steps if s is not None]
    if any(s > horizon for s in done):
        raise ValueError(f"a convergence time exceeds the horizon {horizon}: {max(done)}")
    return stats.CensoredData(uncensored=done, right=[float(horizon)] * (len(steps) - len(done)))


def km_median(steps: Sequence[int | None], horizon: int) -> dict[str, Any]:
    """Kaplan–Meier median time to converge and its 95 % interval (scipy.stats.ecdf, log-log
    band), with None for a robot censored at ``horizon``.

    Ŝ(t) = Π_{t_i ≤ t} (1 − d_i/n_i); the median is the first event time with Ŝ(t) ≤ ½, and the
    interval's ends are the first times at which the band's lower and upper curves reach ½
    (Brookmeyer & Crowley 1982). An end the data do not reach within the horizon is None: the
    median (or its upper end) is then only known to exceed ``horizon``.
    """
    if len(steps) == 0:
        raise ValueError("km_median needs at least one convergence time; got none")
    if all(s is None for s in steps):
        return {"median": None, "ci95": [None, None], "horizon": horizon}
    sf = stats.ecdf(_censored(steps, horizon)).sf
    with warnings.catch_warnings():  # undefined where Ŝ is 0 or 1: the band is Ŝ there
        warnings.simplefilter("ignore", RuntimeWarning)
        band = sf.confidence_interval(0.95, method="log-log")
    t, s = sf.quantiles, sf.probabilities
    low = np.where(np.isnan(band.low.probabilities), s, band.low.probabilities)
    high = np.where(np.isnan(band.high.probabilities), s, band.high.probabilities)

    def first_at_half(curve: FloatArray) -> float | None:
        hit = np.nonzero(curve <= 0.5)[0]
        return float(t[hit[0]]) if hit.size else None

    return {
        "median": first_at_half(s),
        "ci95": [first_at_half(low), first_at_half(high)],
        "horizon": horizon,
    }


def restricted_means(
    steps: Sequence[int | None], horizon: int, at: Sequence[int]
) -> dict[str, float]:
    """The restricted mean time to converge, E[min(T, h)], at each horizon h in ``at``: a robot
    censored at ``horizon`` counts as h, exact for every h ≤ ``horizon`` (a larger h is not known
    from these data and is refused)."""
    for h in at:
        if not 0 < h <= horizon:
            raise ValueError(f"a restricted mean's horizon must be in (0, {horizon}]; got {h}")
    x = np.array([horizon if s is None else s for s in steps], dtype=np.float64)
    return {str(h): float(np.minimum(x, h).mean()) for h in at}


def paired_sign_test(a: Sequence[int | None], b: Sequence[int | None]) -> dict[str, Any]:
    """Paired sign test of convergence times of two behaviours or learners run on the same
    robots (the same random numbers): for each robot the one that converged first wins (a
    censored time, None, loses to any time; two censored or equal times tie). Under H₀ each
    untied robot is a win for ``a`` with probability ½: two-sided exact binomial test."""
    if len(a) != len(b):
        raise ValueError(f"a paired test needs as many robots in a as in b; got {len(a)}, {len(b)}")
    inf = float("inf")
    x = [inf if s is None else float(s) for s in a]
    y = [inf if s is None else float(s) for s in b]
    wins_a = sum(u < v for u, v in zip(x, y, strict=True))
    wins_b = sum(v < u for u, v in zip(x, y, strict=True))
    n = wins_a + wins_b
    p = float(stats.binomtest(wins_a, n, 0.5).pvalue) if n else None
    return {"wins_a": wins_a, "wins_b": wins_b, "ties": len(a) - n, "p_value": p}


def bootstrap_ratio_ci(
    a: Sequence[float], b: Sequence[float], seed: int, paired: bool, n_resamples: int = 9999
) -> list[float]:
    """95 % percentile-bootstrap interval (scipy.stats.bootstrap) of mean(a) / mean(b); paired
    resamples robots, keeping each robot's a and b together."""
    x, y = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if x.size < 2 or y.size < 2:
        raise ValueError(f"a bootstrap interval needs >= 2 values each; got {x.size}, {y.size}")

    def ratio(u: FloatArray, v: FloatArray, axis: int = -1) -> FloatArray:
        return np.asarray(np.mean(u, axis=axis) / np.mean(v, axis=axis))

    res = stats.bootstrap(
        (x, y), ratio, paired=paired, vectorized=True, n_resamples=n_resamples,
        method="percentile", rng=np.random.default_rng(seed),
    )  # fmt: skip
    return [float(res.confidence_interval.low), float(res.confidence_interval.high)]


def cluster_bootstrap_ci(
    values: ArrayLike,
    statistic: Callable[[FloatArray], FloatArray],
    seed: int,
    n_resamples: int = 9999,
    confidence: float = 0.95,
) -> list[float]:
    """Percentile-bootstrap interval of ``statistic`` over values that come in clusters: rows of
    ``values`` (n_clusters, cluster_size) are the clusters (a sensor's demons at every timescale,
    which share its readings and so are not independent), and each resample draws n_clusters
    whole rows with replacement (numpy's default_rng(``seed``), so the interval is the same run
    to run). ``statistic`` maps resamples (B, n_clusters · cluster_size) to (B,) along axis 1,
    e.g. ``lambda x: np.median(x, axis=1)``. Returns the (1 ∓ confidence)/2 quantiles of the
    n_resamples statistics (numpy's linear interpolation)."""
    x = np.asarray(values, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 2 or x.shape[1] < 1:
        raise ValueError(
            f"values must be (n_clusters >= 2, cluster_size >= 1); got shape {x.shape}"
        )
    if not np.isfinite(x).all():
        raise ValueError("values must be finite; got a NaN or an infinity")
    if n_resamples < 1 or not 0.0 < confidence < 1.0:
        raise ValueError(
            f"n_resamples must be >= 1 and confidence in (0, 1); got {n_resamples}, {confidence}"
        )
    n_clusters = x.shape[0]
    drawn = np.random.default_rng(seed).integers(0, n_clusters, size=(n_resamples, n_clusters))
    resampled = np.asarray(statistic(x[drawn].reshape(n_resamples, -1)), dtype=np.float64)
    if resampled.shape != (n_resamples,):
        raise ValueError(
            f"statistic must map (B, N) to (B,); got shape {resampled.shape} for B = {n_resamples}"
        )
    tail = (1.0 - confidence) / 2.0
    low, high = np.quantile(resampled, [tail, 1.0 - tail])
    return [float(low), float(high)]

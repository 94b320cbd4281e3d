"""Statistics over seeds: mean ± std per controller, paired differences between controllers.

Runs of different controllers on the same seed share the same disturbance realisation (same
encoder phases, same noise draws), so controllers are compared by *paired* differences
``d_i = metric(B, seed_i) - metric(A, seed_i)``: the mean difference with a Student-t and a
bootstrap (percentile, fixed seed) 95 % confidence interval, and the Wilcoxon signed-rank test
of "the median difference is 0" (scipy.stats).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import stats as sps

FloatArray = npt.NDArray[np.float64]

#: Bootstrap resamples and its generator seed (results are reproducible).
BOOTSTRAP_N = 5000
BOOTSTRAP_SEED = 12345


@dataclass(frozen=True)
class Summary:
    """Mean, sample standard deviation (ddof 1; NaN for one value) and counts over seeds."""

    mean: float
    std: float
    n: int  #: finite values used
    n_missing: int  #: NaN values (e.g. never settled)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def summarize(values: list[float | None] | FloatArray) -> Summary:
    """`Summary` of the finite values (None and NaN are counted as missing)."""
    a = np.array([math.nan if v is None else float(v) for v in values], dtype=np.float64)
    ok = a[np.isfinite(a)]
    n = len(ok)
    mean = float(np.mean(ok)) if n else math.nan
    std = float(np.std(ok, ddof=1)) if n > 1 else math.nan  # one value: no spread to tell
    return Summary(mean, std, n, int(len(a) - n))


@dataclass(frozen=True)
class Paired:
    """Paired difference B − A over the seeds where both are finite.

    Attributes
    ----------
    mean_diff : float
        Mean of B − A (negative: B has the smaller metric).
    ci_t : tuple of float
        Student-t confidence interval of the mean difference.
    ci_boot : tuple of float
        Bootstrap percentile interval of the mean difference.
    p_wilcoxon : float
        Two-sided Wilcoxon signed-rank p-value (1.0 when every difference is 0; NaN with fewer
        than 2 pairs).
    p_t : float
        Two-sided paired t-test p-value.
    n : int
        Pairs used.
    level : float
        Confidence level.
    rel_change : float
        mean_diff / mean(A) (NaN when mean(A) is 0).
    """

    mean_diff: float
    ci_t: tuple[float, float]
    ci_boot: tuple[float, float]
    p_wilcoxon: float
    p_t: float
    n: int
    level: float
    rel_change: float

    def verdict(self, lower_is_better: bool = True) -> str:
        """``"B better"``, ``"A better"`` or ``"no significant difference"`` from the t CI."""
        lo, hi = self.ci_t
        if not (math.isfinite(lo) and math.isfinite(hi)):
            return "not enough data"
        if hi < 0:
            return "B better" if lower_is_better else "A better"
        if lo > 0:
            return "A better" if lower_is_better else "B better"
        return "no significant difference"

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["ci_t"] = list(self.ci_t)
        d["ci_boot"] = list(self.ci_boot)
        return d


def paired(
    a: list[float | None] | FloatArray,
    b: list[float | None] | FloatArray,
    level: float = 0.95,
    n_boot: int = BOOTSTRAP_N,
    seed: int = BOOTSTRAP_SEED,
) -> Paired:
    """Paired comparison of B against A (same seeds, same order).

    Parameters
    ----------
    a, b : sequence of float
        The metric per seed for controller A and B (None/NaN pairs are dropped).
    level : float
        Confidence level of both intervals.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Bootstrap generator seed.
    """
    x = np.array([math.nan if v is None else float(v) for v in a], dtype=np.float64)
    y = np.array([math.nan if v is None else float(v) for v in b], dtype=np.float64)
    if len(x) != len(y):
        raise ValueError(f"paired samples differ in length: {len(x)} and {len(y)}")
    ok = np.isfinite(x) & np.isfinite(y)
    d = y[ok] - x[ok]
    n = len(d)
    nan2 = (math.nan, math.nan)
    if n == 0:
        return Paired(math.nan, nan2, nan2, math.nan, math.nan, 0, level, math.nan)
    mean = float(np.mean(d))
    mean_a = float(np.mean(x[ok]))
    rel = mean / mean_a if mean_a != 0 else math.nan
    if n < 2:
        return Paired(mean, nan2, nan2, math.nan, math.nan, n, level, rel)
    sd = float(np.std(d, ddof=1))
    if sd == 0.0:
        ci_t = (mean, mean)
        p_t = 1.0 if mean == 0 else 0.0
    else:
        se = sd / math.sqrt(n)
        half = float(sps.t.ppf(0.5 + level / 2, n - 1)) * se
        ci_t = (mean - half, mean + half)
        # the one-sample t test of mean 0, from its statistic (ttest_1samp's value, without
        # its input checks: the envelope makes thousands of these)
        p_t = float(2.0 * sps.t.sf(abs(mean / se), n - 1))
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, n, size=(n_boot, n))
    boots = np.mean(d[idx], axis=1)
    alpha = (1 - level) / 2
    ci_b = (float(np.quantile(boots, alpha)), float(np.quantile(boots, 1 - alpha)))
    if np.all(d == 0):
        p_w = 1.0
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", (RuntimeWarning, UserWarning))
            p_w = float(sps.wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)
    return Paired(mean, ci_t, ci_b, p_w, p_t, n, level, rel)

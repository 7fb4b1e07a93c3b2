"""Confidence intervals of a mean that respect the bound of a non-negative quantity.

Deliveries, times and EI are never negative, but a Student-t interval of a small or
skewed sample of them can reach below zero (the game's [-1.11, 3.78] s of a time).
:func:`mean_interval` gives the t interval when it stays within the data's bound, and
otherwise the percentile bootstrap interval of the mean, which lies within the range of
the resampled means and so never crosses zero for non-negative data (scipy's
``stats.bootstrap``, 9,999 resamples from a fixed seed: the same sample gives the same
interval).  Pure: numpy and scipy only.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

__all__ = ["Interval", "mean_interval", "BOOTSTRAP_RESAMPLES"]

BOOTSTRAP_RESAMPLES = 9999
_SEED = 20100503  # the bootstrap's resampling stream: fixed, so reports are reproducible


class Interval(NamedTuple):
    lo: float
    hi: float
    method: str  # "t" (Student t, n - 1 df) or "bootstrap" (percentile, of the mean)


def mean_interval(values: Sequence[float] | np.ndarray, level: float = 0.95) -> Interval:
    """The interval of the mean of ``values`` at ``level``; (nan, nan) below 2 values.

    A sample with no negative value is taken to be of a non-negative quantity: when its
    t interval would reach below 0, the bootstrap interval is given instead."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    n = int(v.size)
    if n < 2:
        return Interval(float("nan"), float("nan"), "t")
    mean, sd = float(v.mean()), float(v.std(ddof=1))
    half = float(stats.t.ppf(0.5 + level / 2, n - 1)) * sd / math.sqrt(n)
    lo, hi = mean - half, mean + half
    if lo >= 0 or float(v.min()) < 0 or sd == 0:
        return Interval(lo, hi, "t")
    res = stats.bootstrap((v,), np.mean, confidence_level=level, n_resamples=BOOTSTRAP_RESAMPLES,
                          method="percentile", vectorized=True,
                          random_state=np.random.default_rng(_SEED))
    return Interval(float(res.confidence_interval.low), float(res.confidence_interval.high),
                    "bootstrap")

"""``np.median`` and ``np.percentile`` of float samples, the same values at a fraction of the cost.

numpy's median partitions the samples at three places (the middle pair
and the last one, to see NaN) and its percentile at four, which costs
several times one partition (for 5,000 samples about 0.2 ms and 0.3 ms
against 0.03 ms).  A median or a percentile needs two neighbouring order
statistics only: one partition at the upper one, whose lower neighbour is
the largest sample before it.  The values are the same order statistics,
combined by the same arithmetic (numpy's mean of the middle pair, its
linear interpolation ``_lerp``), so the results are bit for bit numpy's;
``tests/test_quantiles.py`` compares them.  Anything but float samples
(or an empty array) goes to numpy itself.
"""

from __future__ import annotations

import math

import numpy as np


def _samples(x: np.ndarray) -> np.ndarray | None:
    """``x`` flattened when it is a non-empty float64 array, else None (numpy's own path)."""
    a = np.asarray(x)
    if a.dtype != np.float64 or a.size == 0:
        return None
    return a.reshape(-1)


def _pair(a: np.ndarray, k: int) -> tuple[float, float] | None:
    """The order statistics ``k - 1`` and ``k`` of ``a`` (1-D, ``1 <= k < len(a)``), NaNs when ``a`` has a NaN.

    None when either is zero: 0.0 and -0.0 compare equal, so which of them
    a partition puts there depends on how it partitions (numpy's own
    answer is then taken).
    """
    p = np.partition(a, k)
    if np.isnan(p[k:]).any():  # numpy sorts NaN last: one is at k or after it
        return math.nan, math.nan
    lo, hi = float(p[:k].max()), float(p[k])
    if lo == 0.0 or hi == 0.0:
        return None
    return lo, hi


def median(x: np.ndarray) -> float:
    """``float(np.median(x))`` of float64 samples ``x`` (any shape, flattened), pixels or whatever ``x`` holds.

    The middle sample of an odd count, else the mean of the middle pair
    (``(a + b) / 2``, as numpy's mean of two); NaN if any sample is NaN.
    A zero at the middle and a single sample go to numpy.
    """
    a = _samples(x)
    if a is None:
        return float(np.median(x))
    n = a.shape[0]
    if n == 1:
        return float(np.median(a))
    k = n // 2
    pair = _pair(a, k)
    if pair is None:
        return float(np.median(a))
    lo, hi = pair
    if n % 2 == 1:
        return hi
    return (lo + hi) / 2.0


def median_columns(x: np.ndarray) -> np.ndarray:
    """``np.median(x, axis=0)`` of float64 samples ``x``, shape (n, d); returns shape (d,)."""
    a = np.asarray(x)
    if a.ndim != 2 or a.dtype != np.float64 or a.shape[0] == 0:
        return np.median(x, axis=0)
    return np.array([median(a[:, c]) for c in range(a.shape[1])])


def percentile(x: np.ndarray, q: float) -> float:
    """``float(np.percentile(x, q))`` (method ``linear``) of float64 samples ``x`` (flattened), ``q`` in [0, 100].

    numpy's virtual index ``(n - 1) q / 100``, its two neighbouring order
    statistics and its interpolation: ``a + (b - a) g`` for a fraction
    ``g`` below one half, ``b - (b - a)(1 - g)`` from one half on.  NaN if
    any sample is NaN.  The ends (``q`` 0 or 100, one sample) and a zero
    at the index go to numpy.
    """
    a = _samples(x)
    if a is None or not isinstance(q, (int, float)) or not 0 <= q <= 100:
        return float(np.percentile(x, q))
    n = a.shape[0]
    vi = (n - 1) * (q / 100)
    if not 0 <= vi < n - 1:  # the ends: numpy's own (rarely asked for)
        return float(np.percentile(a, q))
    prev = math.floor(vi)
    nxt = prev + 1
    g = vi - prev
    pair = _pair(a, nxt)
    if pair is None:
        return float(np.percentile(a, q))
    lo, hi = pair
    if math.isnan(lo) or math.isnan(hi):
        return math.nan
    d = hi - lo
    return hi - d * (1 - g) if g >= 0.5 else lo + d * g


__all__ = ["median", "median_columns", "percentile"]

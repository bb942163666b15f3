"""numba kernel of :func:`retime.follow.still_tolerance` (the noiseless turn's still samples), for
:mod:`retime.follow_kernels`; the same arithmetic as the numpy function, so the two paths agree bit for bit."""

from __future__ import annotations

import numpy as np

from retime.jit import njit_cached


@njit_cached
def still_tolerance(top, quiet, level):  # pragma: no cover - compiled
    # retime.follow.still_tolerance
    s = np.sort(top)[::-1]
    n = s.shape[0]
    distinct, end, stepped = 1, s[n - 1], False
    for i in range(1, n):
        gap = s[i - 1] - s[i]
        if gap > 1e-9:
            distinct += 1
        if gap > 0.5 * level and not stepped:
            end, stepped = s[i - 1], True
    if distinct > 0.5 * n:
        return quiet
    return (s[0] - end) + quiet

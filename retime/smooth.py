"""Gaussian smoothing along a path's samples: scipy's ``gaussian_filter1d`` (``axis=0``, mode ``nearest``), faster.

scipy correlates each output sample with the kernel in turn, a chain of
dependent additions per sample (about 1 ms for a 5,000-sample take at a
40 ms window).  The compiled kernel here does the very same additions in
the same order for every sample (scipy's symmetric-kernel loop:
``x[i] w[0]``, then ``+= (x[i - k] + x[i + k]) w[k]`` for ``k`` from the
kernel's edge inwards, over a line extended by its end values) but runs
the samples side by side, two kernel weights a pass, so the result is
scipy's bit for bit (``tests/test_smooth.py``) at a fraction of the time.
The weights are scipy's (its ``_gaussian_kernel1d`` formula, with numpy).
Without numba, or for anything but float64 points of shape (n, d), scipy
itself runs.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from retime.jit import compiled, njit_cached

_EPS = float(np.finfo(np.float64).eps)  # scipy's DBL_EPSILON


def gaussian_weights(sigma: float, truncate: float = 4.0) -> np.ndarray:
    """The correlation weights ``gaussian_filter1d`` uses for ``sigma`` (samples), shape (2 r + 1,), r its radius."""
    lw = int(truncate * float(sigma) + 0.5)
    sigma2 = sigma * sigma
    x = np.arange(-lw, lw + 1)
    phi_x = np.exp(-0.5 / sigma2 * x ** 2)
    phi_x = phi_x / phi_x.sum()
    return np.ascontiguousarray(phi_x[::-1])


def _symmetric(w: np.ndarray) -> bool:
    """scipy's test for a symmetric kernel (odd length, mirrored weights within machine epsilon)."""
    r = w.shape[0] // 2
    if w.shape[0] % 2 == 0:
        return False
    return bool((np.abs(w[r + 1:] - w[:r][::-1]) <= _EPS).all())


def gaussian_rows(x: np.ndarray, sigma: float) -> np.ndarray:
    """``gaussian_filter1d(x, sigma, axis=0, mode="nearest")``, the same values.

    Parameters
    ----------
    x : ndarray, shape (n, d)
        Samples along a path (positions, any units).
    sigma : float
        Standard deviation, samples (the default truncation at 4 sigma).

    Returns
    -------
    ndarray, shape (n, d), float64
    """
    a = np.asarray(x)
    kern = compiled(_build_gauss_kernel)
    if kern is None or a.dtype != np.float64 or a.ndim != 2 or a.shape[0] == 0 or not float(sigma) > 0:
        return gaussian_filter1d(x, sigma, axis=0, mode="nearest")
    w = _weights(float(sigma))
    if w is None:  # (not symmetric: a Gaussian's weights always are)
        return gaussian_filter1d(x, sigma, axis=0, mode="nearest")
    return kern(a, w)


_WEIGHTS: dict[float, np.ndarray | None] = {}


def _weights(sigma: float) -> np.ndarray | None:
    """:func:`gaussian_weights` of ``sigma``, None where they are not symmetric; kept per ``sigma`` (do not modify).

    A retiming smooths at a few widths, the same ones take after take from
    one device (its sample interval sets them): the weights and their test
    cost more than smoothing a short stretch.
    """
    if sigma not in _WEIGHTS:
        if len(_WEIGHTS) >= 64:
            _WEIGHTS.clear()
        w = gaussian_weights(sigma)
        _WEIGHTS[sigma] = w if _symmetric(w) else None
    return _WEIGHTS[sigma]


def _build_gauss_kernel():
    @njit_cached
    def gauss_nearest(x, w):  # pragma: no cover - compiled
        # scipy's NI_Correlate1D, symmetric branch, over each column extended by its end values ("nearest");
        # a block of samples at a time (kept in the first-level cache), the weights over the block in turn, two a
        # pass (each sample's terms still added one at a time in scipy's order; half the passes over the block)
        n, d = x.shape
        r = (w.shape[0] - 1) // 2
        out = np.empty((n, d))
        buf = np.empty(n + 2 * r)
        acc = np.empty(1024)
        w0 = w[r]
        for c in range(d):
            for k in range(n + 2 * r):
                i = k - r
                if i < 0:
                    i = 0
                elif i > n - 1:
                    i = n - 1
                buf[k] = x[i, c]
            for b0 in range(0, n, 1024):
                m = min(1024, n - b0)
                for q in range(m):
                    acc[q] = buf[b0 + q + r] * w0
                jj = -r  # scipy's order of the terms: the outermost weight first
                while jj + 2 <= 0:
                    wa, wb = w[r + jj], w[r + jj + 1]
                    la = buf[b0 + r + jj:b0 + r + jj + m + 1]  # la[q], la[q + 1]: the two terms' earlier samples
                    ha = buf[b0 + r - jj - 1:b0 + r - jj + m]  # ha[q + 1], ha[q]: their later ones
                    for q in range(m):
                        a = acc[q] + (la[q] + ha[q + 1]) * wa
                        acc[q] = a + (la[q + 1] + ha[q]) * wb
                    jj += 2
                if jj < 0:
                    wj = w[r + jj]
                    lo = buf[b0 + r + jj:b0 + r + jj + m]
                    hi = buf[b0 + r - jj:b0 + r - jj + m]
                    for q in range(m):
                        acc[q] += (lo[q] + hi[q]) * wj
                for q in range(m):
                    out[b0 + q, c] = acc[q]
        return out

    return gauss_nearest


__all__ = ["gaussian_rows", "gaussian_weights"]

"""retime.smooth.gaussian_rows against scipy's gaussian_filter1d (axis 0, mode nearest), bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d

from retime.jit import numba_available, without_numba
from retime.smooth import gaussian_rows, gaussian_weights


def _cases():
    rng = np.random.default_rng(7)
    for n in (1, 2, 3, 9, 255, 256, 257, 1000, 5000):
        for d in (1, 2, 3):
            x = rng.normal(size=(n, d)) * 300.0 + 50.0
            if n > 4:
                x[n // 2 : n // 2 + 3] = x[n // 2]  # a still stretch
            yield x
    t = np.linspace(0, 3, 2000)
    yield np.column_stack([600 + 400 * np.cos(t), 300 + 200 * np.sin(3 * t)])  # a smooth stroke


@pytest.mark.parametrize("sigma", [0.3, 0.5, 1.0, 1.5, 2.75, 13.33, 40.0, 3000.0])
def test_same_as_scipy(sigma):
    for x in _cases():
        want = gaussian_filter1d(x, sigma, axis=0, mode="nearest")
        got = gaussian_rows(x, sigma)
        assert got.dtype == want.dtype and got.shape == want.shape
        assert got.tobytes() == want.tobytes(), (x.shape, sigma)


def test_weights_are_scipys():
    # the weights scipy correlates with: a unit impulse in the middle of a long line gives them back
    for sigma in (0.5, 1.5, 13.33):
        w = gaussian_weights(sigma)
        r = w.shape[0] // 2
        x = np.zeros((4 * r + 3, 1))
        x[2 * r + 1, 0] = 1.0
        got = gaussian_filter1d(x, sigma, axis=0, mode="nearest")[r + 1 : 3 * r + 2, 0]
        assert np.array_equal(got[::-1], w)


def test_numpy_path_is_scipy():
    x = np.random.default_rng(3).normal(size=(500, 2))
    with without_numba():
        assert gaussian_rows(x, 2.0).tobytes() == gaussian_filter1d(x, 2.0, axis=0, mode="nearest").tobytes()
    xi = np.arange(20, dtype=np.int64).reshape(10, 2)  # not float64: scipy's own
    assert np.array_equal(gaussian_rows(xi, 1.0), gaussian_filter1d(xi, 1.0, axis=0, mode="nearest"))


@pytest.mark.skipif(not numba_available(), reason="numba not installed")
def test_kernel_runs():
    from retime.jit import compiled
    from retime.smooth import _build_gauss_kernel

    assert compiled(_build_gauss_kernel) is not None

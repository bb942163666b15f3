"""retime.quantiles against numpy's median and percentile, bit for bit."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from retime.quantiles import median, median_columns, percentile

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy's own, on the samples with inf


def _bits(v: float) -> bytes:
    return struct.pack("<d", float(v))


def _samples(rng: np.random.Generator) -> list[np.ndarray]:
    out = []
    for n in (1, 2, 3, 4, 5, 7, 8, 20, 21, 776, 999, 1000, 5000):
        out.append(rng.normal(size=n))
        out.append(np.round(rng.normal(size=n), 1))  # many ties
        out.append(rng.exponential(size=n) * 1e-300)  # subnormal spacing
        v = rng.normal(size=n) * 1e3
        v[rng.integers(0, n, size=max(1, n // 10))] = 0.0
        v[: n // 3] *= -0.0  # signed zeros among the rest
        out.append(v)
    for n in (1, 2, 6, 9, 500):
        v = rng.normal(size=n)
        v[rng.integers(0, n)] = np.nan
        out.append(v)
        w = rng.normal(size=n)
        w[rng.integers(0, n)] = np.inf
        w[rng.integers(0, n)] = -np.inf
        out.append(w)
    out.append(np.full(6, np.inf))
    out.append(np.array([1.0, 1.0 + 2.0 ** -52]))  # neighbours one ulp apart: the interpolation's rounding
    return out


def test_median_is_numpys():
    rng = np.random.default_rng(1)
    for x in _samples(rng):
        assert _bits(median(x)) == _bits(np.median(x)), x.shape
        assert _bits(median(x.reshape(-1, 1))) == _bits(np.median(x.reshape(-1, 1)))


def test_median_columns_is_numpys():
    rng = np.random.default_rng(2)
    for n in (1, 2, 5, 6, 400, 1001):
        for x in (rng.normal(size=(n, 2)), np.round(rng.normal(size=(n, 3)), 1)):
            got, want = median_columns(x), np.median(x, axis=0)
            assert got.shape == want.shape
            assert got.tobytes() == want.tobytes()


@pytest.mark.parametrize("q", [0, 5, 20, 25, 50, 90, 95, 99.5, 100, 33.3])
def test_percentile_is_numpys(q):
    rng = np.random.default_rng(3)
    for x in _samples(rng):
        assert _bits(percentile(x, q)) == _bits(np.percentile(x, q)), (x.shape, q)


def test_not_float64_goes_to_numpy():
    x = np.arange(11, dtype=np.int64)
    assert median(x) == np.median(x)
    assert percentile(x, 20) == np.percentile(x, 20)
    x32 = np.linspace(0, 1, 10, dtype=np.float32)
    assert median(x32) == float(np.median(x32))

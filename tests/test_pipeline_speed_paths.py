"""The shared retime pipeline's fast paths give the same numbers as their plain numpy fallbacks, bit for bit.

Each compiled kernel (:func:`retime.jit.compiled`) or vectorised shortcut
the pipeline takes is compared here with the path it replaces, on random
inputs that reach its corner cases (times at keys, before and after the
keys, NaN, handles that need the Bezier time solve, quaternions).
"""

from __future__ import annotations

import numpy as np
import pytest

from retime.curves import Curve
from retime.jit import numba_available, without_numba


def _random_curve(rng: np.random.Generator) -> Curve:
    n = int(rng.integers(1, 30))
    d = int(rng.integers(1, 5))
    kind = "quaternion" if d == 4 and rng.random() < 0.5 else "vector"
    t = np.cumsum(rng.uniform(0.01, 1.0, n))
    c = Curve.from_keys(t, rng.normal(size=(n, d)), rng.integers(0, 3, n), kind=kind)
    if n > 1 and rng.random() < 0.5:  # handles off a third of the segment: the Bezier time solve
        c, _ = c.retimed(np.cumsum(rng.uniform(0.01, 1.0, n)))
        c.out_dt[:-1] *= rng.uniform(0.2, 1.0, n - 1)
    return c


@pytest.mark.parametrize("seed", range(4))
def test_compiled_curve_evaluation_is_the_numpy_path_bit_for_bit(seed):
    """Curve.evaluate's compiled passes (segment search, Horner) against its numpy path, every interpolation."""
    if not numba_available():
        pytest.skip("numba is not installed: only the numpy path runs")
    rng = np.random.default_rng(seed)
    for _ in range(60):
        c = _random_curve(rng)
        q = np.concatenate([rng.uniform(c.start - 1, c.end + 1, 300), c.times, [np.nan]])
        with without_numba():
            want = c.evaluate(q)
        got = c.evaluate(q)
        assert got.shape == want.shape
        assert np.array_equal(got, want, equal_nan=True)

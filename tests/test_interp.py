"""retime.interp.interp_columns against np.interp column by column, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from retime.interp import interp_columns
from retime.jit import without_numba


def _cases():
    rng = np.random.default_rng(11)
    for m in (1, 2, 3, 5, 50, 4950):
        xp = np.cumsum(rng.random(m) + 1e-3) - 2.0
        xr = np.cumsum(np.where(rng.random(m) < 0.3, 0.0, rng.random(m)))  # repeated samples
        for x in (xp, xr):
            cols = [rng.normal(size=m) * 100, rng.normal(size=m), np.where(rng.random(m) < 0.1, np.inf, 1.0)]
            lo, hi = float(x[0]) - 1, float(x[-1]) + 1
            for q in (np.linspace(lo, hi, 777), np.sort(rng.uniform(lo, hi, 300)), rng.uniform(lo, hi, 300),
                      x.copy(), x[::-1].copy(), np.array([np.nan, x[0], x[-1], -np.inf, np.inf]), np.zeros(0)):
                yield q, x, cols


def test_same_as_numpy_interp():
    for q, xp, cols in _cases():
        want = np.column_stack([np.interp(q, xp, c) for c in cols]) if q.size else np.zeros((0, len(cols)))
        with np.errstate(invalid="ignore"):
            got = interp_columns(q, xp, cols)
        assert got.shape == want.shape
        assert got.tobytes() == want.tobytes(), (q[:5], xp.shape)


def test_numpy_path():
    q, xp = np.linspace(0, 1, 9), np.array([0.0, 0.5, 1.0])
    with without_numba():
        got = interp_columns(q, xp, [xp * 2, xp * 3])
    assert got.tobytes() == np.column_stack([np.interp(q, xp, xp * 2), np.interp(q, xp, xp * 3)]).tobytes()


@pytest.mark.parametrize("bad", ["int", "2d"])
def test_other_inputs_go_to_numpy(bad):
    xp = np.array([0.0, 1.0, 2.0])
    q = np.array([0, 1, 2]) if bad == "int" else np.linspace(0, 2, 6)
    cols = [np.array([1.0, 2.0, 4.0])] if bad == "int" else [np.array([1.0, 2.0, 4.0]), np.array([1, 2, 3])]
    want = np.column_stack([np.interp(q, xp, c) for c in cols])
    assert np.array_equal(interp_columns(q, xp, cols), want)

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


def _paths(rng: np.random.Generator):
    """A motion path and a take with still stretches (flat arc), as desired_times reads them (t and arc)."""
    from retime.paths import MotionPath, TimingPath, arc_length

    n = 400
    t = np.sort(rng.uniform(0, 10, n))
    t[0], t[-1] = 0.0, 10.0
    step = rng.uniform(0, 1, n - 1) * (rng.random(n - 1) < 0.8)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    motion = MotionPath(t, np.zeros((n, 3)), np.zeros((n, 2)), arc, None)  # type: ignore[arg-type]
    T = np.linspace(0, 8, 900)
    xy = np.cumsum(rng.normal(0, 1, (900, 2)) * (rng.random((900, 1)) < 0.7), axis=0)
    timing = TimingPath(T, xy, xy, arc_length(xy))
    return motion, timing


@pytest.mark.parametrize("seed", range(6))
def test_vectorised_desired_times_is_the_anchor_loop_bit_for_bit(seed):
    """desired_times maps every gap at once; the anchor-by-anchor loop it replaced must give the same times."""
    from retime.anchors import Anchor, _desired_times_loop, desired_times

    rng = np.random.default_rng(seed)
    motion, timing = _paths(rng)
    for _ in range(30):
        k = int(rng.integers(2, 25))
        old = np.sort(rng.choice(motion.t[1:-1], 2 * k, replace=False))
        new = np.sort(rng.uniform(0, 8, 2 * k))
        span = rng.random(k) < 0.3  # some holds, the rest points
        anchors = [Anchor(float(old[2 * i]), float(old[2 * i + 1] if span[i] else old[2 * i]), float(new[2 * i]),
                          float(new[2 * i + 1] if span[i] else new[2 * i]), "hold" if span[i] else "feature")
                   for i in range(k)]
        ends = np.array([[a.t0, a.t1] for a in anchors]).ravel()
        q = np.concatenate([rng.uniform(-1, 11, 200), ends, motion.t[rng.integers(0, 400, 50)], [np.nan]])
        want = _desired_times_loop(q, anchors, motion, timing)
        got = desired_times(q, anchors, motion, timing)
        assert np.array_equal(got, want, equal_nan=True)


@pytest.mark.parametrize("k", [1, 2, 3, 4, 9])
def test_row_norms_and_extent_are_numpys_bit_for_bit(k):
    """retime.paths.row_norms sums a column at a time; np.linalg.norm(axis=1) must give the same lengths."""
    from retime.contour import extent, row_norms

    rng = np.random.default_rng(k)
    v = rng.normal(size=(5000, k)) * rng.uniform(1e-6, 1e6, (5000, 1))
    v[:5] = 0.0
    assert np.array_equal(row_norms(v), np.linalg.norm(v, axis=1))
    assert np.array_equal(row_norms(v[::3]), np.linalg.norm(v[::3], axis=1))
    assert np.array_equal(extent(v), v.max(axis=0) - v.min(axis=0))


def test_strictly_increasing_is_the_element_loop():
    """strictly_increasing raises each value to a gap after its predecessor, as the plain loop does."""
    from retime.retime import strictly_increasing

    def loop(x, gap):
        y = x.copy()
        for i in range(1, y.shape[0]):
            if y[i] < y[i - 1] + gap:
                y[i] = y[i - 1] + gap
        return y

    rng = np.random.default_rng(3)
    for _ in range(200):
        n = int(rng.integers(0, 40))
        x = np.cumsum(rng.uniform(-0.2, 1.0, n)) * rng.uniform(0.1, 100)
        if n and rng.random() < 0.2:
            x[rng.integers(0, n)] = np.nan
        gap = float(rng.choice([0.0, 1e-9, 0.01, 1 / 24, 0.5]))
        got, want = strictly_increasing(x, gap), loop(x, gap)
        assert got.dtype == want.dtype and np.array_equal(got, want, equal_nan=True)


@pytest.mark.parametrize("seed", range(4))
def test_pairs_on_keys_is_the_pair_by_pair_loop(seed):
    """pairs_on_keys finds every key's take sample at once; the moves must be the pair-by-pair loop's."""
    from dataclasses import replace

    from retime.anchors import Anchor, pairs_on_keys
    from retime.pairs import Correspondence, Pair

    def loop(motion, timing, pairs, keys):
        at = {float(a.t0): a.T0 for a in keys}
        for k in range(1, len(pairs) - 1):
            p = pairs[k]
            T = at.get(float(motion.t[p.motion]))
            if T is None or p.pinned:
                continue
            j = int(np.clip(np.searchsorted(timing.t, T), 1, len(timing.t) - 1))
            j = j if abs(timing.t[j] - T) <= abs(timing.t[j - 1] - T) else j - 1
            if pairs[k - 1].timing < j < pairs[k + 1].timing:
                pairs[k] = replace(p, timing=j)

    rng = np.random.default_rng(seed)
    motion, timing = _paths(rng)
    moved = 0
    for _ in range(40):
        m = int(rng.integers(2, 40))
        mi = np.sort(rng.choice(np.arange(1, 399), m, replace=False))
        ti = np.sort(rng.choice(np.arange(1, 899), m, replace=False))
        pairs = [Pair(0, 0, 0)] + [Pair(int(a), int(b), 1, pinned=bool(rng.random() < 0.1)) for a, b in zip(mi, ti)]
        pairs.append(Pair(399, 899, 0))
        on = rng.random(m) < 0.6
        keys = [Anchor(float(motion.t[i]), float(motion.t[i]), float(T), float(T), "key")
                for i, T in zip(mi[on], timing.t[ti[on]] + rng.normal(0, 0.05, int(on.sum())))]
        want = list(pairs)
        loop(motion, timing, want, keys)
        corr = Correspondence(list(pairs), "auto")
        pairs_on_keys(motion, timing, corr, keys)
        assert corr.pairs == want
        moved += sum(a != b for a, b in zip(pairs, want))
    assert moved > 0

"""How much the pen shakes: the levels every reading of a take scales with.

:func:`jitter_level`
    how far the pen shakes about its own smooth course (jitter and tremor),
    the level of :mod:`retime.follow`'s turns and of :mod:`retime.stops`'
    and :mod:`retime.onsets`' rests;
:func:`stray_level`
    the most it can shake, given how far it strays from the path (a path
    traced exactly does not shake);
:func:`difference_noise`
    the sampling noise alone, from a signal's second or third differences:
    a take seen without noise shows a rest or a dwell as samples that agree
    to within it.
"""

from __future__ import annotations

import math

import numpy as np

from retime.quantiles import median, median_columns, percentile


def difference_noise(x: np.ndarray, order: int) -> float:
    """Four robust sigmas of the sampling noise of ``x`` (n,) or (n, d), from its ``order``-th differences.

    A smooth stroke sampled a few hundred times a second leaves its second
    (at rest) or third (also through a turn) differences near zero, while
    white noise of sigma ``s`` gives them a sigma of ``sqrt(C(2 order,
    order)) s`` (6 for the second, 20 for the third, under the root); the
    median absolute difference, over every axis, stands for it.  Units of
    ``x``.
    """
    d = np.abs(np.diff(x, order, axis=0))
    return 4.0 * float(np.median(d)) / (0.6745 * np.sqrt(float(math.comb(2 * order, order))))


def stray_level(X: np.ndarray, P: np.ndarray, size: float, factor: float = 3.0, floor_rel: float = 1e-4) -> float:
    """The most a pen at ``X`` can shake, given how far it strays from the path: pixels.

    A pen that shakes by ``s`` about a course on the path lies about that far
    from it, so ``factor`` robust sigmas of its distance from its matched
    points ``P`` (the median distance over 0.6745) bound its shake: a take
    within a hundredth of a pixel of the path everywhere (a path traced
    exactly) does not shake by pixels, whatever :func:`jitter_level` reads
    where the stroke bends faster than its smoothing.  A hand that strays
    from the path (drift, a loose trace) only raises the bound.  At least
    ``floor_rel`` of ``size``.

    Parameters
    ----------
    X, P : ndarray, shape (n, d)
        The take's samples and the path's points matched with them, pixels.
    size : float
        The path's size, pixels.
    """
    d = np.sqrt(np.einsum("ij,ij->i", X - P, X - P))
    return float(max(factor / 0.6745 * median(d), floor_rel * size))


def jitter_level(t: np.ndarray, points: np.ndarray, size: float, window: float = 0.04, factor: float = 3.0,
                 floor_rel: float = 1e-4, cap_rel: float = 0.01) -> float:
    """How far the pen shakes about its own smooth course: ``factor`` robust sigmas, pixels.

    The residual of the take against itself smoothed over ``window``
    seconds holds jitter and tremor (8-12 Hz) but little of the stroke;
    its median absolute deviation over the slowest fifth of the samples
    (where the smoothing hardly bends the stroke), pooled over the axes,
    is robust to the turns where the smoothing cuts a corner.  Where the
    smoothing's own bias on the bending stroke, ``(σ² / 2) x''`` to second
    order, is most of that residual (what is left of it has under a
    twenty-fifth of its mean square and a fifth of its robust spread: a
    path traced exactly, without any shake), the spread of what is left.
    Between ``floor_rel`` and ``cap_rel`` of the path's size.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds.
    points : ndarray, shape (n, d)
        Positions, pixels.
    size : float
        The path's size, pixels; the result is at least ``floor_rel`` of it.
    """
    from retime.smooth import gaussian_rows

    n = points.shape[0]
    if n < 8:
        return max(floor_rel * size, 1e-9)
    dt = median(np.diff(t))
    sig = window / dt if dt > 0 else 3.0
    sm = gaussian_rows(points, max(sig, 1.0))
    r = points - sm
    # where the pen is slowest: there the smoothing barely bends the stroke (its error grows with the
    # square of the speed), so what is left is the shake itself
    # (squared speed from central differences a column at a time: the same slowest fifth, a third the time of
    # np.gradient and a row norm over a long take)
    sq = np.zeros(n)
    cols = []
    for c in range(sm.shape[1]):
        x = np.ascontiguousarray(sm[:, c])
        cols.append(x)
        gc = np.empty(n)
        gc[1:-1] = (x[2:] - x[:-2]) / 2.0
        gc[0], gc[-1] = x[1] - x[0], x[-1] - x[-2]
        sq += gc * gc
    slow = sq <= percentile(sq, 20)
    few = np.count_nonzero(slow) < 8
    js = np.arange(n) if few else np.nonzero(slow)[0]
    rs = r if few else r[slow]
    mad = median(np.abs(rs - median_columns(rs)))
    # a take without any shake (a path traced exactly): where the smoothing's own bias on the bending stroke,
    # (σ² / 2) x'' (second differences; 0 at the ends), is most of the residual, what is left is the shake (a
    # path traced exactly at speed around tight curves read 0.6-2.5 px that was not there), where its mean square
    # is under a twenty-fifth of the residual's and its robust spread under a fifth (a tremor's wobble or a hand's
    # jitter is not a bend, and stays; without the mean-square gate a careful hand without tremor read its baked
    # corners 1.1-1.7 frames early; a path traced exactly with a cusp that fails it is left to stray_level)
    jc = np.minimum(np.maximum(js, 1), n - 2)
    ends = (js == 0) | (js == n - 1)
    bend = np.column_stack([np.where(ends, 0.0, x[jc + 1] - 2.0 * x[jc] + x[jc - 1]) for x in cols])
    rc = rs + bend * (0.5 * max(sig, 1.0) ** 2)
    if float(np.vdot(rc, rc)) < 0.04 * float(np.vdot(rs, rs)):
        mad_c = median(np.abs(rc - median_columns(rc)))
        mad = mad_c if mad_c < 0.2 * mad else mad
    return float(np.clip(factor * 1.4826 * mad, floor_rel * size, cap_rel * size))

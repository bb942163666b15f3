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
    to within it;
:func:`tremor_level` and :func:`tremor_sigma`
    a hand's tremor, the narrow peak that physiological tremor (8-12 Hz)
    makes in the spectrum of the pen's way off the path, and the least
    smoothing that leaves :data:`TREMOR_LEFT` of it: :mod:`retime.follow`
    reads a trembling hand's turns on the take so smoothed.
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


#: physiological tremor's band, Hz: 8-12 Hz (Elble & Koller, *Tremor*, 1990) and a bin of the spectrum either side
TREMOR_BAND = (7.0, 13.0)
#: the spectrum either side of the band that a tremor's peak stands out of, Hz
TREMOR_FLANKS = ((3.0, 6.0), (15.0, 25.0))
#: least sample rate, Hz, and least count of half-overlapping segments of about a second, to see a tremor in
TREMOR_RATE = 100.0
TREMOR_SEGMENTS = 4
TREMOR_SEGMENTS_MAX = 64
#: a tremor's band holds at least this many times the power the flanks' trend puts there, and over few segments
#: at least ``1 + TREMOR_CHANCE / sqrt(segments)`` times (above what a median of so few shows by chance)
TREMOR_PEAK = 2.0
TREMOR_CHANCE = 3.0
#: the spectrum is averaged over this many Hz before the trend is fitted: lines a regular stroke makes merge
TREMOR_SPREAD = 2.0
#: the tremor a trembling hand's turns are read with (:func:`tremor_sigma`), pixels RMS, and its frequency, Hz
TREMOR_LEFT = 0.05
TREMOR_HZ = 10.0


def tremor_level(t: np.ndarray, r: np.ndarray, dt: float | None = None) -> float:
    """RMS of a hand's tremor in the signal ``r`` (its units, pixels), or 0 where none shows.

    A hand trembles at 8-12 Hz: a narrow peak in the power spectrum of the
    pen's way off the path (``r``: the cross-track offset from the matched
    path points; the stroke's own shape is not in it), where a hook at a
    turn, a loose hand's slow wobble or a sensor's noise spread their
    power smoothly over the frequencies.

    The spectrum is the median of the periodograms of half-overlapping
    Hann-windowed segments of about a second (at most
    :data:`TREMOR_SEGMENTS_MAX`, spread over the take), resampled on the
    median interval and averaged over :data:`TREMOR_SPREAD` Hz.  What the
    band would hold without a tremor is the trend of :data:`TREMOR_FLANKS`
    (a quadratic in log power over log frequency, and no lower than the
    flank above the band).  A tremor shows where the band holds at least
    :data:`TREMOR_PEAK` times the trend (more over few segments:
    :data:`TREMOR_CHANCE`).  Its RMS is then the spread of the band's own
    signal where it is typical (1.4826 median absolute deviations: a
    tremor lasts the take, a turn's hook is a burst), less the trend's
    part of the band.  None is looked for below :data:`TREMOR_RATE` or
    over fewer than :data:`TREMOR_SEGMENTS` segments (about 2.5 s at
    125 Hz, 3.2 s at 200 Hz).

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds, increasing.
    r : ndarray, shape (n,)
        The signal at those times.
    dt : float, optional
        The median interval of ``t``, seconds, if the caller has it.

    Returns
    -------
    float
        RMS of the tremor, units of ``r`` (0: no tremor seen).
    """
    n = t.shape[0]
    if n < 8:
        return 0.0
    if dt is None:
        dt = median(np.diff(t))
    if not dt > 0 or 1.0 / dt < TREMOR_RATE:
        return 0.0
    m = int(2 ** round(math.log2(1.0 / dt)))  # (samples a segment: about a second)
    n_u = int((t[-1] - t[0]) / dt) + 1
    hop = m // 2
    count = (n_u - m) // hop + 1 if n_u >= m else 0
    if count < TREMOR_SEGMENTS:
        return 0.0
    ru = np.interp(t[0] + dt * np.arange(n_u), t, r)
    # (at most TREMOR_SEGMENTS_MAX of them, spread evenly over a long take: a tremor lasts the take)
    starts = hop * np.arange(count) if count <= TREMOR_SEGMENTS_MAX else np.linspace(
        0, hop * (count - 1), TREMOR_SEGMENTS_MAX).astype(np.int64)
    seg = ru[starts[:, None] + np.arange(m)[None, :]]
    w = np.hanning(m)
    spec = np.abs(np.fft.rfft((seg - seg.mean(axis=1, keepdims=True)) * w, axis=1)) ** 2
    power = np.median(spec, axis=0) * (2.0 * dt / float(w @ w))  # (one-sided density, a median periodogram's)
    f = np.fft.rfftfreq(m, dt)
    band = (f >= TREMOR_BAND[0]) & (f <= TREMOR_BAND[1])
    flank = np.zeros(f.shape[0], dtype=bool)
    for lo, hi in TREMOR_FLANKS:
        flank |= (f >= lo) & (f <= hi)
    if np.count_nonzero(flank) < 4 or not np.all(power[flank] > 0):
        return 0.0
    # (averaged over TREMOR_SPREAD Hz: a stroke that turns as regularly as a pendulum's swings puts its power on
    # lines at the multiples of its rate, a tremor's spreads over a band; unaveraged, hooks twice a second read
    # as 0.27 px of tremor, the line in the band standing far above a trend through the flanks' gaps)
    df = float(f[1] - f[0])
    half = max(1, int(round(0.5 * TREMOR_SPREAD / df)))
    cs = np.concatenate([[0.0], np.cumsum(power)])
    lo_i = np.maximum(np.arange(f.shape[0]) - half, 0)
    hi_i = np.minimum(np.arange(f.shape[0]) + half + 1, f.shape[0])
    power = (cs[hi_i] - cs[lo_i]) / (hi_i - lo_i)
    c = np.polyfit(np.log(f[flank]), np.log(power[flank]), 2)
    # (and no lower than the flank above the band: a stroke's power falls with frequency down to its sensor's
    # noise floor, while the quadratic through a steep fall below the band and a flat floor above dips between
    # them; over a 4 s zigzag traced with 1.5 px of noise it read 0.35 px of tremor that was not there)
    high = (f >= TREMOR_FLANKS[1][0]) & (f <= TREMOR_FLANKS[1][1])
    trend = np.maximum(np.exp(np.polyval(c, np.log(f[band]))), median(power[high]))
    # (a median of few periodograms shows a peak of its own now and then: over a 4 s take, five segments, a
    # tremor-free pen's band held 2.3 times the trend once in a hundred takes; past that, 1 + 3 / sqrt(count)
    # keeps chance peaks as rare)
    peak = max(TREMOR_PEAK, 1.0 + TREMOR_CHANCE / math.sqrt(starts.shape[0]))
    if float(power[band].sum()) < peak * float(trend.sum()):
        return 0.0
    # the band's own signal, and its spread where it is typical: a tremor lasts the take, while a turn's hook is
    # a burst, which the median absolute deviation passes by (the band's mean power would count it); less the
    # trend's part of the band (a periodogram's median is ln 2 of its mean: an exponential's)
    # (over a power of two of samples, the take padded with its mean: a transform of a length with a large prime
    # factor took 120 ms over 200,000 samples)
    n_f = 1 << (n_u - 1).bit_length()
    fu = np.fft.rfftfreq(n_f, dt)
    spec_u = np.fft.rfft(ru - ru.mean(), n_f)
    spec_u[(fu < TREMOR_BAND[0]) | (fu > TREMOR_BAND[1])] = 0.0
    b = np.fft.irfft(spec_u, n_f)[:n_u]
    spread = 1.4826 * median(np.abs(b - median(b)))
    excess = spread * spread - float(trend.sum()) * df / math.log(2.0)
    return math.sqrt(excess) if excess > 0 else 0.0


def tremor_sigma(level: float) -> float:
    """The least Gaussian smoothing, seconds, that leaves :data:`TREMOR_LEFT` of a tremor of RMS ``level``.

    A Gaussian of ``σ`` seconds passes ``exp(-(2π f σ)² / 2)`` of a wave of
    ``f`` Hz (:data:`TREMOR_HZ`); 0 for a tremor no larger than
    :data:`TREMOR_LEFT` (pixels, as ``level``): 21 ms for the simulated
    careful hand's 0.12 px, 34 ms for the sloppy one's 0.5 px.  On that
    performer (``bench_fidelity.py``, every scene, seeds 0-2) reading turns
    so smoothed took the sloppy hand's turns from 242.5 to 76.0 frames of
    |error| in sum and the careful hand's from 76.3 to 66.0, and left hands
    without tremor as they were.  On seeds 3-6, leaving 0.03, 0.08 or
    0.12 px did worse than 0.05: careful 110.0, 106.5, 121.6 against 101.0;
    sloppy 100.9, 101.5, 119.2 against 96.1.
    """
    if not level > TREMOR_LEFT:
        return 0.0
    return math.sqrt(2.0 * math.log(level / TREMOR_LEFT)) / (2.0 * math.pi * TREMOR_HZ)

"""Clocks: host time, device-clock mapping, gaps and jitter.

Time in :mod:`capture` is monotonic seconds on the host clock
(:func:`time.monotonic_ns`), measured from one origin per recording: a
:class:`HostClock` is created once and shared by every device of a take.

A device with its own clock stamps samples in its own time base.
:class:`ClockMapping` maps that onto the host clock, fitting an offset and a
drift online from pairs (device time, host arrival time).  Arrival is always
*late* (USB polling, scheduling), by a small floor plus a one-sided spread
plus the odd long stall, so the fit is a *lower envelope*: the line that lies
below every accepted pair and is closest to them, which is an edge of their
lower convex hull.  Glitched device stamps (points far *below* the bulk) are
rejected first by a robust preliminary fit.

:class:`StreamMonitor` watches the sample times of a stream: rate, intervals,
jitter, and gaps longer than a few nominal intervals, which it counts as
dropped samples.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from capture.errors import CaptureError


class HostClock:
    """Monotonic host time in seconds from one origin.

    Parameters
    ----------
    origin_ns : int, optional
        :func:`time.monotonic_ns` value taken as time zero; now by default.

    Attributes
    ----------
    origin_ns : int
        The origin on the :func:`time.monotonic_ns` scale.
    origin_wall : float
        Wall-clock time (:func:`time.time`, seconds since the epoch) at the
        origin, for headers; never used for intervals.
    resolution : float
        The monotonic clock's resolution in seconds.
    """

    def __init__(self, origin_ns: int | None = None) -> None:
        now_ns = time.monotonic_ns()
        wall = time.time()
        self.origin_ns = now_ns if origin_ns is None else int(origin_ns)
        self.origin_wall = wall - (now_ns - self.origin_ns) * 1e-9
        self.resolution = float(time.get_clock_info("monotonic").resolution)

    def now(self) -> float:
        """Seconds since the origin (float64; sub-microsecond for days)."""
        return (time.monotonic_ns() - self.origin_ns) * 1e-9

    def from_monotonic(self, t_monotonic: float | np.ndarray) -> float | np.ndarray:
        """Convert :func:`time.monotonic` seconds to seconds since the origin."""
        return np.asarray(t_monotonic, dtype=np.float64) - self.origin_ns * 1e-9


@dataclass(frozen=True)
class ClockFit:
    """A fitted device → host clock map: ``host = offset + (1 + drift) * device``.

    Attributes
    ----------
    offset : float
        Host time (s) at device time zero.
    drift : float
        Rate error of the device clock (dimensionless; 1e-6 is 1 ppm): host
        seconds per device second minus one.
    n_points : int
        Pairs used in the fit (after rejecting outliers).
    n_rejected : int
        Pairs rejected as glitches.
    """

    offset: float
    drift: float
    n_points: int
    n_rejected: int

    def __call__(self, device_t: float | np.ndarray) -> np.ndarray:
        """Map device seconds to host seconds."""
        d = np.asarray(device_t, dtype=np.float64)
        return self.offset + (1.0 + self.drift) * d


def _lower_hull(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the lower convex hull of points sorted by ``x`` (monotone chain)."""
    hull: list[int] = []
    for i in range(x.shape[0]):
        while len(hull) >= 2:
            a, b = hull[-2], hull[-1]
            # drop b if it lies on or above the segment a -> i
            cross = (x[b] - x[a]) * (y[i] - y[a]) - (y[b] - y[a]) * (x[i] - x[a])
            if cross <= 0:
                hull.pop()
            else:
                break
        hull.append(i)
    return np.asarray(hull, dtype=np.intp)


def _accept_mask(x: np.ndarray, r: np.ndarray, reject_below: float) -> np.ndarray:
    """Pairs that are not glitches, judged by their residual from a robust central line.

    Rejected: residuals more than ``reject_below`` scaled MADs below the
    median, and (with 50 pairs or more) residuals below the 1st percentile
    by more than three times the spread between the 1st and 10th.

    ``x`` sorted device time from the first pair, ``r = host - device``.  The
    central line starts from a pairwise-median slope (points half the set
    apart, robust to a large minority of outliers) and is refined by
    trimmed least squares.
    """
    n = x.shape[0]
    half = n // 2
    dx = x[half : 2 * half] - x[:half]
    good = dx > 0
    slope = float(np.median((r[half : 2 * half][good] - r[:half][good]) / dx[good])) if good.any() else 0.0
    icpt = float(np.median(r - slope * x))
    keep = np.ones(n, dtype=bool)
    for _ in range(3):
        res = r - (icpt + slope * x)
        med = np.median(res[keep])
        mad = 1.4826 * np.median(np.abs(res[keep] - med)) + 1e-9
        keep = (res > med - reject_below * mad) & (res < med + 3.0 * mad)
        if keep.sum() < 2 or np.ptp(x[keep]) <= 0:
            break
        slope, icpt = np.polyfit(x[keep], r[keep], 1)
    res = r - (icpt + slope * x)
    med = np.median(res)
    mad = 1.4826 * np.median(np.abs(res - med)) + 1e-9
    low = med - reject_below * mad
    if n >= 50:
        # arrival delays have a hard floor: genuine pairs sit at most a little below the
        # 1st percentile; a pair far below it (relative to the lower tail's own spread) is a glitch
        q1, q10 = np.percentile(res, [1.0, 10.0])
        low = max(low, q1 - 3.0 * (q10 - q1) - 1e-9)
    return res > low


def fit_lower_envelope(device_t: np.ndarray, host_t: np.ndarray, *, reject_below: float = 8.0) -> ClockFit:
    """Fit ``host ≈ offset + (1 + drift) * device`` as a robust lower envelope.

    Parameters
    ----------
    device_t, host_t : array_like, shape (n,)
        Device timestamps and host arrival times in seconds, ``n >= 1``.
    reject_below : float
        Pairs whose residual from a robust central fit is more than this
        many scaled MADs *below* the median are rejected as device-clock
        glitches before the envelope is taken.

    Returns
    -------
    ClockFit
        With one pair, or pairs spanning no device time, the drift is 0 and
        the offset the smallest ``host - device``.

    Notes
    -----
    Among lines lying below every accepted pair, the one minimising the
    integral of its vertical distance to the pairs' envelope over the span
    of device time maximises its height at the middle of that span; it is
    the lower-hull edge spanning that time.  (The middle of the span rather
    than the mean of the pairs, so that thinned old pairs weigh as much as
    dense recent ones.)  Long arrival delays
    only lift points above the hull, so they cannot pull the fit.
    """
    d = np.asarray(device_t, dtype=np.float64)
    h = np.asarray(host_t, dtype=np.float64)
    if d.shape != h.shape or d.ndim != 1 or d.shape[0] == 0:
        raise CaptureError(f"clock fit: device_t and host_t must be equal-length 1-D arrays, got {d.shape} and {h.shape}")
    ok = np.isfinite(d) & np.isfinite(h)
    d, h = d[ok], h[ok]
    if d.shape[0] == 0:
        raise CaptureError("clock fit: no finite (device_t, host_t) pairs")
    order = np.argsort(d, kind="stable")
    d, h = d[order], h[order]
    d0 = d[0]
    x = d - d0
    r = h - d  # residual against slope 1; drift is tiny
    n_in = d.shape[0]
    if x[-1] <= 0 or n_in < 3:
        k = int(np.argmin(r))
        return ClockFit(float(r[k]), 0.0, n_in, 0)
    accept = _accept_mask(x, r, reject_below)
    xa, ra = x[accept], r[accept]
    hull = _lower_hull(xa, ra)
    if hull.shape[0] == 1:
        k = int(hull[0])
        return ClockFit(float(ra[k]), 0.0, int(accept.sum()), int(n_in - accept.sum()))
    xm = 0.5 * float(xa[0] + xa[-1])
    hx = xa[hull]
    j = int(np.searchsorted(hx, xm, side="right")) - 1
    j = min(max(j, 0), hull.shape[0] - 2)
    a, b = int(hull[j]), int(hull[j + 1])
    s = (ra[b] - ra[a]) / (xa[b] - xa[a])
    c = ra[a] - s * xa[a]  # r = c + s * x  =>  h = d + c + s * (d - d0)
    drift = float(s)
    offset = float(c - s * d0)
    return ClockFit(offset, drift, int(accept.sum()), int(n_in - accept.sum()))


class ClockMapping:
    """Online device → host clock mapping.

    Pairs are added as samples arrive; the fit is redone lazily when a
    mapping is asked for after new pairs.  At most ``max_points`` pairs are
    kept: when full, the older half is thinned by merging neighbours and
    keeping the earlier-arriving (lower) one, which is the one the lower
    envelope would use.  Pairs older than ``window`` device seconds before
    the newest are dropped, so the map follows slowly varying drift.

    Parameters
    ----------
    window : float
        Seconds of device time the fit looks back over.
    max_points : int
        Most pairs kept.
    refit_every : int
        :meth:`map` refits once this many pairs have been added since the
        last fit (the fit is O(n) in Python; refitting on every sample
        would cost more than the sample).  :attr:`fit` always refits.
    min_drift_span : float
        Device seconds the kept pairs must span before drift is fitted;
        until then only the offset is (drift from a short span is mostly
        arrival noise, and extrapolated it throws later stamps far off).
    max_drift : float
        Largest drift believed (dimensionless; 1e-3 = 1000 ppm, far beyond
        any crystal); a fit beyond it falls back to the offset only.
    """

    def __init__(self, window: float = 120.0, max_points: int = 4096, refit_every: int = 64,
                 min_drift_span: float = 2.0, max_drift: float = 1e-3) -> None:
        self.min_drift_span = float(min_drift_span)
        self.max_drift = float(max_drift)
        if not window > 0:
            raise CaptureError(f"ClockMapping: window must be positive seconds, got {window!r}")
        if max_points < 8:
            raise CaptureError(f"ClockMapping: max_points must be at least 8, got {max_points!r}")
        self.window = float(window)
        self.max_points = int(max_points)
        self._d = np.empty(0)
        self._h = np.empty(0)
        self._fit: ClockFit | None = None
        self._fitted_at = 0
        self.refit_every = max(int(refit_every), 1)
        self.n_added = 0

    def add(self, device_t: float | np.ndarray, host_t: float | np.ndarray) -> None:
        """Add pairs (device timestamp, host arrival time), seconds, shape (n,) or scalars."""
        d = np.atleast_1d(np.asarray(device_t, dtype=np.float64))
        h = np.atleast_1d(np.asarray(host_t, dtype=np.float64))
        if d.shape != h.shape:
            raise CaptureError(f"ClockMapping.add: device_t shape {d.shape} != host_t shape {h.shape}")
        ok = np.isfinite(d) & np.isfinite(h)
        if not ok.any():
            return
        self._d = np.concatenate([self._d, d[ok]])
        self._h = np.concatenate([self._h, h[ok]])
        self.n_added += int(ok.sum())
        newest = self._d.max()
        if self._d[0] < newest - self.window:
            keep = self._d >= newest - self.window
            self._d, self._h = self._d[keep], self._h[keep]
        if self._d.shape[0] > self.max_points:
            order = np.argsort(self._d, kind="stable")
            self._d, self._h = self._d[order], self._h[order]
            ok = _accept_mask(self._d - self._d[0], self._h - self._d, 8.0)
            self._d, self._h = self._d[ok], self._h[ok]
        while self._d.shape[0] > self.max_points:
            half = (self._d.shape[0] // 2) & ~1
            od, oh = self._d[:half].reshape(-1, 2), self._h[:half].reshape(-1, 2)
            pick = np.argmin(oh - od, axis=1)
            rows = np.arange(od.shape[0])
            self._d = np.concatenate([od[rows, pick], self._d[half:]])
            self._h = np.concatenate([oh[rows, pick], self._h[half:]])

    @property
    def fit(self) -> ClockFit:
        """The fit over every pair kept so far (refitted if pairs were added since)."""
        if self._fit is None or self._fitted_at != self.n_added:
            if self._d.shape[0] == 0:
                raise CaptureError("ClockMapping: no pairs yet; add (device_t, host_t) pairs before mapping")
            fit = fit_lower_envelope(self._d, self._h)
            span = float(self._d.max() - self._d.min())
            if span < self.min_drift_span or abs(fit.drift) > self.max_drift:
                order = np.argsort(self._d, kind="stable")
                d, r = self._d[order], (self._h - self._d)[order]
                ok = _accept_mask(d - d[0], r, 8.0) if d.shape[0] >= 3 else np.ones(d.shape, bool)
                fit = ClockFit(float(r[ok].min()), 0.0, int(ok.sum()), int((~ok).sum()))
            self._fit = fit
            self._fitted_at = self.n_added
        return self._fit

    def map(self, device_t: float | np.ndarray) -> np.ndarray:
        """Map device seconds to host seconds, refitting every ``refit_every`` new pairs."""
        if self._fit is None or self.n_added - self._fitted_at >= self.refit_every:
            return self.fit(device_t)
        return self._fit(device_t)

    @property
    def offset(self) -> float:
        """Fitted offset in seconds (host time at device time zero)."""
        return self.fit.offset

    @property
    def drift(self) -> float:
        """Fitted drift (dimensionless; 1e-6 = 1 ppm)."""
        return self.fit.drift


@dataclass(frozen=True)
class StreamStats:
    """A snapshot of a stream's timing.

    Attributes
    ----------
    samples : int
        Samples seen.
    duration : float
        Seconds from the first to the last sample time.
    rate : float
        Mean rate in Hz over the whole stream (NaN with < 2 samples).
    recent_rate : float
        Rate over the last ``window`` intervals (Hz).
    dropped : int
        Samples estimated lost in gaps (gap length / nominal interval - 1).
    gaps : int
        Intervals longer than ``gap_factor`` nominal intervals.
    longest_gap : float
        Longest interval seen (s).
    interval_mean, interval_std : float
        Mean and standard deviation (s) of intervals that are not gaps.
    jitter : float
        Standard deviation (s) of the recent non-gap intervals.
    jitter_p99 : float
        99th percentile (s) of recent ``|interval - median interval|``.
    backwards : int
        Times that went backwards (a bug in a driver; never dropped).
    """

    samples: int
    duration: float
    rate: float
    recent_rate: float
    dropped: int
    gaps: int
    longest_gap: float
    interval_mean: float
    interval_std: float
    jitter: float
    jitter_p99: float
    backwards: int

    def status_line(self) -> str:
        """One line for a live display, e.g. ``12034 samples  200.1 Hz  dropped 3  jitter 0.21 ms``."""
        rate = f"{self.recent_rate:7.1f} Hz" if math.isfinite(self.recent_rate) else "      - Hz"
        jit = f"{self.jitter * 1e3:6.2f} ms" if math.isfinite(self.jitter) else "     - ms"
        return f"{self.samples:9d} samples {rate}  dropped {self.dropped:6d}  jitter {jit}"


class StreamMonitor:
    """Watch sample times: rate, jitter, gaps and dropped samples.

    Parameters
    ----------
    nominal_rate : float or None
        The device's nominal rate in Hz.  Without one (a mouse reports only
        on motion) no gap is counted as dropped samples; intervals and
        jitter are still measured.
    gap_factor : float
        An interval longer than this many nominal intervals is a gap; the
        samples it should have held (``round(gap / interval) - 1``) count
        as dropped.
    window : int
        Intervals kept for the recent rate and jitter.
    """

    def __init__(self, nominal_rate: float | None = None, *, gap_factor: float = 2.5, window: int = 2048) -> None:
        if nominal_rate is not None and not nominal_rate > 0:
            raise CaptureError(f"StreamMonitor: nominal_rate must be positive Hz or None, got {nominal_rate!r}")
        if not gap_factor > 1:
            raise CaptureError(f"StreamMonitor: gap_factor must exceed 1, got {gap_factor!r}")
        self.nominal_rate = nominal_rate
        self.gap_factor = float(gap_factor)
        self.window = int(window)
        self.reset()

    def reset(self) -> None:
        """Forget everything seen."""
        self.samples = 0
        self.first_t = math.nan
        self.last_t = math.nan
        self.dropped = 0
        self.gaps = 0
        self.longest_gap = 0.0
        self.backwards = 0
        self._n = 0
        self._sum = 0.0
        self._sumsq = 0.0
        self._ring = np.empty(self.window)
        self._ring_n = 0  # total intervals ever put in the ring
        self._gap_list: list[tuple[float, float]] = []

    @property
    def gap_list(self) -> list[tuple[float, float]]:
        """The gaps found so far as ``(start time, length)`` pairs in seconds (at most 10000 kept)."""
        return list(self._gap_list)

    def update(self, t: np.ndarray) -> int:
        """Take the next batch of sample times (seconds, shape (n,)); return samples dropped before/in it."""
        t = np.asarray(t, dtype=np.float64).ravel()
        n = t.shape[0]
        if n == 0:
            return 0
        if n <= 16:
            return self._update_small(t.tolist())
        if math.isnan(self.first_t):
            self.first_t = float(t[0])
            ends = t[1:]
            dt = np.diff(t)
        else:
            ends = t
            dt = np.diff(t, prepend=self.last_t)
        self.samples += n
        self.last_t = float(t[-1])
        self.backwards += int(np.count_nonzero(dt < 0))
        self.longest_gap = max(self.longest_gap, float(dt.max()))
        dropped = 0
        if self.nominal_rate is not None:
            interval = 1.0 / self.nominal_rate
            isgap = dt > self.gap_factor * interval
            if isgap.any():
                g = dt[isgap]
                dropped = int(np.maximum(np.rint(g / interval) - 1, 0).sum())
                self.gaps += int(g.shape[0])
                self.dropped += dropped
                if len(self._gap_list) < 10000:
                    self._gap_list.extend((float(e - l), float(l)) for e, l in zip(ends[isgap], g))
            normal = dt[~isgap & (dt >= 0)]
        else:
            normal = dt[dt >= 0]
        self._add_normal(normal)
        return dropped

    def _update_small(self, ts: list[float]) -> int:
        """The same as the vectorised path, in plain Python (cheaper for a handful of samples)."""
        if math.isnan(self.first_t):
            self.first_t = ts[0]
            prev = ts[0]
            ts = ts[1:]
            self.samples += 1
        else:
            prev = self.last_t
        interval = 1.0 / self.nominal_rate if self.nominal_rate is not None else math.inf
        limit = self.gap_factor * interval
        dropped = 0
        ring, w = self._ring, self.window
        for e in ts:
            d = e - prev
            prev = e
            self.samples += 1
            if d < 0:
                self.backwards += 1
                continue
            if d > self.longest_gap:
                self.longest_gap = d
            if d > limit:
                dropped += max(int(round(d / interval)) - 1, 0)
                self.gaps += 1
                if len(self._gap_list) < 10000:
                    self._gap_list.append((e - d, d))
            else:
                self._n += 1
                self._sum += d
                self._sumsq += d * d
                ring[self._ring_n % w] = d
                self._ring_n += 1
        self.last_t = prev
        self.dropped += dropped
        return dropped

    def _add_normal(self, normal: np.ndarray) -> None:
        k = normal.shape[0]
        if k == 0:
            return
        self._n += k
        self._sum += float(normal.sum())
        self._sumsq += float(np.dot(normal, normal))
        if k >= self.window:
            self._ring[:] = normal[-self.window :]
            self._ring_n = self.window * (self._ring_n // self.window + 2)  # next write starts at 0, the oldest
        else:
            i = self._ring_n % self.window
            first = min(k, self.window - i)
            self._ring[i : i + first] = normal[:first]
            self._ring[: k - first] = normal[first:]
            self._ring_n += k

    def _recent(self) -> np.ndarray:
        return self._ring[: min(self._ring_n, self.window)]

    def stats(self) -> StreamStats:
        """Snapshot of the statistics so far."""
        n = self._n
        mean = self._sum / n if n else math.nan
        var = max(self._sumsq / n - mean * mean, 0.0) if n else math.nan
        rec = self._recent()
        duration = self.last_t - self.first_t if self.samples else 0.0
        rate = (self.samples - 1) / duration if self.samples > 1 and duration > 0 else math.nan
        if rec.shape[0] >= 2:
            recent_rate = 1.0 / rec.mean() if rec.mean() > 0 else math.nan
            jitter = float(rec.std())
            jitter_p99 = float(np.percentile(np.abs(rec - np.median(rec)), 99))
        else:
            recent_rate = rate
            jitter = jitter_p99 = math.nan
        return StreamStats(
            samples=self.samples,
            duration=float(duration),
            rate=float(rate),
            recent_rate=float(recent_rate),
            dropped=self.dropped,
            gaps=self.gaps,
            longest_gap=self.longest_gap,
            interval_mean=float(mean),
            interval_std=float(math.sqrt(var)) if n else math.nan,
            jitter=jitter,
            jitter_p99=jitter_p99,
            backwards=self.backwards,
        )

"""A human performer tracing a path: a simulated take with its exact truth.

:func:`perform` traces a densely sampled path (a scene's motion path on
screen, or any polyline) the way a hand does when it acts out the timing of
an animation, and returns the take (sample times and positions, as a device
would deliver them) together with the *truth*: when the performer actually
passed each key's point.  The model (see ``docs/performer-model.md`` for the
literature) is, in order of construction:

1. **Intended timing.**  The performer means to pass key ``i`` at
   ``key_times[i]`` (seconds).  Between keys, the pen moves along the path
   following the *two-thirds power law* (Lacquaniti, Terzuolo & Viviani
   1983): tangential speed ``v = k (kappa + alpha)^(-1/3)``, ``kappa`` the
   path's curvature and ``alpha`` a small floor that keeps straight parts
   finite (Viviani & Stucchi 1992).  So progress is uniform in the
   *power-law coordinate* ``u(s) = integral (kappa + alpha)^(1/3) ds``.
2. **Submovements.**  Progress ``u`` as a function of intended time is a
   piecewise quintic through the keys: a *minimum-jerk* profile (Flash &
   Hogan 1985) between stops (the start, the end, cusps and reversals,
   holds), passing through the keys in between with continuous velocity
   (monotone slopes, zero acceleration at via points).  A run of equally
   spaced keys gives constant ``du/dt``: the power law holds exactly.
3. **Stops.**  Where the path's direction turns by at least
   ``cusp_angle`` degrees (a cusp or a reversal, at a key or inside a
   segment) the pen stops and *dwells* for a while; a *hold* (two
   successive keys at one point) is a stop that lasts from the first key to
   the second.
4. **Time as performed.**  Intended time becomes clock time through a
   *reaction lag* at the start (the pen sits at the first point), a slow
   multiplicative *tempo drift* (the log of the time scale wanders
   smoothly), the dwells (they add time), and *hesitations* (short,
   smooth slow-downs to near standstill in the middle of segments).
5. **The hand's imperfections**, added to the position on the path:
   *landing* a little beside the start (the pen glides onto it during the
   lag), *hooks and overshoot* at stops that turn (the pen runs a little
   past the turning point and curls back) and past the end, *physiological tremor* (narrow-band noise
   at 8-12 Hz), a slow *lateral wobble* (perpendicular to the path, fading
   out at stops), and the device's *sample-time jitter* around ``rate`` Hz.

Truth
-----
``PerformedTake.truth[i]`` is the time (same clock as ``PerformedTake.t``)
at which the performer's progress along the path reached key ``i``'s point,
tremor, wobble and hooks aside:

* an ordinary key: the moment the pen passes the key's point;
* a key at a cusp or reversal (a dwell, with its hook): the middle of the
  dwell, which is also the pen's turning point (the tip of the hook);
* a hold (keys ``i`` and ``i + 1`` at one point): ``truth[i]`` is when the
  pen arrives there (its progress comes to rest), ``truth[i + 1]`` when it
  leaves;
* the first key: when the pen leaves the start (after the reaction lag);
  if the animation starts with a hold, the take's first sample (the pen is
  already at rest there; nothing shows when the performer "began");
* the last key: when the pen arrives at the end (a rest of ``end_rest``
  seconds follows); if the animation ends with a hold, that hold's first
  key is the arrival and the last key is the take's last sample.

A retimer that maps every key to these times is perfect.

Everything is seeded: the same arguments give the same take, bit for bit.
Pure numpy/scipy: no device, window or camera code.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy import fft as _fft
from scipy.ndimage import gaussian_filter1d

from capture.errors import CaptureError

__all__ = [
    "PerformerParams",
    "PerformedTake",
    "PerformerError",
    "CAREFUL",
    "SLOPPY",
    "PRESETS",
    "preset",
    "perform",
    "noiseless",
    "natural_times",
    "find_stops",
    "ONSET_FRACTION",
]


#: movement onset / offset convention of the motor-control literature: speed at 5 % of the peak
ONSET_FRACTION = 0.05


class PerformerError(CaptureError, ValueError):
    """Arguments :func:`perform` cannot trace (shapes, order, values)."""


@dataclass(frozen=True)
class PerformerParams:
    """How a performer traces a path.

    Distances are in the units of the path (pixels for a path on screen),
    times in seconds, frequencies in hertz.  "Spread" parameters are the
    standard deviation of the natural log of a per-event factor (0 = every
    event the same; 0.3 = about ±30 %).

    Attributes
    ----------
    lag : float
        Reaction lag, s: how long the pen sits at the start before moving.
    lag_spread : float
        Log-spread of ``lag`` between takes.
    end_rest : float
        How long the pen rests on the last point after arriving, s (not
        when the animation ends with a hold: the hold is the rest).
    tempo_drift : float
        Standard deviation of the log time scale, dimensionless: 0.05 means
        the performer runs about 5 % fast or slow at times.
    tempo_period : float
        Time scale of the tempo's wander, s of intended time: the log time
        scale is white noise through a Gaussian low-pass of standard
        deviation ``1 / tempo_period`` Hz.
    dwell : float
        Mean dwell at a cusp or reversal, s.
    dwell_spread : float
        Log-spread of each dwell.
    cusp_angle : float
        Least turn of the path's direction, degrees, that makes a cusp (a
        stop with a dwell).  180 is a reversal.
    cusp_window : float
        Arc length over which the turn is measured on each side, as a
        fraction of the path's bounding-box diagonal.
    overshoot : float
        How far the pen runs past a turning point along its incoming
        direction, path units.
    hook : float
        Sideways size of the curl back at a turning point, path units.
    hook_time : float
        How long before and after a dwell the hook builds up and fades, s.
    hesitation_rate : float
        Hesitations per second of moving segment (Poisson).
    hesitation : float
        Median time a hesitation adds, s (the pen slows almost to a stop).
    hesitation_spread : float
        Log-spread of each hesitation's added time.
    hesitation_width : float
        Intended-time width of a hesitation, s (shorter = closer to a full stop).
    tremor : float
        RMS of the tremor per axis, path units.
    tremor_band : tuple of float
        Range of the tremor's centre frequency, Hz (drawn per take).
    tremor_bandwidth : float
        Standard deviation of the tremor's spectral peak, Hz.
    wobble : float
        RMS of the slow lateral wobble, path units.
    wobble_frequency : float
        Bandwidth of the wobble (Gaussian low-pass standard deviation), Hz.
    wobble_taper : float
        Arc length over which the wobble fades out towards a stop, as a
        fraction of the path's bounding-box diagonal.
    time_jitter : float
        Standard deviation of each sample interval, as a fraction of the
        nominal interval ``1 / rate``.
    straight_radius : float
        Radius of curvature, as a multiple of the path's bounding-box
        diagonal, at which the power law's floor ``alpha`` equals the
        curvature (``alpha = 1 / (straight_radius * size)``).
    landing : float
        How far from the first point the pen lands, path units: it glides
        onto the start (minimum jerk) over the first half of the lag and sits
        still for the second half.
    end_overshoot : float
        How far the pen runs on past the last point, path units, along its
        final direction, settling back within the end rest (not after a
        final hold).
    quantum : float
        Position resolution of the device, path units (0 = exact; 1 = the
        whole pixels a mouse reports).
    """

    lag: float = 0.15
    lag_spread: float = 0.2
    end_rest: float = 0.25
    tempo_drift: float = 0.03
    tempo_period: float = 3.0
    dwell: float = 0.05
    dwell_spread: float = 0.25
    cusp_angle: float = 100.0
    cusp_window: float = 0.01
    overshoot: float = 0.8
    hook: float = 0.4
    hook_time: float = 0.05
    hesitation_rate: float = 0.05
    hesitation: float = 0.06
    hesitation_spread: float = 0.3
    hesitation_width: float = 0.06
    tremor: float = 0.12
    tremor_band: tuple[float, float] = (8.0, 12.0)
    tremor_bandwidth: float = 0.8
    wobble: float = 0.6
    wobble_frequency: float = 0.8
    wobble_taper: float = 0.02
    time_jitter: float = 0.02
    straight_radius: float = 2.0
    landing: float = 0.5
    end_overshoot: float = 0.5
    quantum: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lag", "end_rest", "tempo_drift", "dwell", "overshoot", "hook", "hook_time",
                     "hesitation_rate", "hesitation", "tremor", "wobble", "time_jitter", "quantum", "landing", "end_overshoot",
                     "lag_spread", "dwell_spread", "hesitation_spread", "tremor_bandwidth", "wobble_taper"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise PerformerError(f"PerformerParams.{name}={v!r}: expected a finite number >= 0")
        for name in ("tempo_period", "hesitation_width", "wobble_frequency", "straight_radius", "cusp_window"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise PerformerError(f"PerformerParams.{name}={v!r}: expected a finite number > 0")
        if not 0 < self.cusp_angle <= 180:
            raise PerformerError(f"PerformerParams.cusp_angle={self.cusp_angle!r}: expected degrees in (0, 180]")
        lo, hi = self.tremor_band
        if not 0 < lo <= hi:
            raise PerformerError(f"PerformerParams.tremor_band={self.tremor_band!r}: expected (low, high) Hz, 0 < low <= high")
        if self.time_jitter >= 0.5:
            raise PerformerError(f"PerformerParams.time_jitter={self.time_jitter!r}: expected < 0.5 (a fraction of the interval)")


#: a performer taking care: small everything (a steady hand on a tablet)
CAREFUL = PerformerParams()

#: a quick, loose performer, still genuinely tracing the path in the right view
SLOPPY = PerformerParams(
    lag=0.35,
    lag_spread=0.3,
    end_rest=0.4,
    tempo_drift=0.10,
    tempo_period=2.0,
    dwell=0.12,
    dwell_spread=0.4,
    overshoot=3.0,
    hook=1.5,
    hook_time=0.08,
    hesitation_rate=0.25,
    hesitation=0.15,
    hesitation_width=0.08,
    tremor=0.5,
    tremor_bandwidth=1.2,
    wobble=2.5,
    wobble_frequency=1.2,
    time_jitter=0.12,
    landing=3.0,
    end_overshoot=3.0,
)

PRESETS: dict[str, PerformerParams] = {"careful": CAREFUL, "sloppy": SLOPPY}


def preset(name: str) -> PerformerParams:
    """The preset called ``name`` (``"careful"`` or ``"sloppy"``).

    Raises
    ------
    PerformerError
        Unknown name; the message lists the presets.
    """
    try:
        return PRESETS[str(name).lower()]
    except KeyError:
        raise PerformerError(f"unknown performer preset {name!r}; expected one of {', '.join(PRESETS)}") from None


def noiseless(params: PerformerParams) -> PerformerParams:
    """``params`` without tremor, wobble, hooks, overshoot, landing offset, quantisation or sample-time jitter.

    Timing (lag, drift, dwells, hesitations, power law, minimum jerk) is
    kept: a jitter-free take of the same performer.
    """
    return replace(params, tremor=0.0, wobble=0.0, overshoot=0.0, hook=0.0, time_jitter=0.0, quantum=0.0,
                   landing=0.0, end_overshoot=0.0)


@dataclass
class PerformedTake:
    """A simulated take and what the performer really did.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, s, strictly increasing, on the take's own clock
        (``t[0]`` is the ``origin`` given to :func:`perform`).
    xy : ndarray, shape (n, d)
        Pen positions, path units (``d`` = 2 or 3, as the path).
    truth : ndarray, shape (k,)
        When the performer passed each key's point, s, same clock as ``t``
        (defined in the module docstring).
    clean : ndarray, shape (n, d)
        The position on the path at each sample (no tremor, wobble, hook).
    progress : ndarray, shape (n,)
        Arc length along the path at each sample, path units.
    key_arc : ndarray, shape (k,)
        Arc length of each key's point along the path, path units.
    dwells : ndarray, shape (c, 2)
        Clock-time spans, s, of the dwells at cusps and reversals.
    dwell_keys : ndarray of int, shape (c,)
        For each dwell, the key it is at, or -1 (a cusp inside a segment).
    holds : ndarray, shape (h, 2)
        Clock-time spans, s, of the holds (arrival, departure), the
        start's and end's rests included.
    hesitations : ndarray, shape (q, 2)
        Clock-time spans, s, over which each hesitation slows the pen.
    hesitation_time : ndarray, shape (q,)
        Time each hesitation adds to the take, s.
    hooked : ndarray of bool, shape (c,)
        Whether each dwell has a hook or overshoot.
    onset_truth : ndarray, shape (k,)
        For keys where the pen starts or stops moving (``start``, ``end``,
        ``arrive``, ``leave``): when its speed along the path crosses
        :data:`ONSET_FRACTION` of the peak speed of the submovement that
        leaves or reaches the key (the usual movement onset / offset of
        motor-control studies), s, same clock as ``t``; NaN for other
        keys.  A minimum-jerk stop creeps over its last fraction of a
        pixel, so this observable moment comes a little before ``truth``
        on arrival and after it on departure.
    key_kind : ndarray of str, shape (k,)
        What the pen does at each key: ``"start"`` (leaves the start),
        ``"end"`` (reaches the end), ``"arrive"`` / ``"leave"`` (a hold's
        first / last key), ``"rest-start"`` / ``"rest-end"`` (the first key
        of an animation that starts with a hold, the last of one that ends
        with a hold: the take's first / last sample), ``"turn"`` (a cusp or
        reversal: dwell and hook),
        ``"pass"`` (moves through it), ``"hold"`` (a key inside a hold of
        three or more keys at one point: its intended time, as performed).
    tremor_frequency : float
        Centre of the tremor band drawn for this take, Hz.
    lag : float
        The reaction lag of this take, s.
    params : PerformerParams
    seed : int
    rate : float
        Nominal sample rate, Hz.
    """

    t: np.ndarray
    xy: np.ndarray
    truth: np.ndarray
    clean: np.ndarray
    progress: np.ndarray
    key_arc: np.ndarray
    dwells: np.ndarray
    dwell_keys: np.ndarray
    holds: np.ndarray
    hesitations: np.ndarray
    hesitation_time: np.ndarray
    hooked: np.ndarray
    onset_truth: np.ndarray
    key_kind: np.ndarray
    tremor_frequency: float
    lag: float
    params: PerformerParams
    seed: int
    rate: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Seconds from the first sample to the last."""
        return float(self.t[-1] - self.t[0])


# --------------------------------------------------------------------------- geometry
def _arc(points: np.ndarray) -> np.ndarray:
    seg = np.sqrt(np.sum(np.diff(points, axis=0) ** 2, axis=1))
    return np.concatenate([[0.0], np.cumsum(seg)])


def _resample(points: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` (m,) on the polyline ``points`` (n, d) -> (m, d)."""
    return np.column_stack([np.interp(s, arc, points[:, j]) for j in range(points.shape[1])])


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-300)


class _Geometry:
    """Arc-length resampled path, curvature, power-law coordinate and turning angle."""

    def __init__(self, points: np.ndarray, params: PerformerParams) -> None:
        self.points = points
        self.arc = _arc(points)
        self.length = float(self.arc[-1])
        self.size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
        n = int(np.clip(self.length / max(self.size, 1e-300) * 2000, 512, 200_000))
        self.s = np.linspace(0.0, self.length, n)
        self.h = self.length / (n - 1)
        self.p = _resample(points, self.arc, self.s)
        # curvature |dT/ds| from a lightly smoothed copy (a few grid steps)
        sm = gaussian_filter1d(self.p, 2.0, axis=0, mode="nearest")
        d1 = np.gradient(sm, self.h, axis=0)
        tang = _unit(d1)
        dT = np.gradient(tang, self.h, axis=0)
        kappa = np.linalg.norm(dT, axis=1)
        kappa = np.minimum(kappa, 1.0 / max(2 * self.h, 1e-300))
        self.kappa = kappa
        self.tangent = tang
        alpha = 1.0 / (params.straight_radius * max(self.size, 1e-300))
        w = (kappa + alpha) ** (1.0 / 3.0)
        self.u = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * self.h)])
        # turning angle between the chords over a window on each side
        win = max(params.cusp_window * self.size, 3 * self.h)
        k = max(1, int(round(win / self.h)))
        self.window_steps = k
        ang = np.zeros(n)
        if n > 2 * k:
            a_in = _unit(self.p[k:-k] - self.p[: n - 2 * k])
            a_out = _unit(self.p[2 * k:] - self.p[k:-k])
            cos = np.clip(np.sum(a_in * a_out, axis=1), -1.0, 1.0)
            ang[k:-k] = np.degrees(np.arccos(cos))
        self.turn = ang

    def u_at(self, s: np.ndarray) -> np.ndarray:
        return np.interp(s, self.s, self.u)

    def s_at_u(self, u: np.ndarray) -> np.ndarray:
        return np.interp(u, self.u, self.s)

    def direction(self, s: float, side: int) -> np.ndarray:
        """Unit chord direction arriving at (side=-1) or leaving (side=+1) arc length ``s``."""
        n = self.s.shape[0]
        j = int(np.clip(round(s / self.h), 0, n - 1))
        k = self.window_steps
        a, c = max(j - k, 0), min(j + k, n - 1)
        return _unit(self.p[j] - self.p[a]) if side < 0 else _unit(self.p[c] - self.p[j])


def find_stops(points: np.ndarray, params: PerformerParams = CAREFUL) -> np.ndarray:
    """Arc lengths of the cusps and reversals of a path, where a performer stops.

    Parameters
    ----------
    points : ndarray, shape (m, d)
        The path, densely sampled.
    params : PerformerParams
        ``cusp_angle`` and ``cusp_window`` are used.

    Returns
    -------
    ndarray, shape (c,)
        Arc lengths, path units, increasing: each is the sharpest point of a
        run of samples where the direction turns by ``cusp_angle`` or more.
    """
    g = _Geometry(_check_points(points), params)
    return _cusps(g, params)


def _cusps(g: _Geometry, params: PerformerParams) -> np.ndarray:
    sharp = g.turn >= params.cusp_angle
    if not np.any(sharp):
        return np.zeros(0)
    m = np.concatenate([[False], sharp, [False]]).astype(np.int8)
    d = np.diff(m)
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
    out = []
    for a, b in zip(starts, ends):
        j = a + int(np.argmax(g.turn[a:b]))
        # the sharpest point of a plateau: its middle
        top = np.nonzero(g.turn[a:b] >= g.turn[j] - 1e-9)[0] + a
        out.append(g.s[int(round(0.5 * (top[0] + top[-1])))])
    return np.asarray(out)


def _check_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2:
        raise PerformerError(f"points: expected shape (m, 2) or (m, 3) with m >= 2, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise PerformerError("points: NaN or infinite values")
    if not _arc(p)[-1] > 0:
        raise PerformerError("points: the path has zero length (every point the same)")
    return p


# --------------------------------------------------------------------------- timing
def _hermite5(tau: np.ndarray, m0: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """Quintic Hermite from 0 to 1 with end slopes m0, m1 (normalised) and zero end accelerations."""
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    t5 = t4 * tau
    h5 = 10 * t3 - 15 * t4 + 6 * t5
    h1 = tau - 6 * t3 + 8 * t4 - 3 * t5
    h4 = -4 * t3 + 7 * t4 - 3 * t5
    return h5 + m0 * h1 + m1 * h4


def _node_slopes(X: np.ndarray, U: np.ndarray, stop: np.ndarray) -> np.ndarray:
    """Monotone slopes dU/dX at the nodes (harmonic mean of the secants; 0 at stops)."""
    h = np.diff(X)
    d = np.diff(U) / h
    m = np.zeros_like(U)
    if U.shape[0] > 2:
        a, b = d[:-1], d[1:]
        ok = (a > 0) & (b > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            hm = np.where(ok, 2.0 / (1.0 / np.where(ok, a, 1.0) + 1.0 / np.where(ok, b, 1.0)), 0.0)
        m[1:-1] = hm
    m[stop] = 0.0
    return m


class _Progress:
    """Power-law progress ``u`` as a function of intended time, through the nodes."""

    def __init__(self, X: np.ndarray, U: np.ndarray, stop: np.ndarray) -> None:
        self.X, self.U = X, U
        m = _node_slopes(X, U, stop)
        h = np.diff(X)
        dU = np.diff(U)
        with np.errstate(divide="ignore", invalid="ignore"):
            sec = np.where(dU > 0, dU / h, 1.0)
        # normalised slopes; <= 2 keeps every quintic segment monotone (checked in the tests)
        self.m0 = np.clip(np.where(dU > 0, m[:-1] / sec, 0.0), 0.0, 2.0)
        self.m1 = np.clip(np.where(dU > 0, m[1:] / sec, 0.0), 0.0, 2.0)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        X, U = self.X, self.U
        j = np.clip(np.searchsorted(X, x, side="right") - 1, 0, X.shape[0] - 2)
        h = X[j + 1] - X[j]
        tau = np.clip((x - X[j]) / h, 0.0, 1.0)
        return U[j] + (U[j + 1] - U[j]) * _hermite5(tau, self.m0[j], self.m1[j])


def natural_times(points: np.ndarray, key_index: np.ndarray, duration: float,
                  params: PerformerParams = CAREFUL) -> np.ndarray:
    """Key times at which a performer following the power law at one steady gain passes the keys.

    Parameters
    ----------
    points : ndarray, shape (m, d)
    key_index : ndarray of int, shape (k,)
        Indices into ``points`` of the keys, non-decreasing.
    duration : float
        Seconds from the first key to the last.

    Returns
    -------
    ndarray, shape (k,)
        Seconds from 0 (first key) to ``duration``, proportional to the
        power-law coordinate ``u`` of each key.
    """
    p = _check_points(points)
    idx = np.asarray(key_index, dtype=np.int64)
    g = _Geometry(p, params)
    uk = g.u_at(_arc(p)[idx])
    return (uk - uk[0]) / max(uk[-1] - uk[0], 1e-300) * float(duration)


def _smooth_noise(rng: np.random.Generator, n: int, dt: float, sigma_hz: float, dims: int) -> np.ndarray:
    """Gaussian low-pass white noise on a uniform grid, unit RMS per column: (n, dims)."""
    white = rng.standard_normal((n, dims))
    nf = _fft.next_fast_len(n, real=True)
    f = np.fft.rfftfreq(nf, dt)
    spec = _fft.rfft(white, nf, axis=0) * np.exp(-0.5 * (f / sigma_hz) ** 2)[:, None]
    out = _fft.irfft(spec, nf, axis=0)[:n]
    out -= out.mean(axis=0)
    rms = np.sqrt(np.mean(out ** 2, axis=0))
    return out / np.where(rms > 0, rms, 1.0)


def _band_noise(rng: np.random.Generator, n: int, dt: float, f0: float, bw: float, dims: int) -> np.ndarray:
    """Narrow-band noise centred on ``f0`` Hz (Gaussian peak of std ``bw`` Hz), unit RMS per column."""
    white = rng.standard_normal((n, dims))
    nf = _fft.next_fast_len(n, real=True)
    f = np.fft.rfftfreq(nf, dt)
    gain = np.exp(-0.5 * ((f - f0) / max(bw, 1e-9)) ** 2)
    out = _fft.irfft(_fft.rfft(white, nf, axis=0) * gain[:, None], nf, axis=0)[:n]
    out -= out.mean(axis=0)
    rms = np.sqrt(np.mean(out ** 2, axis=0))
    return out / np.where(rms > 0, rms, 1.0)


def _smoothstep5(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10 - 15 * x + 6 * x * x)


# --------------------------------------------------------------------------- the model
def perform(
    points: np.ndarray,
    key_index: np.ndarray,
    key_times: np.ndarray,
    params: PerformerParams = CAREFUL,
    *,
    seed: int = 0,
    rate: float = 200.0,
    origin: float = 0.0,
) -> PerformedTake:
    """Trace ``points`` as a person acting out ``key_times`` would.

    Parameters
    ----------
    points : array_like, shape (m, d)
        The path, densely sampled (e.g. ``MotionPath.screen``, pixels), ``d``
        = 2 or 3.
    key_index : array_like of int, shape (k,)
        Index into ``points`` of each key, in order (non-decreasing); ``k >= 2``.
        Two successive keys at the same point (the same index, or indices
        with zero arc length between them) are a *hold*.
    key_times : array_like, shape (k,)
        When the performer means to pass each key, s, strictly increasing
        (any origin: only differences matter).
    params : PerformerParams
        The performer (:data:`CAREFUL`, :data:`SLOPPY`, or your own).
    seed : int
        Seed of every random draw.
    rate : float
        Nominal sample rate, Hz.
    origin : float
        Clock time of the take's first sample, s.

    Returns
    -------
    PerformedTake
        The samples, the truth and the events (dwells, holds, hesitations).

    Raises
    ------
    PerformerError
        Shapes, order or values that cannot be traced; the message names the argument.
    """
    p = _check_points(points)
    idx = np.asarray(key_index)
    if idx.ndim != 1 or idx.shape[0] < 2 or not np.issubdtype(idx.dtype, np.integer):
        raise PerformerError(f"key_index: expected a 1-D array of at least two integers, got {idx.dtype} {idx.shape}")
    idx = idx.astype(np.int64)
    if idx.min() < 0 or idx.max() >= p.shape[0]:
        raise PerformerError(f"key_index: indices must lie in [0, {p.shape[0] - 1}], got {idx.min()}..{idx.max()}")
    if np.any(np.diff(idx) < 0):
        raise PerformerError("key_index: keys must follow the path in order (non-decreasing indices)")
    K = np.asarray(key_times, dtype=np.float64).reshape(-1)
    if K.shape != idx.shape:
        raise PerformerError(f"key_times: expected shape {idx.shape} like key_index, got {K.shape}")
    if not np.all(np.isfinite(K)) or np.any(np.diff(K) <= 0):
        raise PerformerError("key_times: expected finite, strictly increasing seconds")
    if not (np.isfinite(rate) and rate > 0):
        raise PerformerError(f"rate={rate!r}: expected a positive sample rate in Hz")
    if not np.isfinite(origin):
        raise PerformerError(f"origin={origin!r}: expected a finite clock time in seconds")
    if not isinstance(params, PerformerParams):
        raise PerformerError(f"params: expected a PerformerParams (e.g. preset('careful')), got {type(params).__name__}")

    rng = np.random.default_rng([int(seed), 0x7E7F])
    g = _Geometry(p, params)
    dims = p.shape[1]
    arc_pts = _arc(p)
    S = arc_pts[idx]
    tol = 1e-9 * max(g.size, 1e-300) + 1e-12
    k = S.shape[0]
    X = K - K[0]
    hold_seg = np.diff(S) <= tol  # segment i (key i -> i+1) is a hold
    if np.all(hold_seg):
        raise PerformerError("key_index: every key sits at one point; there is no path to trace")
    for i in np.nonzero(hold_seg)[0]:  # a hold's keys share one arc length exactly
        S[i + 1] = S[i]

    # ---- stops: cusps at keys or inside segments
    cusp_s = _cusps(g, params)
    snap = g.window_steps * g.h * 1.5
    key_stop = np.zeros(k, dtype=bool)
    key_stop[0] = key_stop[-1] = True
    key_stop[:-1] |= hold_seg
    key_stop[1:] |= hold_seg
    key_cusp = np.zeros(k, dtype=bool)
    inner_cusps = []
    for c in cusp_s:
        j = int(np.argmin(np.abs(S - c)))
        if abs(S[j] - c) <= snap:
            # at a key (a hold's keys stop anyway; the first key of a run at that point takes it)
            js = np.nonzero(np.abs(S - S[j]) <= tol)[0]
            if js.shape[0] == 1 and 0 < j < k - 1:
                key_cusp[j] = True
        elif snap < c < g.length - snap:
            inner_cusps.append(c)
    key_stop |= key_cusp
    # nodes: keys plus cusps inside segments, ordered by arc (ties keep key order)
    Uk = g.u_at(S)
    nodes_X = list(X)
    nodes_U = list(Uk)
    nodes_stop = list(key_stop)
    nodes_key = list(range(k))
    nodes_cusp = list(key_cusp)
    for c in inner_cusps:
        i = int(np.searchsorted(S, c, side="right") - 1)
        i = min(max(i, 0), k - 2)
        if hold_seg[i] or not S[i] < c < S[i + 1]:
            continue
        uc = float(g.u_at(np.array([c]))[0])
        frac = (uc - Uk[i]) / (Uk[i + 1] - Uk[i])
        nodes_X.append(X[i] + frac * (X[i + 1] - X[i]))
        nodes_U.append(uc)
        nodes_stop.append(True)
        nodes_key.append(-1)
        nodes_cusp.append(True)
    order = np.lexsort((np.arange(len(nodes_X)), np.asarray(nodes_X)))
    NX = np.asarray(nodes_X)[order]
    NU = np.asarray(nodes_U)[order]
    Nstop = np.asarray(nodes_stop)[order]
    Nkey = np.asarray(nodes_key)[order]
    Ncusp = np.asarray(nodes_cusp)[order]
    # strictly increasing node times (an inner cusp can only land strictly inside its segment)
    keep = np.concatenate([[True], np.diff(NX) > 1e-9])
    NX, NU, Nstop, Nkey, Ncusp = NX[keep], NU[keep], Nstop[keep], Nkey[keep], Ncusp[keep]
    NU = np.maximum.accumulate(NU)
    prog = _Progress(NX, NU, Nstop)

    # ---- intended time -> clock time
    x_end = float(NX[-1])
    lag = params.lag * float(np.exp(params.lag_spread * rng.standard_normal())) if params.lag > 0 else 0.0
    starts_hold = bool(hold_seg[0])
    ends_hold = bool(hold_seg[-1])
    dx = min(2e-3, params.hesitation_width / 30.0, x_end / 2000.0)
    nx = int(np.ceil(x_end / dx)) + 1
    xg = np.linspace(0.0, x_end, nx)
    dxg = xg[1] - xg[0]
    drift_draw = rng.standard_normal((nx, 1))
    if params.tempo_drift > 0:
        nf = _fft.next_fast_len(nx, real=True)
        f = np.fft.rfftfreq(nf, dxg)
        spec = _fft.rfft(drift_draw, nf, axis=0) * np.exp(-0.5 * (f * params.tempo_period) ** 2)[:, None]
        w = _fft.irfft(spec, nf, axis=0)[:nx, 0]
        w -= w.mean()
        rms = float(np.sqrt(np.mean(w ** 2)))
        w = w / rms if rms > 0 else w
        rate_x = np.exp(params.tempo_drift * w)
        rate_x /= rate_x.mean()
    else:
        rate_x = np.ones(nx)
    tg = np.concatenate([[0.0], np.cumsum(0.5 * (rate_x[1:] + rate_x[:-1]) * dxg)])

    # hesitations: smooth additive time bumps in the middle of moving segments
    hes_x = []
    hes_add = []
    for i in range(NX.shape[0] - 1):
        if NU[i + 1] - NU[i] <= 0:
            continue
        span = NX[i + 1] - NX[i]
        if span < 4 * params.hesitation_width:
            continue
        n_h = rng.poisson(params.hesitation_rate * span)
        for _ in range(int(n_h)):
            xc = NX[i] + span * rng.uniform(0.25, 0.75)
            hes_x.append(xc)
            hes_add.append(params.hesitation * float(np.exp(params.hesitation_spread * rng.standard_normal())))
    extra = np.zeros(nx)
    for xc, add in zip(hes_x, hes_add):
        a = int(np.searchsorted(xg, xc - params.hesitation_width / 2))
        b = int(np.searchsorted(xg, xc + params.hesitation_width / 2))
        extra[a:b] += add * _smoothstep5((xg[a:b] - (xc - params.hesitation_width / 2)) / params.hesitation_width)
        extra[b:] += add
    tg = tg + extra

    # dwells at cusps: the clock jumps (progress stands still) at the node's intended time
    cusp_nodes = np.nonzero(Ncusp)[0]
    dwell_len = (params.dwell * np.exp(params.dwell_spread * rng.standard_normal(cusp_nodes.shape[0]))
                 if params.dwell > 0 else np.zeros(cusp_nodes.shape[0]))
    cusp_x = NX[cusp_nodes]
    cum_dwell = np.concatenate([[0.0], np.cumsum(dwell_len)])

    def clock(x: np.ndarray, after: bool = False) -> np.ndarray:
        """Clock time, s, at intended time ``x``: before (or after) any dwell that starts exactly there."""
        x = np.asarray(x, dtype=np.float64)
        n_before = np.searchsorted(cusp_x, x, side="right" if after else "left")
        return lag + np.interp(x, xg, tg) + cum_dwell[n_before]

    # breakpoints of the clock map, with a vertical step (a dwell) at each cusp
    xg_free = xg[~np.isin(xg, cusp_x)]
    xs = np.concatenate([xg_free, cusp_x, cusp_x])
    ts = np.concatenate([clock(xg_free), clock(cusp_x), clock(cusp_x, after=True)])
    o = np.lexsort((ts, xs))
    xs, ts = xs[o], ts[o]
    if np.any(np.diff(ts) <= 0):  # equal clock times only where a dwell lasts 0 s
        ts = ts + np.arange(ts.shape[0]) * 1e-13
    move_end = float(ts[-1])  # clock time the pen reaches the end

    # ---- samples on the clock
    t_total = move_end + (0.0 if ends_hold else params.end_rest)
    n_s = int(np.ceil(t_total * rate * 1.2)) + 16  # enough steps to pass t_total whatever the jitter
    jit = rng.standard_normal(n_s)
    steps = np.maximum(1.0 + params.time_jitter * jit, 0.05) / rate
    tt = np.concatenate([[0.0], np.cumsum(steps)])
    tt = tt[tt < t_total]
    tt = np.append(tt, t_total) if t_total - tt[-1] > 0.25 / rate else np.append(tt[:-1], t_total)
    x_s = np.interp(tt, ts, xs, left=0.0, right=x_end)
    u_s = prog(x_s)
    s_s = g.s_at_u(u_s)
    clean = _resample(g.points, g.arc, s_s)

    # ---- truth
    truth = np.empty(k)
    for ni, key in enumerate(Nkey):
        if key < 0:
            continue
        t_arr = float(clock(NX[ni]))
        truth[key] = t_arr + (float(dwell_len[np.searchsorted(cusp_nodes, ni)]) / 2 if Ncusp[ni] else 0.0)
    if starts_hold:
        truth[0] = 0.0
    if ends_hold:
        truth[-1] = float(tt[-1])

    # ---- events
    kind = np.array(["pass"] * k, dtype=object)
    kind[key_cusp] = "turn"
    for i in np.nonzero(hold_seg)[0]:
        kind[i] = "arrive" if kind[i] != "leave" else "hold"
        kind[i + 1] = "leave"
    kind[0] = "rest-start" if starts_hold else "start"
    kind[-1] = "rest-end" if ends_hold else "end"
    dwell_spans = [(float(clock(NX[nd])), float(clock(NX[nd], after=True))) for nd in cusp_nodes]
    dwell_keys = [int(Nkey[nd]) for nd in cusp_nodes]
    holds = [(0.0, float(truth[1]) if starts_hold else lag)]
    for i in np.nonzero(hold_seg)[0]:
        if i == 0 or i == k - 2:
            continue
        holds.append((float(truth[i]), float(truth[i + 1])))
    holds.append((float(truth[-2]) if ends_hold else move_end, float(tt[-1])))
    hes_spans = []
    for xc in hes_x:
        a = xc - params.hesitation_width / 2
        b = xc + params.hesitation_width / 2
        hes_spans.append(tuple(float(np.interp(v, xs, ts)) for v in (a, b)))

    onset = np.full(k, np.nan)
    v_s = np.gradient(s_s, tt)
    for i in range(k):
        if kind[i] in ("arrive", "end") and i > 0:
            m = (tt > truth[i - 1]) & (tt <= truth[i])
            side = -1
        elif kind[i] in ("leave", "start") and i < k - 1:
            m = (tt >= truth[i]) & (tt < truth[i + 1])
            side = +1
        else:
            continue
        j = np.nonzero(m)[0]
        if j.shape[0] < 2:
            continue
        thr = ONSET_FRACTION * float(v_s[j].max())
        above = j[v_s[j] > thr]
        if above.shape[0] == 0:
            continue
        a = int(above[-1]) if side < 0 else int(above[0])
        b = a + 1 if side < 0 else a - 1
        if 0 <= b < tt.shape[0] and v_s[a] != v_s[b]:  # the crossing, linearly between samples
            f = (v_s[a] - thr) / (v_s[a] - v_s[b])
            onset[i] = tt[a] + f * (tt[b] - tt[a])
        else:
            onset[i] = tt[a]

    # ---- the hand: hooks, wobble, tremor, quantisation
    xy = clean.copy()
    hooked = np.zeros(len(dwell_spans), dtype=bool)
    if params.overshoot > 0 or params.hook > 0:
        for c, (node, (ta, tb)) in enumerate(zip(cusp_nodes, dwell_spans)):
            sc = float(g.s_at_u(np.array([NU[node]]))[0])
            d_in = g.direction(sc, -1)
            d_out = g.direction(sc, +1)
            lat = d_out - np.dot(d_out, d_in) * d_in
            if np.linalg.norm(lat) < 1e-3:  # a straight reversal: curl to a random side
                r = rng.standard_normal(dims)
                lat = r - np.dot(r, d_in) * d_in
            else:
                rng.standard_normal(dims)  # keep the draw count independent of the geometry
            lat = _unit(lat)
            tc = 0.5 * (ta + tb)
            half = 0.5 * (tb - ta) + params.hook_time
            m = slice(int(np.searchsorted(tt, tc - half, side="right")), int(np.searchsorted(tt, tc + half)))
            if m.stop <= m.start:
                continue
            z = (tt[m] - tc) / half
            bump = 0.5 * (1 + np.cos(np.pi * z))
            xy[m] += (params.overshoot * bump)[:, None] * d_in + (params.hook * bump * z)[:, None] * lat
            hooked[c] = True
    # distance in arc to the nearest stop, for the wobble's taper
    stop_s = np.concatenate([g.s_at_u(NU[Nstop]), [0.0, g.length]])
    if params.wobble > 0:
        wgrid_dt = 0.005
        nw = int(np.ceil(tt[-1] / wgrid_dt)) + 2
        wn = _smooth_noise(rng, nw, wgrid_dt, params.wobble_frequency, dims)
        wob = np.column_stack([np.interp(tt, np.arange(nw) * wgrid_dt, wn[:, j]) for j in range(dims)])
        tang = np.column_stack([np.interp(s_s, g.s, g.tangent[:, j]) for j in range(dims)])
        tang = _unit(tang)
        wob = wob - np.sum(wob * tang, axis=1, keepdims=True) * tang
        dist = _nearest_distance(s_s, np.sort(stop_s))
        taper = _smoothstep5(dist / max(params.wobble_taper * g.size, 1e-300))
        xy += params.wobble * wob * taper[:, None]
    else:
        rng.standard_normal(3)  # fixed draw order
    f0 = float(rng.uniform(*params.tremor_band))
    if params.tremor > 0:
        tgrid_dt = 1.0 / max(200.0, 8.0 * params.tremor_band[1])
        nt = int(np.ceil(tt[-1] / tgrid_dt)) + 2
        tn = _band_noise(rng, nt, tgrid_dt, f0, params.tremor_bandwidth, dims)
        xy += params.tremor * np.column_stack([np.interp(tt, np.arange(nt) * tgrid_dt, tn[:, j]) for j in range(dims)])
    # landing beside the start and gliding onto it; running on past the end and settling back
    r = rng.standard_normal(dims)
    r = r / max(float(np.linalg.norm(r)), 1e-300)
    if params.landing > 0 and lag > 0:
        m = tt < 0.5 * lag
        xy[m] += params.landing * r * (1.0 - _smoothstep5(tt[m] / (0.5 * lag)))[:, None]
    if params.end_overshoot > 0 and not ends_hold and params.end_rest > 0:
        d_end = g.direction(g.length, -1)
        t_arr = float(truth[-1])
        half = min(2 * params.hook_time, 0.5 * params.end_rest + params.hook_time)
        tc = t_arr + half - params.hook_time
        m = slice(int(np.searchsorted(tt, tc - half, side="right")), int(np.searchsorted(tt, tc + half)))
        z = (tt[m] - tc) / half
        xy[m] += (params.end_overshoot * 0.5 * (1 + np.cos(np.pi * z)))[:, None] * d_end
    if params.quantum > 0:
        xy = np.round(xy / params.quantum) * params.quantum

    return PerformedTake(
        t=tt + origin,
        xy=xy,
        truth=truth + origin,
        clean=clean,
        progress=s_s,
        key_arc=S.copy(),
        dwells=np.asarray(dwell_spans, dtype=np.float64).reshape(-1, 2) + origin,
        dwell_keys=np.asarray(dwell_keys, dtype=np.int64),
        holds=np.asarray(holds, dtype=np.float64).reshape(-1, 2) + origin,
        hesitations=np.asarray(hes_spans, dtype=np.float64).reshape(-1, 2) + origin,
        hesitation_time=np.asarray(hes_add, dtype=np.float64),
        hooked=hooked,
        onset_truth=onset + origin,
        key_kind=kind.astype(str),
        tremor_frequency=f0,
        lag=lag,
        params=params,
        seed=int(seed),
        rate=float(rate),
        extra={"stop_arc": np.sort(g.s_at_u(NU[Nstop])), "intended": K.copy()},
    )


def _nearest_distance(s: np.ndarray, stops: np.ndarray) -> np.ndarray:
    j = np.clip(np.searchsorted(stops, s), 1, stops.shape[0] - 1)
    return np.minimum(np.abs(s - stops[j - 1]), np.abs(stops[j] - s))

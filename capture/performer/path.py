"""The path a performer traces: its geometry, its stops, and the intended timing through the keys.

Steps 1 and 2 of :mod:`capture.performer`: the two-thirds power law's
coordinate along the path (:class:`PathGeometry`), the stops at cusps and
reversals (:func:`find_stops`), and progress through the keys as a piecewise
minimum-jerk quintic (:class:`KeyProgress`, :func:`natural_times`); and the
smooth random signals the hand's imperfections are made of.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as _fft
from scipy.ndimage import gaussian_filter1d

from capture.performer.params import CAREFUL, PerformerError, PerformerParams

# --------------------------------------------------------------------------- geometry
def arc_length(points: np.ndarray) -> np.ndarray:
    seg = np.sqrt(np.sum(np.diff(points, axis=0) ** 2, axis=1))
    return np.concatenate([[0.0], np.cumsum(seg)])


def resample_path(points: np.ndarray, arc: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` (m,) on the polyline ``points`` (n, d) -> (m, d)."""
    return np.column_stack([np.interp(s, arc, points[:, j]) for j in range(points.shape[1])])


def unit_vectors(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(n, 1e-300)


class PathGeometry:
    """Arc-length resampled path, curvature, power-law coordinate and turning angle."""

    def __init__(self, points: np.ndarray, params: PerformerParams) -> None:
        self.points = points
        self.arc = arc_length(points)
        self.length = float(self.arc[-1])
        self.size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
        n = int(np.clip(self.length / max(self.size, 1e-300) * 2000, 512, 200_000))
        self.s = np.linspace(0.0, self.length, n)
        self.h = self.length / (n - 1)
        self.p = resample_path(points, self.arc, self.s)
        # curvature |dT/ds| from a lightly smoothed copy (a few grid steps)
        sm = gaussian_filter1d(self.p, 2.0, axis=0, mode="nearest")
        d1 = np.gradient(sm, self.h, axis=0)
        tang = unit_vectors(d1)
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
            a_in = unit_vectors(self.p[k:-k] - self.p[: n - 2 * k])
            a_out = unit_vectors(self.p[2 * k:] - self.p[k:-k])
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
        return unit_vectors(self.p[j] - self.p[a]) if side < 0 else unit_vectors(self.p[c] - self.p[j])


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
    g = PathGeometry(check_points(points), params)
    return path_cusps(g, params)


def path_cusps(g: PathGeometry, params: PerformerParams) -> np.ndarray:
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
        out.append(_sharpest_near(g, float(g.s[int(round(0.5 * (top[0] + top[-1])))])))
    return np.asarray(out)


def _sharpest_near(g: PathGeometry, s0: float, steps: int = 50) -> float:
    """The sharpest point within one grid step of ``s0``, on the path itself (not its resampled grid).

    The grid's step (1/2000 of the path's size) can be coarser than the
    keys: baked keys a quarter of a pixel apart at a reversal would
    otherwise have the stop at whichever key the grid happens to fall
    nearer.  Chords of the same window, ends interpolated on ``g.points``;
    a plateau is read at its middle.  Arc length, path units.
    """
    w = g.window_steps * g.h
    s = np.clip(np.linspace(s0 - g.h, s0 + g.h, 2 * steps + 1), w, g.length - w)
    p = resample_path(g.points, g.arc, s)
    a_in = unit_vectors(p - resample_path(g.points, g.arc, s - w))
    a_out = unit_vectors(resample_path(g.points, g.arc, s + w) - p)
    turn = np.degrees(np.arccos(np.clip(np.sum(a_in * a_out, axis=1), -1.0, 1.0)))
    top = np.nonzero(turn >= turn.max() - 1e-9)[0]
    return float(s[int(round(0.5 * (top[0] + top[-1])))])


def check_points(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2:
        raise PerformerError(f"points: expected shape (m, 2) or (m, 3) with m >= 2, got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise PerformerError("points: NaN or infinite values")
    if not arc_length(p)[-1] > 0:
        raise PerformerError("points: the path has zero length (every point the same)")
    return p


# --------------------------------------------------------------------------- timing
def hermite5(tau: np.ndarray, m0: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """Quintic Hermite from 0 to 1 with end slopes m0, m1 (normalised) and zero end accelerations."""
    t2 = tau * tau
    t3 = t2 * tau
    t4 = t3 * tau
    t5 = t4 * tau
    h5 = 10 * t3 - 15 * t4 + 6 * t5
    h1 = tau - 6 * t3 + 8 * t4 - 3 * t5
    h4 = -4 * t3 + 7 * t4 - 3 * t5
    return h5 + m0 * h1 + m1 * h4


def node_slopes(X: np.ndarray, U: np.ndarray, stop: np.ndarray) -> np.ndarray:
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


class KeyProgress:
    """Power-law progress ``u`` as a function of intended time, through the nodes."""

    def __init__(self, X: np.ndarray, U: np.ndarray, stop: np.ndarray) -> None:
        self.X, self.U = X, U
        m = node_slopes(X, U, stop)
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
        return U[j] + (U[j + 1] - U[j]) * hermite5(tau, self.m0[j], self.m1[j])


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
    p = check_points(points)
    idx = np.asarray(key_index, dtype=np.int64)
    g = PathGeometry(p, params)
    uk = g.u_at(arc_length(p)[idx])
    return (uk - uk[0]) / max(uk[-1] - uk[0], 1e-300) * float(duration)


def smooth_noise(rng: np.random.Generator, n: int, dt: float, sigma_hz: float, dims: int) -> np.ndarray:
    """Gaussian low-pass white noise on a uniform grid, unit RMS per column: (n, dims)."""
    white = rng.standard_normal((n, dims))
    nf = _fft.next_fast_len(n, real=True)
    f = np.fft.rfftfreq(nf, dt)
    spec = _fft.rfft(white, nf, axis=0) * np.exp(-0.5 * (f / sigma_hz) ** 2)[:, None]
    out = _fft.irfft(spec, nf, axis=0)[:n]
    out -= out.mean(axis=0)
    rms = np.sqrt(np.mean(out ** 2, axis=0))
    return out / np.where(rms > 0, rms, 1.0)


def band_noise(rng: np.random.Generator, n: int, dt: float, f0: float, bw: float, dims: int) -> np.ndarray:
    """Narrow-band noise centred on ``f0`` Hz (Gaussian peak of std ``bw`` Hz), unit RMS per column."""
    white = rng.standard_normal((n, dims))
    nf = _fft.next_fast_len(n, real=True)
    f = np.fft.rfftfreq(nf, dt)
    gain = np.exp(-0.5 * ((f - f0) / max(bw, 1e-9)) ** 2)
    out = _fft.irfft(_fft.rfft(white, nf, axis=0) * gain[:, None], nf, axis=0)[:n]
    out -= out.mean(axis=0)
    rms = np.sqrt(np.mean(out ** 2, axis=0))
    return out / np.where(rms > 0, rms, 1.0)


def smoothstep5(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (10 - 15 * x + 6 * x * x)



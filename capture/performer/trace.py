"""A performed take: :func:`perform` (steps 3 to 5 of :mod:`capture.performer`) and its truth."""

from __future__ import annotations

import numpy as np
from scipy import fft as _fft

from capture.performer.params import CAREFUL, ONSET_FRACTION, PerformedTake, PerformerError, PerformerParams
from capture.performer.path import (
    KeyProgress,
    PathGeometry,
    arc_length,
    band_noise,
    check_points,
    path_cusps,
    resample_path,
    smooth_noise,
    smoothstep5,
    unit_vectors,
)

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
    p = check_points(points)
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
    g = PathGeometry(p, params)
    dims = p.shape[1]
    arc_pts = arc_length(p)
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
    cusp_s = path_cusps(g, params)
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
    prog = KeyProgress(NX, NU, Nstop)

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
        extra[a:b] += add * smoothstep5((xg[a:b] - (xc - params.hesitation_width / 2)) / params.hesitation_width)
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
    clean = resample_path(g.points, g.arc, s_s)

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
            lat = unit_vectors(lat)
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
        wn = smooth_noise(rng, nw, wgrid_dt, params.wobble_frequency, dims)
        wob = np.column_stack([np.interp(tt, np.arange(nw) * wgrid_dt, wn[:, j]) for j in range(dims)])
        tang = np.column_stack([np.interp(s_s, g.s, g.tangent[:, j]) for j in range(dims)])
        tang = unit_vectors(tang)
        wob = wob - np.sum(wob * tang, axis=1, keepdims=True) * tang
        dist = nearest_distance(s_s, np.sort(stop_s))
        taper = smoothstep5(dist / max(params.wobble_taper * g.size, 1e-300))
        xy += params.wobble * wob * taper[:, None]
    else:
        rng.standard_normal(3)  # fixed draw order
    f0 = float(rng.uniform(*params.tremor_band))
    if params.tremor > 0:
        tgrid_dt = 1.0 / max(200.0, 8.0 * params.tremor_band[1])
        nt = int(np.ceil(tt[-1] / tgrid_dt)) + 2
        tn = band_noise(rng, nt, tgrid_dt, f0, params.tremor_bandwidth, dims)
        xy += params.tremor * np.column_stack([np.interp(tt, np.arange(nt) * tgrid_dt, tn[:, j]) for j in range(dims)])
    # landing beside the start and gliding onto it; running on past the end and settling back
    r = rng.standard_normal(dims)
    r = r / max(float(np.linalg.norm(r)), 1e-300)
    if params.landing > 0 and lag > 0:
        m = tt < 0.5 * lag
        xy[m] += params.landing * r * (1.0 - smoothstep5(tt[m] / (0.5 * lag)))[:, None]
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
    if params.event_driven and xy.shape[0] > 2:
        # a report only where the position changed (and the press and the release)
        keep = np.concatenate([[True], np.any(xy[1:] != xy[:-1], axis=1)])
        keep[-1] = True
        tt, xy, clean, s_s = tt[keep], xy[keep], clean[keep], s_s[keep]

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


def nearest_distance(s: np.ndarray, stops: np.ndarray) -> np.ndarray:
    j = np.clip(np.searchsorted(stops, s), 1, stops.shape[0] - 1)
    return np.minimum(np.abs(s - stops[j - 1]), np.abs(stops[j] - s))

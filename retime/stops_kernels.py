"""numba kernel of :func:`retime.stops.movement_stop`'s least-squares fits (the numpy path: ``retime.stops``).

Module-level so that numba's on-disk cache holds it; imported only when
numba is available (:func:`retime.jit.compiled`).  The same normal
equations as the numpy path, summed sample by sample instead of by numpy's
pairwise reductions, so the same fits to rounding (the tests compare them).
"""

from __future__ import annotations

import math

import numpy as np

from retime.jit import njit_cached


@njit_cached
def tail_fits(ts, Ds, k0, k1, span, ends):  # pragma: no cover - compiled
    # for each end t1 = ends[e]: D ~ a x^3 + b x^4 + c x^5 + r over samples k0[e] <= j < k1[e],
    # x = max(t1 - ts[j], 0) / span[e]; the 4 x 4 normal equations (regularised as the numpy path) by Cholesky
    E = ends.shape[0]
    sse = np.empty(E)
    coef = np.empty((E, 4))
    G = np.empty((4, 4))
    g = np.empty(4)
    L = np.empty((4, 4))
    y = np.empty(4)
    for e in range(E):
        S3 = S4 = S5 = S6 = S7 = S8 = S9 = S10 = 0.0
        g3 = g4 = g5 = sD = sDD = 0.0
        t1 = ends[e]
        sp = span[e]
        for j in range(k0[e], k1[e]):
            d = Ds[j]
            sD += d
            sDD += d * d
            x = (t1 - ts[j]) / sp
            if x > 0.0:
                x3 = x * x * x
                x4 = x3 * x
                x5 = x4 * x
                S3 += x3
                S4 += x4
                S5 += x5
                S6 += x3 * x3
                S7 += x3 * x4
                S8 += x4 * x4
                S9 += x4 * x5
                S10 += x5 * x5
                g3 += x3 * d
                g4 += x4 * d
                g5 += x5 * d
        n = float(k1[e] - k0[e])
        G[0, 0], G[0, 1], G[0, 2], G[0, 3] = S6, S7, S8, S3
        G[1, 0], G[1, 1], G[1, 2], G[1, 3] = S7, S8, S9, S4
        G[2, 0], G[2, 1], G[2, 2], G[2, 3] = S8, S9, S10, S5
        G[3, 0], G[3, 1], G[3, 2], G[3, 3] = S3, S4, S5, n
        g[0], g[1], g[2], g[3] = g3, g4, g5, sD
        reg = 1e-12 * (S6 + S8 + S10 + n) + 1e-300
        for i in range(4):
            G[i, i] += reg
        # Cholesky G = L L^T, then L y = g, L^T c = y
        for i in range(4):
            for k in range(i + 1):
                s = G[i, k]
                for m in range(k):
                    s -= L[i, m] * L[k, m]
                if i == k:
                    L[i, i] = np.sqrt(s) if s > 0.0 else 1e-300
                else:
                    L[i, k] = s / L[k, k]
        for i in range(4):
            s = g[i]
            for m in range(i):
                s -= L[i, m] * y[m]
            y[i] = s / L[i, i]
        for i in range(3, -1, -1):
            s = y[i]
            for m in range(i + 1, 4):
                s -= L[m, i] * coef[e, m]
            coef[e, i] = s / L[i, i]
        sse[e] = sDD - (coef[e, 0] * g3 + coef[e, 1] * g4 + coef[e, 2] * g5 + coef[e, 3] * sD)
    return sse, coef


@njit_cached
def project(P, pg, sg, stride):  # pragma: no cover - compiled
    # retime.stops.arc_of_points point by point: the nearest of every stride-th vertex, the nearest vertex within a
    # stride of it, then the two segments beside that vertex (the same expressions, in the same order)
    n = P.shape[0]
    m = pg.shape[0]
    out = np.empty(n)
    for i in range(n):
        px = P[i, 0]
        py = P[i, 1]
        best = np.inf
        jc = 0
        for c in range(0, m, stride):
            dx = px - pg[c, 0]
            dy = py - pg[c, 1]
            d = dx * dx + dy * dy
            if d < best:
                best = d
                jc = c
        best = np.inf
        jn = 0
        for k in range(-stride, stride + 1):
            q = min(max(jc + k, 0), m - 1)
            dx = pg[q, 0] - px
            dy = pg[q, 1] - py
            d = dx * dx + dy * dy
            if d < best:
                best = d
                jn = q
        bs = sg[jn]
        dx = pg[jn, 0] - px
        dy = pg[jn, 1] - py
        bd = dx * dx + dy * dy
        for side in range(2):
            a = max(jn - 1, 0) if side == 0 else min(jn, m - 2)
            vx = pg[a + 1, 0] - pg[a, 0]
            vy = pg[a + 1, 1] - pg[a, 1]
            num = (px - pg[a, 0]) * vx + (py - pg[a, 1]) * vy
            f = num / max(vx * vx + vy * vy, 1e-300)
            f = min(max(f, 0.0), 1.0)
            ex = pg[a, 0] + f * vx - px
            ey = pg[a, 1] + f * vy - py
            d = ex * ex + ey * ey
            if d < bd:
                bs = sg[a] + f * (sg[a + 1] - sg[a])
                bd = d
        out[i] = bs
    return out


@njit_cached
def power_law(sm, step, floor):  # pragma: no cover - compiled
    # retime.stops.power_law_coordinate after its smoothing, ``floor`` its 1 / α (pixels): np.gradient's
    # differences (central inside, one sided at the ends), unit tangents, their gradient's norm capped at
    # 1 / (2 step), the weights and the trapezoid sums, the same expressions in the same order
    n = sm.shape[0]
    d1 = np.empty((n, 2))
    for c in range(2):
        d1[0, c] = (sm[1, c] - sm[0, c]) / step
        d1[n - 1, c] = (sm[n - 1, c] - sm[n - 2, c]) / step
        for i in range(1, n - 1):
            d1[i, c] = (sm[i + 1, c] - sm[i - 1, c]) / (2.0 * step)
    tang = np.empty((n, 2))
    for i in range(n):
        nr = np.sqrt(d1[i, 0] * d1[i, 0] + d1[i, 1] * d1[i, 1])
        nr = max(nr, 1e-300)
        tang[i, 0] = d1[i, 0] / nr
        tang[i, 1] = d1[i, 1] / nr
    alpha = 1.0 / max(floor, 1e-300)
    cap = 0.5 / step
    w = np.empty(n)
    for i in range(n):
        if i == 0:
            gx, gy = (tang[1, 0] - tang[0, 0]) / step, (tang[1, 1] - tang[0, 1]) / step
        elif i == n - 1:
            gx, gy = (tang[n - 1, 0] - tang[n - 2, 0]) / step, (tang[n - 1, 1] - tang[n - 2, 1]) / step
        else:
            gx = (tang[i + 1, 0] - tang[i - 1, 0]) / (2.0 * step)
            gy = (tang[i + 1, 1] - tang[i - 1, 1]) / (2.0 * step)
        kappa = min(np.sqrt(gx * gx + gy * gy), cap)
        w[i] = ((kappa + alpha) / alpha) ** (1.0 / 3.0)
    u = np.empty(n)
    u[0] = 0.0
    acc = 0.0
    for i in range(1, n):
        acc += 0.5 * (w[i] + w[i - 1]) * step
        u[i] = acc
    return u


@njit_cached
def _fits_one(ts, Ds, k0, k1, ends):  # pragma: no cover - compiled
    # tail_fits over one window's ends (the same per-end arithmetic as tail_fits)
    e = ends.shape[0]
    K0 = np.full(e, k0, dtype=np.int64)
    K1 = np.full(e, k1, dtype=np.int64)
    span = np.full(e, ts[k1 - 1] - ts[k0])
    return tail_fits(ts, Ds, K0, K1, span, ends)


@njit_cached
def _arange(start, stop, step):  # pragma: no cover - compiled
    # np.arange(start, stop, step) for floats: its length and its values (start + i * delta, delta as numpy
    # takes it, the second value less the first)
    n = int(np.ceil((stop - start) / step))
    if n <= 0:
        return np.empty(0)
    out = np.empty(n)
    out[0] = start
    if n > 1:
        delta = (start + step) - start
        for i in range(1, n):
            out[i] = start + i * delta
    return out


@njit_cached
def settles_back(tt, P, p, k, radius, bound, within, hold):  # pragma: no cover - compiled
    # retime.stops.settles_back
    n = tt.shape[0]
    r2, b2 = radius * radius, bound * bound
    far = 0.0
    gone = False
    for j in range(k, n):
        dx = P[j, 0] - p[0]
        dy = P[j, 1] - p[1]
        d2 = dx * dx + dy * dy
        if d2 <= r2 and gone and tt[j] - tt[k] <= within:
            if far > b2:
                return False
            last = tt[n - 1]
            for i in range(j + 1, n):
                ex = P[i, 0] - p[0]
                ey = P[i, 1] - p[1]
                if ex * ex + ey * ey > r2:
                    last = tt[i - 1]
                    break
            if last - tt[j] >= hold:
                return True
        far = max(far, d2)
        gone = gone or d2 > r2
        if gone and tt[j] - tt[k] > within:
            return False
    return not gone


@njit_cached
def stop_fit(tt, P, D, way, seg, noise, p0, u_way, fracs, quantum_step, close_tol,
             unseen):  # pragma: no cover - compiled
    # retime.stops.movement_stop's windows (_window) and fits (_fit_windows) in one pass: the same tests in
    # the same order.  Returns (status, estimates): status 1 for a pen seen still (no stop to fit), else 0.
    n = tt.shape[0]
    run_lim = max(4.0 * noise, 1.5) ** 2  # (retime.stops.rest_radius)
    still_lim = 0.1 * max(2.0 * noise, 0.5)
    wk0 = np.empty(fracs.shape[0], dtype=np.int64)
    wk1 = np.empty(fracs.shape[0], dtype=np.int64)
    nw = 0
    for w in range(fracs.shape[0]):
        reach = fracs[w] * seg
        k0 = 0
        for j in range(n - 1, -1, -1):
            if way[j] > reach:
                k0 = j + 1
                break
        if n - k0 < 8:
            continue
        dmin = D[k0]
        for j in range(k0 + 1, n):
            dmin = min(dmin, D[j])
        kc = k0  # the first sample within the device's quantum (0: none) of the closest
        while D[kc] > dmin + close_tol:
            kc += 1
        t_close = tt[kc]
        quarter = 0.25 * (t_close - tt[k0])
        lim_t = t_close + max(0.12 + unseen, quarter)
        if unseen > 0.0:  # (only a pen unseen since: a device that reported a move did see it)
            for j in range(kc, n):
                if tt[j] > lim_t:
                    break
                if P[j, 0] != P[kc, 0] or P[j, 1] != P[kc, 1]:
                    lim_t = t_close + max(0.12, quarter)
                    break
        k1 = n
        for j in range(n):
            if tt[j] > lim_t:
                k1 = j
                break
        runs = False
        for j in range(kc, k1):
            dx = P[j, 0] - p0[0]
            dy = P[j, 1] - p0[1]
            if dx * dx + dy * dy > run_lim:
                runs = True
        if k1 > kc and runs and not settles_back(tt, P, p0, kc, math.sqrt(run_lim), 0.1 * reach, 0.5, 0.1):
            continue
        if k1 - kc >= 7:
            m = k1 - kc - 2
            dd = np.empty(2 * m)
            for j in range(m):
                for c in range(2):
                    dd[2 * j + c] = abs(P[kc + j + 2, c] - 2.0 * P[kc + j + 1, c] + P[kc + j, c])
            eps = 4.0 * np.median(dd) / (0.6745 * np.sqrt(6.0))
            if eps < still_lim:
                far = 0.0
                for j in range(kc, k1):
                    dx = P[j, 0] - P[k1 - 1, 0]
                    dy = P[j, 1] - P[k1 - 1, 1]
                    far = max(far, np.sqrt(dx * dx + dy * dy))
                step_in = 0.0
                if kc > 0:
                    dx = P[kc, 0] - P[kc - 1, 0]
                    dy = P[kc, 1] - P[kc - 1, 1]
                    step_in = np.sqrt(dx * dx + dy * dy)
                if far <= 4.0 * eps and step_in <= quantum_step:
                    return 1, np.empty(0)
        if k1 - k0 < 8 or tt[k1 - 1] - tt[k0] < 0.05:
            continue
        wk0[nw] = k0
        wk1[nw] = k1
        nw += 1
    ests = np.empty(nw)
    ne = 0
    if nw < 3:
        return 0, ests[:0]
    for w in range(nw):
        k0, k1 = wk0[w], wk1[w]
        g = _arange(tt[k0] + 0.01, tt[k1 - 1] - 0.01, 0.01)
        if g.shape[0] < 3:
            continue
        sse, _ = _fits_one(tt, D, k0, k1, g)
        k = 0
        for i in range(1, g.shape[0]):
            if sse[i] < sse[k]:
                k = i
        good = k < g.shape[0] - 1
        f = _arange(g[max(k - 1, 0)], g[min(k + 1, g.shape[0] - 1)] + 1e-12, 0.001)
        sse_f, coef = _fits_one(tt, D, k0, k1, f)
        kf = 0
        for i in range(1, f.shape[0]):
            if sse_f[i] < sse_f[kf]:
                kf = i
        if not good:
            continue
        t1 = f[kf]
        span = tt[k1 - 1] - tt[k0]
        stop = max(t1 - tt[k0], 1e-9) / span
        step = stop / 63.0
        prev = 0.0
        worst = np.inf
        for i in range(64):
            x = i * step if i < 63 else stop
            v = coef[kf, 0] * x ** 3 + coef[kf, 1] * x ** 4 + coef[kf, 2] * x ** 5
            if i > 0:
                worst = min(worst, v - prev)
            prev = v
        if worst >= -0.02 * u_way:
            ests[ne] = t1
            ne += 1
    return 0, ests[:ne]

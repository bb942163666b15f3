"""numba kernel of :func:`retime.stops.movement_stop`'s least-squares fits (the numpy path: ``retime.stops``).

Module-level so that numba's on-disk cache holds it; imported only when
numba is available (:func:`retime.jit.compiled`).  The same normal
equations as the numpy path, summed sample by sample instead of by numpy's
pairwise reductions, so the same fits to rounding (the tests compare them).
"""

from __future__ import annotations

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
    # retime.stops._project point by point: the nearest of every stride-th vertex, the nearest vertex within a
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
def power_law(sm, step, size):  # pragma: no cover - compiled
    # retime.stops.power_law_coordinate after its smoothing: np.gradient's differences (central inside, one
    # sided at the ends), unit tangents, their gradient's norm capped at 1 / (2 step), the weights and the
    # trapezoid sums, the same expressions in the same order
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
    alpha = 1.0 / max(size, 1e-300)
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

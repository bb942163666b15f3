"""numba kernels of :mod:`retime.features` (its numpy paths are the reference: the same values, tested).

Module-level so that numba's on-disk cache holds them and one kernel can
call another (the turning points call the hysteresis loop) without either
being compiled again in every process; imported only when
numba is available (:func:`retime.jit.compiled`).
"""

from __future__ import annotations

import numpy as np

from retime.jit import njit_cached


@njit_cached
def hysteresis(vals, u):  # pragma: no cover - compiled
    # retime.features._hysteresis: the turning points kept among candidate values vals with hysteresis u
    k = vals.shape[0]
    keep_i = np.empty(k, np.int64)
    keep_max = np.empty(k, np.bool_)
    q = 0
    trend = 0
    ref = vals[0]
    ext_j = 0
    for j in range(1, k):
        x = vals[j]
        if trend == 0:
            if x - ref >= u:
                trend = 1
                ext_j = j
            elif ref - x >= u:
                trend = -1
                ext_j = j
        elif trend > 0:
            if x >= vals[ext_j]:
                ext_j = j
            elif vals[ext_j] - x >= u:
                keep_i[q] = ext_j
                keep_max[q] = True
                q += 1
                trend = -1
                ext_j = j
        else:
            if x <= vals[ext_j]:
                ext_j = j
            elif x - vals[ext_j] >= u:
                keep_i[q] = ext_j
                keep_max[q] = False
                q += 1
                trend = 1
                ext_j = j
    return keep_i[:q].copy(), keep_max[:q].copy()


@njit_cached
def turning(v, u):  # pragma: no cover - compiled
    # the candidates of _turning_points_numpy: the middle of the plateau between two moving steps whose signs
    # differ (np.sign: 1, -1, or NaN, and NaN differs from everything), then the hysteresis loop on them and
    # the interior points it keeps
    n = v.shape[0]
    seq = np.empty(n + 1, np.int64)
    seq[0] = 0
    k = 1
    n_moving = 0
    prev_i = -1
    prev_sg = 0.0
    for i in range(n - 1):
        d = v[i + 1] - v[i]
        if d != 0:
            sg = 1.0 if d > 0 else (-1.0 if d < 0 else np.nan)
            if prev_i >= 0 and sg != prev_sg:
                seq[k] = (prev_i + 1 + i) // 2
                k += 1
            prev_i = i
            prev_sg = sg
            n_moving += 1
    if n_moving < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.bool_)
    seq[k] = n - 1
    k += 1
    vals = np.empty(k)
    for j in range(k):
        vals[j] = v[seq[j]]
    keep_i, keep_max = hysteresis(vals, u)
    idx = np.empty(keep_i.shape[0], np.int64)
    is_max = np.empty(keep_i.shape[0], np.bool_)
    q = 0
    for r in range(keep_i.shape[0]):
        at = seq[keep_i[r]]
        if 0 < at < n - 1:  # (kept interior points only)
            idx[q] = at
            is_max[q] = keep_max[r]
            q += 1
    return idx[:q].copy(), is_max[:q].copy()


@njit_cached
def bend_cos(s, p, su, px, py, theta_d, thr):  # pragma: no cover - compiled
    # bend_angles' numpy path, sample by sample: the chords to np.interp's points theta_d of arc before and
    # after (numpy's search and formula, as retime.interp), their row_norms, the mask, and the cosine
    # (a0 b0 + a1 b1, the sum np.einsum forms for two components) over the product of the lengths.
    # (np.interp's search and formula are written out here, as in retime.interp's kernel and
    # follow_kernels._interp: one search shared by all three, a kernel each called, made this one 250 ->
    # 380 us on 5,000 points and retime.interp's 160 -> 230 us, and numba's disk cache does not notice a
    # change in a kernel another module's kernel calls)
    n = s.shape[0]
    m = su.shape[0]
    cos = np.zeros(n)
    ok = np.zeros(n, np.bool_)
    A = np.empty((2, n))
    B = np.empty((2, n))
    for side in range(2):
        j = 0
        for i in range(n):
            x = s[i] - theta_d if side == 0 else s[i] + theta_d
            if m == 1:
                vx, vy = px[0], py[0]
            elif x != x:
                vx, vy = x, x
            elif x > su[m - 1]:
                vx, vy = px[m - 1], py[m - 1]
            elif x < su[0]:
                vx, vy = px[0], py[0]
            else:
                if j > m - 1:
                    j = m - 1
                if su[j] <= x:
                    steps = 0
                    while j + 1 < m and su[j + 1] <= x and steps < 8:
                        j += 1
                        steps += 1
                    if j + 1 < m and su[j + 1] <= x:
                        lo, hi = j + 1, m
                        while lo < hi:
                            mid = lo + ((hi - lo) >> 1)
                            if x >= su[mid]:
                                lo = mid + 1
                            else:
                                hi = mid
                        j = lo - 1
                else:
                    lo, hi = 0, j
                    while lo < hi:
                        mid = lo + ((hi - lo) >> 1)
                        if x >= su[mid]:
                            lo = mid + 1
                        else:
                            hi = mid
                    j = lo - 1
                if j == m - 1 or su[j] == x:
                    vx, vy = px[j], py[j]
                else:
                    dx = su[j + 1] - su[j]
                    sx = (px[j + 1] - px[j]) / dx
                    rx = sx * (x - su[j]) + px[j]
                    if rx != rx:
                        rx = sx * (x - su[j + 1]) + px[j + 1]
                        if rx != rx and px[j] == px[j + 1]:
                            rx = px[j]
                    sy = (py[j + 1] - py[j]) / dx
                    ry = sy * (x - su[j]) + py[j]
                    if ry != ry:
                        ry = sy * (x - su[j + 1]) + py[j + 1]
                        if ry != ry and py[j] == py[j + 1]:
                            ry = py[j]
                    vx, vy = rx, ry
            if side == 0:
                A[0, i] = vx - p[i, 0]
                A[1, i] = vy - p[i, 1]
            else:
                B[0, i] = vx - p[i, 0]
                B[1, i] = vy - p[i, 1]
    last = s[n - 1]
    for i in range(n):
        a0, a1, b0, b1 = A[0, i], A[1, i], B[0, i], B[1, i]
        sa = a0 * a0
        sa += a1 * a1
        sb = b0 * b0
        sb += b1 * b1
        na = np.sqrt(sa)
        nb = np.sqrt(sb)
        if (s[i] - theta_d >= 0) and (s[i] + theta_d <= last) and na > thr and nb > thr:
            ok[i] = True
            cos[i] = (a0 * b0 + a1 * b1) / (na * nb)
    return cos, ok

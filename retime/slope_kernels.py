"""numba kernels of the slope-constrained dynamic program (:func:`retime.alignment.slope_dp`).

Module-level functions so that numba's on-disk cache holds them: kernels
defined inside a function and calling one another were compiled again in
every process (about 4 s before the first match).  Imported only when
numba is available (:func:`retime.jit.compiled`); :mod:`retime.robust`
documents what each one computes and holds the numpy fallback.
"""

from __future__ import annotations

import numpy as np

from retime.jit import njit_cached


@njit_cached
def _row3(Dr, Dr1, Dr2, Dr3, Ci, Cu, Cuu, bi, j0, j1):  # pragma: no cover - compiled
    # one row of the table at the default slope limit (3) with every step possible, columns j0..j1
    # (j0 >= 3): the comparisons of the general loop in the same order (diagonal, (1, 2), (1, 3),
    # (2, 1), (3, 1); a later step only if strictly cheaper), as selects on views starting at 0 so
    # that the loop vectorises
    L = j1 + 1 - j0
    if L <= 0:
        return
    ci = Ci[j0:j1 + 1]
    h1a = Ci[j0 - 1:j1]
    h2a = Ci[j0 - 2:j1 - 1]
    cu = Cu[j0:j1 + 1]
    cuu = Cuu[j0:j1 + 1]
    d11 = Dr1[j0 - 1:j1]
    d12 = Dr1[j0 - 2:j1 - 1]
    d13 = Dr1[j0 - 3:j1 - 2]
    d21 = Dr2[j0 - 1:j1]
    d31 = Dr3[j0 - 1:j1]
    out = Dr[j0:j1 + 1]
    bo = bi[j0:j1 + 1]
    for q in range(L):
        h1 = h1a[q]
        best = d11[q]
        arg = np.uint8(0)
        c = d12[q] + h1
        t = c < best
        arg = np.uint8(1) if t else arg
        best = c if t else best
        c = d13[q] + (h1 + h2a[q])
        t = c < best
        arg = np.uint8(3) if t else arg
        best = c if t else best
        v1 = cu[q]
        c = d21[q] + v1
        t = c < best
        arg = np.uint8(2) if t else arg
        best = c if t else best
        c = d31[q] + (v1 + cuu[q])
        t = c < best
        arg = np.uint8(4) if t else arg
        best = c if t else best
        out[q] = best + ci[q]
        bo[q] = arg

@njit_cached
def _ends(start_ok, end_ok):  # pragma: no cover - compiled
    # first and last column where a match may start, and where it may end (-1: none)
    s0, s1, e0, e1 = -1, -1, -1, -1
    for j in range(start_ok.shape[0]):
        if start_ok[j]:
            if s0 < 0:
                s0 = j
            s1 = j
        if end_ok[j]:
            if e0 < 0:
                e0 = j
            e1 = j
    return s0, s1, e0, e1

@njit_cached
def _band(n, m, K, s0, s1, e0, e1):  # pragma: no cover - compiled
    # per row, the columns reachable from a start column and able to reach an end column
    lo_r = np.empty(n, np.int64)
    hi_r = np.empty(n, np.int64)
    lo_r[0] = 0
    hi_r[0] = m - 1
    for i in range(1, n):
        rest = n - 1 - i
        lo_r[i] = max(1, s0 + (i + K - 1) // K, e0 - K * rest)
        hi_r[i] = min(m - 1, s1 + K * i, e1 - (rest + K - 1) // K)
    return lo_r, hi_r

@njit_cached
def _row(D, C, cmod, i, lo, hi, K, back_i):  # pragma: no cover - compiled
    # row i >= 1 of the table, into the ring D of the last K+1 rows; the cost of row i - k is
    # C[(i - k) % cmod] (the whole cost table with cmod = n, or a ring of its last K rows with cmod = K)
    m = D.shape[1]
    Dr = D[i % (K + 1)]
    if lo > hi:
        for j in range(m):
            Dr[j] = np.inf
        return
    for j in range(lo):
        Dr[j] = np.inf
    for j in range(hi + 1, m):
        Dr[j] = np.inf
    Ci = C[i % cmod]
    Dr1 = D[(i - 1) % (K + 1)]
    kh = K if i >= K else i  # vertical steps possible: k <= i
    if K == 3 and i >= 3:
        # the default slope limit, every step possible: the same comparisons in the same order, unrolled
        j_fast = max(lo, 3)
        _row3(Dr, Dr1, D[(i - 2) % 4], D[(i - 3) % 4], Ci, C[(i - 1) % cmod], C[(i - 2) % cmod], back_i,
              j_fast, hi)
        hi_gen = min(hi, j_fast - 1)
    else:
        hi_gen = hi
    for j in range(lo, hi_gen + 1):
        best = Dr1[j - 1]
        arg = 0
        acc = 0.0
        for k in range(2, K + 1):
            if j - k < 0:
                break
            acc += Ci[j - k + 1]
            c = Dr1[j - k] + acc
            if c < best:
                best = c
                arg = 2 * k - 3
        acc = 0.0
        for k in range(2, kh + 1):
            acc += C[(i - k + 1) % cmod, j]
            c = D[(i - k) % (K + 1), j - 1] + acc
            if c < best:
                best = c
                arg = 2 * k - 2
        Dr[j] = best + Ci[j]
        back_i[j] = arg

@njit_cached
def fill(C, start_ok, end_ok, K, back):  # pragma: no cover - compiled
    n, m = C.shape
    D = np.empty((K + 1, m))  # ring of the last K+1 rows
    out = np.full(m, np.inf)
    s0, s1, e0, e1 = _ends(start_ok, end_ok)
    if s0 < 0 or e0 < 0:
        return out
    for j in range(m):
        D[0, j] = C[0, j] if start_ok[j] else np.inf
    lo_r, hi_r = _band(n, m, K, s0, s1, e0, e1)
    for i in range(1, n):
        _row(D, C, n, i, lo_r[i], hi_r[i], K, back[i])
    last = D[(n - 1) % (K + 1)]
    for j in range(m):
        out[j] = last[j]
    return out

@njit_cached
def fill_points(M, X, tM, tX, a, w, start_ok, end_ok, K, back):  # pragma: no cover - compiled
    # fill() over the cost of cost_matrix(M, X, tM, tX, a, w) (2-D points), computed row by row on the
    # band only, into a ring of the last K rows: the same cost values, the same comparisons
    n = M.shape[0]
    m = X.shape[0]
    Xx = np.ascontiguousarray(X[:, 0])
    Xy = np.ascontiguousarray(X[:, 1])
    tXx = np.ascontiguousarray(tX[:, 0])
    tXy = np.ascontiguousarray(tX[:, 1])
    D = np.empty((K + 1, m))  # ring of the last K+1 rows of the table
    Cr = np.empty((K, m))  # ring of the last K rows of the cost
    out = np.full(m, np.inf)
    s0, s1, e0, e1 = _ends(start_ok, end_ok)
    if s0 < 0 or e0 < 0:
        return out
    lo_r, hi_r = _band(n, m, K, s0, s1, e0, e1)
    for i in range(n):
        # the cost of row i where this row's steps or the next K-1 rows' steps read it
        c_lo = 0 if i == 0 else max(0, lo_r[i] - K + 1)
        c_hi = m - 1 if i == 0 else hi_r[min(n - 1, i + K - 1)]
        Ci = Cr[i % K]
        mx, my, tx, ty = M[i, 0], M[i, 1], tM[i, 0], tM[i, 1]
        if c_hi >= c_lo:  # views from 0, so that the loop vectorises
            cc = Ci[c_lo:c_hi + 1]
            xs = Xx[c_lo:c_hi + 1]
            ys = Xy[c_lo:c_hi + 1]
            txs = tXx[c_lo:c_hi + 1]
            tys = tXy[c_lo:c_hi + 1]
            for q in range(c_hi + 1 - c_lo):
                dx = mx - xs[q]
                dy = my - ys[q]
                cc[q] = (dx * dx + dy * dy) * a + w * (1.0 - tx * txs[q] - ty * tys[q])
        if i == 0:
            for j in range(m):
                D[0, j] = Ci[j] if start_ok[j] else np.inf
            continue
        _row(D, Cr, K, i, lo_r[i], hi_r[i], K, back[i])
    last = D[(n - 1) % (K + 1)]
    for j in range(m):
        out[j] = last[j]
    return out

@njit_cached
def trace(back, j):  # pragma: no cover - compiled
    n = back.shape[0]
    out = np.empty((back.shape[0] + back.shape[1], 2), np.int64)
    q = 0
    i = n - 1
    out[q, 0] = i
    out[q, 1] = j
    q += 1
    while i > 0:
        a = back[i, j]
        if a == 0:
            i -= 1
            j -= 1
        elif a % 2 == 1:  # (1, k)
            k = (a + 3) // 2
            for s in range(1, k):
                out[q, 0] = i
                out[q, 1] = j - s
                q += 1
            i -= 1
            j -= k
        else:  # (k, 1)
            k = (a + 2) // 2
            for s in range(1, k):
                out[q, 0] = i - s
                out[q, 1] = j
                q += 1
            i -= k
            j -= 1
        out[q, 0] = i
        out[q, 1] = j
        q += 1
    return out[:q][::-1].copy()

"""numba kernels of the slope-constrained dynamic program (:func:`retime.alignment.slope_dp`).

Module-level functions so that numba's on-disk cache holds them: kernels
defined inside a function and calling one another were compiled again in
every process (about 4 s before the first match).  Imported only when
numba is available (:func:`retime.jit.compiled`); :mod:`retime.robust`
documents what each one computes and holds the numpy fallback.
"""

from __future__ import annotations

import math

import numpy as np

from retime.jit import njit_cached


@njit_cached
def _row3(D, C, cmod, back, i, j0, j1):  # pragma: no cover - compiled
    # row i >= 3 of the table at the default slope limit (3) with every step possible, columns j0..j1
    # (j0 >= 3): the comparisons of the general loop in the same order (diagonal, (1, 2), (1, 3),
    # (2, 1), (3, 1); a later step only if strictly cheaper), as selects, the arrays indexed with unsigned
    # numbers (no wraparound test, no views: the loop vectorises and a call costs little)
    if j1 < j0:
        return
    one, two, three = np.uint64(1), np.uint64(2), np.uint64(3)
    r0, r1, r2, r3 = np.uint64(i % 4), np.uint64((i - 1) % 4), np.uint64((i - 2) % 4), np.uint64((i - 3) % 4)
    c0, c1, c2 = np.uint64(i % cmod), np.uint64((i - 1) % cmod), np.uint64((i - 2) % cmod)
    bi = np.uint64(i)
    for j in range(np.uint64(j0), np.uint64(j1) + one):
        h1 = C[c0, j - one]
        best = D[r1, j - one]
        arg = np.uint8(0)
        c = D[r1, j - two] + h1
        t = c < best
        arg = np.uint8(1) if t else arg
        best = c if t else best
        c = D[r1, j - three] + (h1 + C[c0, j - two])
        t = c < best
        arg = np.uint8(3) if t else arg
        best = c if t else best
        v1 = C[c1, j]
        c = D[r2, j - one] + v1
        t = c < best
        arg = np.uint8(2) if t else arg
        best = c if t else best
        c = D[r3, j - one] + (v1 + C[c2, j])
        t = c < best
        arg = np.uint8(4) if t else arg
        best = c if t else best
        D[r0, j] = best + C[c0, j]
        back[bi, j] = arg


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
def _row(D, C, cmod, i, lo, hi, K, back):  # pragma: no cover - compiled
    # row i >= 1 of the table, into the ring D of the last K+1 rows; the cost of row i - k is
    # C[(i - k) % cmod] (the whole cost table with cmod = n, or a ring of its last K rows with cmod = K)
    m = D.shape[1]
    r0 = i % (K + 1)
    if lo > hi:
        for j in range(m):
            D[r0, j] = np.inf
        return
    for j in range(lo):
        D[r0, j] = np.inf
    for j in range(hi + 1, m):
        D[r0, j] = np.inf
    _row_cells(D, C, cmod, i, lo, hi, K, back)


@njit_cached
def _row_cells(D, C, cmod, i, lo, hi, K, back):  # pragma: no cover - compiled
    # _row's cells lo..hi (lo <= hi), the others left as they are
    r0 = i % (K + 1)
    r1 = (i - 1) % (K + 1)
    c0 = i % cmod
    kh = K if i >= K else i  # vertical steps possible: k <= i
    if K == 3 and i >= 3:
        # the default slope limit, every step possible: the same comparisons in the same order, unrolled
        j_fast = max(lo, 3)
        _row3(D, C, cmod, back, i, j_fast, hi)
        hi_gen = min(hi, j_fast - 1)
    else:
        hi_gen = hi
    for j in range(lo, hi_gen + 1):
        best = D[r1, j - 1]
        arg = 0
        acc = 0.0
        for k in range(2, K + 1):
            if j - k < 0:
                break
            acc += C[c0, j - k + 1]
            c = D[r1, j - k] + acc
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
        D[r0, j] = best + C[c0, j]
        back[i, j] = arg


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
        _row(D, C, n, i, lo_r[i], hi_r[i], K, back)
    last = D[(n - 1) % (K + 1)]
    for j in range(m):
        out[j] = last[j]
    return out

@njit_cached
def fill_points(M, X, tM, tX, a, w, start_ok, end_ok, K, back):  # pragma: no cover - compiled
    # fill() over the cost of cost_matrix(M, X, tM, tX, a, w) (2-D points), computed row by row on the
    # band only, into a ring of the last K rows: the same cost values, the same comparisons; first on the cells
    # a best path can pass through only (_pass), whose last row has the same least cost at the same first end
    # column and the same back pointers along the path from it (elsewhere it may read inf)
    n = M.shape[0]
    m = X.shape[0]
    Xx = np.ascontiguousarray(X[:, 0])
    Xy = np.ascontiguousarray(X[:, 1])
    tXx = np.ascontiguousarray(tX[:, 0])
    tXy = np.ascontiguousarray(tX[:, 1])
    out = np.full(m, np.inf)
    s0, s1, e0, e1 = _ends(start_ok, end_ok)
    if s0 < 0 or e0 < 0:
        return out
    lo_r, hi_r = _band(n, m, K, s0, s1, e0, e1)
    slack = _prune_slack(M, X, tM, tX, a, w)
    if slack >= 0.0:
        # a first pass on a beam about each row's best cell: the cost of a path, at least the optimum; then only
        # the cells a path within that cost (and the slack) can pass through (see _pass: the same best path)
        _pass(M, Xx, Xy, tM, tXx, tXy, a, w, start_ok, K, lo_r, hi_r, s0, s1, np.inf, _BEAM, back, out)
        ub = _end_min(out, end_ok)
        if ub < np.inf:
            _pass(M, Xx, Xy, tM, tXx, tXy, a, w, start_ok, K, lo_r, hi_r, s0, s1,
                  ub + slack * (1.0 + abs(ub)), 0, back, out)
            if _end_min(out, end_ok) < np.inf:
                return out
    D = np.empty((K + 1, m))  # ring of the last K+1 rows of the table
    Cr = np.empty((K, m))  # ring of the last K rows of the cost
    for i in range(n):
        # the cost of row i where this row's steps or the next K-1 rows' steps read it
        c_lo = 0 if i == 0 else max(0, lo_r[i] - K + 1)
        c_hi = m - 1 if i == 0 else hi_r[min(n - 1, i + K - 1)]
        _cost_span(Cr, i % K, M[i, 0], M[i, 1], tM[i, 0], tM[i, 1], Xx, Xy, tXx, tXy, a, w, c_lo, c_hi)
        if i == 0:
            for j in range(m):
                D[0, j] = Cr[0, j] if start_ok[j] else np.inf
            continue
        _row(D, Cr, K, i, lo_r[i], hi_r[i], K, back)
    last = D[(n - 1) % (K + 1)]
    for j in range(m):
        out[j] = last[j]
    return out

_BEAM = 12  # columns either side of each row's best cell that the first pass of fill_points keeps


@njit_cached
def _cost_span(Cr, r, mx, my, tx, ty, Xx, Xy, tXx, tXy, a, w, j0, j1):  # pragma: no cover - compiled
    # cost_matrix's row of the point (mx, my), tangent (tx, ty), at columns j0..j1, into row r of Cr
    # (indexed with unsigned numbers, no views: it vectorises)
    if j1 < j0:
        return
    ru = np.uint64(r)
    for j in range(np.uint64(j0), np.uint64(j1) + np.uint64(1)):
        dx = mx - Xx[j]
        dy = my - Xy[j]
        Cr[ru, j] = (dx * dx + dy * dy) * a + w * (1.0 - tx * tXx[j] - ty * tXy[j])


@njit_cached
def _prune_slack(M, X, tM, tX, a, w):  # pragma: no cover - compiled
    # how far above the least cost a cell of a best path may lie, relative to (1 + that cost), or -1.0: no
    # pruning (a number that is not finite, a negative weight). A cost is at least -delta (unit tangents: a
    # rounding's worth below 0); along a path of at most n + m cells a sum can fall by that much a cell, and
    # each addition rounds (1e-15 a cell, relative, covers both with room)
    if not (math.isfinite(a) and math.isfinite(w) and a >= 0.0 and w >= 0.0):
        return -1.0
    n, m = M.shape[0], X.shape[0]
    tm = 0.0
    for i in range(n):
        if not (math.isfinite(M[i, 0]) and math.isfinite(M[i, 1]) and math.isfinite(tM[i, 0])
                and math.isfinite(tM[i, 1])):
            return -1.0
        tm = max(tm, math.sqrt(tM[i, 0] * tM[i, 0] + tM[i, 1] * tM[i, 1]))
    tx = 0.0
    for j in range(m):
        if not (math.isfinite(X[j, 0]) and math.isfinite(X[j, 1]) and math.isfinite(tX[j, 0])
                and math.isfinite(tX[j, 1])):
            return -1.0
        tx = max(tx, math.sqrt(tX[j, 0] * tX[j, 0] + tX[j, 1] * tX[j, 1]))
    T = tm * tx * (1.0 + 1e-15)
    delta = max(0.0, w * (T - 1.0)) + 1e-15 * w * (1.0 + T)
    nm = n + m + 4
    return 2.0 * nm * delta + 1e-15 * nm * (1.0 + 2.0 * nm * delta) + 1e-300


@njit_cached
def _end_min(row, end_ok):  # pragma: no cover - compiled
    best = np.inf
    for j in range(row.shape[0]):
        if end_ok[j] and row[j] < best:
            best = row[j]
    return best


@njit_cached
def _cost_need(Cr, cl, ch, r, K, M, tM, Xx, Xy, tXx, tXy, a, w, j0, j1):  # pragma: no cover - compiled
    # row r's cost in the ring Cr computed at least over columns j0..j1 (cl, ch: each slot's computed span)
    s = r % K
    if j1 < j0 or (cl[s] <= j0 and j1 <= ch[s]):
        return
    mx, my, tx, ty = M[r, 0], M[r, 1], tM[r, 0], tM[r, 1]
    if ch[s] < cl[s]:
        _cost_span(Cr, s, mx, my, tx, ty, Xx, Xy, tXx, tXy, a, w, j0, j1)
        cl[s], ch[s] = j0, j1
        return
    if j0 < cl[s]:
        _cost_span(Cr, s, mx, my, tx, ty, Xx, Xy, tXx, tXy, a, w, j0, cl[s] - 1)
        cl[s] = j0
    if j1 > ch[s]:
        _cost_span(Cr, s, mx, my, tx, ty, Xx, Xy, tXx, tXy, a, w, ch[s] + 1, j1)
        ch[s] = j1


@njit_cached
def _pass(M, Xx, Xy, tM, tXx, tXy, a, w, start_ok, K, lo_r, hi_r, s0, s1, thr, beam, back, out):  # pragma: no cover
    # fill_points on the cells a path through a kept cell of the last K rows can reach (within the band): kept
    # are a row's cells at most thr, or (beam > 0) those within beam columns of its best; every other cell
    # reads inf. The last row into out.
    # Why a best path comes out the same with thr at least its cost plus the slack: along it no cell lies above
    # thr, so each of its cells is reached, from the same cell at the same cost (by induction from row 0); every
    # other cell is a least cost over fewer ways in, never below its own, so no comparison along the path turns
    # out otherwise (a later way in wins only if strictly cheaper), nor the first least cost of the last row.
    # With beam, every finite cell is still the cost of a path: the least at the end is at least the optimum.
    # With thr inf, every cell a path reaches is computed: the table itself.
    # (The rows are computed here, not by _row: a call per row that passes arrays counts references to them,
    # which cost more than the few cells of a pruned row.)
    n = M.shape[0]
    m = Xx.shape[0]
    D = np.full((K + 1, m), np.inf)
    dl = np.zeros(K + 1, np.int64)
    dh = np.full(K + 1, -1, np.int64)
    Cr = np.empty((K, m))
    cl = np.zeros(K, np.int64)
    ch = np.full(K, -1, np.int64)
    alo = np.zeros(n, np.int64)
    ahi = np.full(n, -1, np.int64)
    one, two, three = np.uint64(1), np.uint64(2), np.uint64(3)
    for i in range(n):
        # the columns of row i a path through a kept cell of the last K rows reaches (row 0: the starts)
        lo, hi = s0, s1
        p_lo, p_hi = m, -1  # the kept columns of rows i - K + 1 .. i - 1 (whose next rows read this row's cost)
        if i > 0:
            lo, hi = m, -1
            for r in range(max(0, i - K), i):
                if ahi[r] >= alo[r]:
                    lo = min(lo, alo[r] + 1)
                    hi = max(hi, ahi[r] + (K if r == i - 1 else 1))
                    if r > i - K:
                        p_lo, p_hi = min(p_lo, alo[r]), max(p_hi, ahi[r])
            lo, hi = max(lo, lo_r[i]), min(hi, hi_r[i])
        # this row's cost wherever it or the next K - 1 rows may read it (their columns lie after a kept one
        # of the last K rows, at most K(K - 1) further on, and within their band)
        c_lo = min(lo - K + 1, p_lo + 1) if lo <= hi else p_lo + 1
        c_hi = max(hi, p_hi) + K * (K - 1) if lo <= hi else p_hi + K * (K - 1)
        c_lo, c_hi = max(c_lo, 0, lo_r[i] - K + 1 if i > 0 else 0), min(c_hi, m - 1, hi_r[min(n - 1, i + K - 1)])
        cs = i % K
        cl[cs], ch[cs] = c_lo, c_hi
        mx, my, tx, ty = M[i, 0], M[i, 1], tM[i, 0], tM[i, 1]
        cu = np.uint64(cs)
        if c_hi >= c_lo:
            for j in range(np.uint64(c_lo), np.uint64(c_hi) + one):  # (cost_matrix's arithmetic)
                dx = mx - Xx[j]
                dy = my - Xy[j]
                Cr[cu, j] = (dx * dx + dy * dy) * a + w * (1.0 - tx * tXx[j] - ty * tXy[j])
        s = i % (K + 1)
        for j in range(dl[s], dh[s] + 1):
            D[s, j] = np.inf
        dl[s], dh[s] = lo, hi
        if lo > hi:
            continue
        if i == 0:
            for j in range(s0, s1 + 1):
                D[0, j] = Cr[0, j] if start_ok[j] else np.inf
        else:
            for k in range(0, min(K, i + 1)):  # (a safeguard: each cost read is there; a call only if not)
                q_lo = max(0, lo - K + 1) if k == 0 else lo
                if not (cl[(i - k) % K] <= q_lo and hi <= ch[(i - k) % K]):
                    _cost_need(Cr, cl, ch, i - k, K, M, tM, Xx, Xy, tXx, tXy, a, w, q_lo, hi)
            if K == 3 and i >= 3:
                # _row3 written out (the same comparisons in the same order)
                if lo < 3:
                    _row_cells(D, Cr, K, i, lo, min(hi, 2), K, back)
                r0, r1 = np.uint64(i % 4), np.uint64((i - 1) % 4)
                r2, r3 = np.uint64((i - 2) % 4), np.uint64((i - 3) % 4)
                c0, c1, c2 = np.uint64(i % 3), np.uint64((i - 1) % 3), np.uint64((i - 2) % 3)
                bi = np.uint64(i)
                for j in range(np.uint64(max(lo, 3)), np.uint64(hi) + one):
                    h1 = Cr[c0, j - one]
                    best = D[r1, j - one]
                    arg = np.uint8(0)
                    c = D[r1, j - two] + h1
                    t = c < best
                    arg = np.uint8(1) if t else arg
                    best = c if t else best
                    c = D[r1, j - three] + (h1 + Cr[c0, j - two])
                    t = c < best
                    arg = np.uint8(3) if t else arg
                    best = c if t else best
                    v1 = Cr[c1, j]
                    c = D[r2, j - one] + v1
                    t = c < best
                    arg = np.uint8(2) if t else arg
                    best = c if t else best
                    c = D[r3, j - one] + (v1 + Cr[c2, j])
                    t = c < best
                    arg = np.uint8(4) if t else arg
                    best = c if t else best
                    D[r0, j] = best + Cr[c0, j]
                    back[bi, j] = arg
            else:
                _row_cells(D, Cr, K, i, lo, hi, K, back)
        if beam > 0 and i > 0:
            jb = -1
            best = np.inf
            for j in range(lo, hi + 1):
                if D[s, j] < best:
                    best = D[s, j]
                    jb = j
            if jb >= 0:
                alo[i], ahi[i] = max(lo, jb - beam), min(hi, jb + beam)
        else:
            for j in range(lo, hi + 1):
                if D[s, j] <= thr:
                    if ahi[i] < alo[i]:
                        alo[i] = j
                    ahi[i] = j
    last = D[(n - 1) % (K + 1)]
    for j in range(m):
        out[j] = last[j]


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

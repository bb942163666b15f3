"""numba kernels of :func:`retime.follow.follow_keys`: every key's reading in one call.

Module-level functions so that numba's on-disk cache holds them (see
:mod:`retime.slope_kernels`).  Imported only when numba is available
(:func:`retime.jit.compiled`); :mod:`retime.follow` holds the numpy
fallback, and documents what each step computes.

The kernels give the fallback's results bit for bit (on the machine whose
numpy they were checked against), so they reproduce numpy's arithmetic, not
only its mathematics:

- ``np.interp``: numpy's search (the last sample at or below ``x``) and its
  formula, with its fallbacks where the slope is not finite;
- sums (``sum``, ``mean``, ``std``) in numpy's pairwise order;
  ``np.median`` as the mean of the middle order statistics;
- ``(n, 2) @ (2,)``, ``(n, 3) @ (3,)``, ``A.T @ A`` and ``A.T @ y`` for a
  ``(n, 3)`` matrix, ``(41, n) @ (n,)``, and the 1-D dot product, in the
  order (and with the fused multiply-adds) of OpenBLAS's kernels
  (``dgemv_t``/``dgemv_n``/``dsyrk`` of OpenBLAS 0.3.x for Haswell and later);
- ``np.einsum("kn,kn->k")`` in the order of numpy's baseline (SSE, two lanes)
  sum-of-products loop.

Where that order is not reproduced (``A.T @ A`` over more than 384 rows,
``(41, n) @ (n,)`` over 2,048 or more) the kernel reports the key as not
read, and :func:`retime.follow.follow_keys` reads it with numpy.  Off that
machine's BLAS a result may differ in the last bits; the tests compare the
two paths to 1e-9 s.
"""

from __future__ import annotations

import math

import numpy as np

from retime.jit import fused_multiply_add, njit_cached
from retime.still_kernels import quiet_level, run_above, run_edges, still_middle, top_depth

OK, NUMPY = 0, 1  # a key's reading, as the kernel reports it: read; left to the numpy path (an order not reproduced)

_SYRK_MAX = 384  # rows of A.T @ A that OpenBLAS sums in one block (one chain of multiply-adds)
_GEMV_T_MAX = 2048  # columns of a (41, n) @ (n,) product that OpenBLAS's dgemv_t sums in one block

_fma = fused_multiply_add()  # a * b + c rounded once, as OpenBLAS's kernels compute it


@njit_cached
def _pmax(a, b):  # pragma: no cover - compiled
    # Python's max(a, b): a unless b is greater
    return b if b > a else a


@njit_cached
def _pmin(a, b):  # pragma: no cover - compiled
    # Python's min(a, b): a unless b is smaller
    return b if b < a else a


@njit_cached
def _pblock(a, lo, n):  # pragma: no cover - compiled
    # numpy's pairwise sum (DOUBLE_pairwise_sum) of a[lo:lo + n], n <= 128: eight running sums
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0 = a[lo]
    r1 = a[lo + 1]
    r2 = a[lo + 2]
    r3 = a[lo + 3]
    r4 = a[lo + 4]
    r5 = a[lo + 5]
    r6 = a[lo + 6]
    r7 = a[lo + 7]
    i = 8
    end = n - n % 8
    while i < end:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit_cached
def _psum(a, lo, n):  # pragma: no cover - compiled
    # numpy's pairwise sum of a[lo:lo + n]: halves (a multiple of 8 first) summed apart down to 128, then
    # added; the recursion walked with a stack (a cached numba function may not call itself)
    if n <= 128:
        return _pblock(a, lo, n)
    st_lo = np.empty(64, np.int64)
    st_n = np.empty(64, np.int64)
    st_ph = np.zeros(64, np.int64)
    vals = np.empty(64)
    top = 0
    nv = 0
    st_lo[0] = lo
    st_n[0] = n
    st_ph[0] = 0
    while top >= 0:
        m = st_n[top]
        if m <= 128:
            vals[nv] = _pblock(a, st_lo[top], m)
            nv += 1
            top -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        ph = st_ph[top]
        if ph == 2:  # both halves summed: left + right
            vals[nv - 2] = vals[nv - 2] + vals[nv - 1]
            nv -= 1
            top -= 1
            continue
        st_ph[top] = ph + 1
        l0 = st_lo[top]
        top += 1
        st_ph[top] = 0
        if ph == 0:
            st_lo[top] = l0
            st_n[top] = n2
        else:
            st_lo[top] = l0 + n2
            st_n[top] = m - n2
    return vals[0]


@njit_cached
def _sum(a):  # pragma: no cover - compiled
    # np.sum of a 1-D array (the reduction starts from 0)
    return 0.0 + _psum(a, 0, a.shape[0])


@njit_cached
def _interp(x, xp, fp):  # pragma: no cover - compiled
    # np.interp(x, xp, fp) for one x, xp non-decreasing (numpy's arr_interp)
    n = xp.shape[0]
    if x != x:
        return x
    if n == 1:
        return fp[0]
    if x > xp[n - 1]:
        return fp[n - 1]
    if x < xp[0]:
        return fp[0]
    # the last sample at or below x (numpy's binary_search_with_guess, on sorted samples)
    lo, hi = 0, n
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if x >= xp[mid]:
            lo = mid + 1
        else:
            hi = mid
    j = lo - 1
    if j == n - 1:
        return fp[j]
    if xp[j] == x:
        return fp[j]
    slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j])
    r = slope * (x - xp[j]) + fp[j]
    if r != r:
        r = slope * (x - xp[j + 1]) + fp[j + 1]
        if r != r and fp[j] == fp[j + 1]:
            r = fp[j]
    return r


@njit_cached
def _searchsorted_left(a, v):  # pragma: no cover - compiled
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if a[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit_cached
def _searchsorted_right(a, v):  # pragma: no cover - compiled
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if v < a[mid]:
            hi = mid
        else:
            lo = mid + 1
    return lo


@njit_cached
def _dot2(x0, x1, y0, y1):  # pragma: no cover - compiled
    # the 1-D dot product of two 2-vectors (OpenBLAS ddot)
    return _fma(x1, y1, x0 * y0)


@njit_cached
def _project(X, P, d, out):  # pragma: no cover - compiled
    # (X - P) @ d for X (m, 2): OpenBLAS dgemv_t with two columns (a single row: the dot product)
    m = X.shape[0]
    if m == 1:
        out[0] = _dot2(X[0, 0] - P[0], X[0, 1] - P[1], d[0], d[1])
        return
    for i in range(m):
        out[i] = _fma(X[i, 0] - P[0], d[0], (X[i, 1] - P[1]) * d[1])


@njit_cached
def _dist(X, P, out):  # pragma: no cover - compiled
    # np.linalg.norm(X - P, axis=1)
    for i in range(X.shape[0]):
        u = X[i, 0] - P[0]
        v = X[i, 1] - P[1]
        out[i] = math.sqrt(u * u + v * v)


@njit_cached
def _unit2(v0, v1):  # pragma: no cover - compiled
    # retime.follow_raw.unit of one 2-vector
    n = math.sqrt(v0 * v0 + v1 * v1)
    if not n > 0:
        n = 1.0
    return v0 / n, v1 / n


@njit_cached
def _vertex(t0, t1, t2, g0, g1, g2):  # pragma: no cover - compiled
    x0, x2 = t0 - t1, t2 - t1
    den = x0 * x2 * (x0 - x2)
    if den == 0:
        return t1
    a = (x2 * (g0 - g1) - x0 * (g2 - g1)) / den
    b = (x0 * x0 * (g2 - g1) - x2 * x2 * (g0 - g1)) / den
    if not a < 0:
        return t1
    v = -b / (2 * a)
    return t1 + min(max(v, x0), x2)


@njit_cached
def _tip_fit(x, y, jm):  # pragma: no cover - compiled
    # retime.follow._tip_fit, one candidate tip at a time (its rows of the (41, n) products computed in
    # the order numpy's einsum and OpenBLAS's dgemv_t use, inline: a call per row cost more than the row)
    n = x.shape[0]
    lo = x[max(jm - 1, 0)]
    hi = x[min(jm + 1, n - 1)]
    x0 = np.empty(41)
    delta = hi - lo
    step = delta / 40
    for i in range(41):
        x0[i] = (i / 40) * delta + lo if step == 0 else i * step + lo
    x0[40] = hi
    best_x = x[jm]
    best_r = np.inf
    if n > 128:
        mean = _sum(y) / n
    else:
        mean = (0.0 + _pblock(y, 0, n)) / n
    yc = np.empty(n)
    for i in range(n):
        yc[i] = y[i] - mean
    u = np.empty(n)
    v = np.empty(n)
    rms = np.empty(41)
    NB = n & -4
    m3 = n - NB
    for p in range(1, 3):
        r_min = np.inf
        for k in range(41):
            xk = x0[k]
            for i in range(n):
                a_ = xk - x[i]
                b_ = x[i] - xk
                a_ = a_ if a_ > 0.0 else 0.0
                b_ = b_ if b_ > 0.0 else 0.0
                if p == 2:
                    a_ = a_ * a_
                    b_ = b_ * b_
                u[i] = a_
                v[i] = b_
            if n > 128:
                Sl = 0.0 + _psum(u, 0, n)
                Sr = 0.0 + _psum(v, 0, n)
            else:
                Sl = 0.0 + _pblock(u, 0, n)
                Sr = 0.0 + _pblock(v, 0, n)
            # einsum (two lanes, four pairs a step, no fused adds)
            e0 = 0.0
            e1 = 0.0
            f0 = 0.0
            f1 = 0.0
            i = 0
            while n - i >= 8:
                e0 = u[i] * u[i] + (u[i + 2] * u[i + 2] + (u[i + 4] * u[i + 4] + (u[i + 6] * u[i + 6] + e0)))
                e1 = u[i + 1] * u[i + 1] + (u[i + 3] * u[i + 3] + (u[i + 5] * u[i + 5] + (u[i + 7] * u[i + 7] + e1)))
                f0 = v[i] * v[i] + (v[i + 2] * v[i + 2] + (v[i + 4] * v[i + 4] + (v[i + 6] * v[i + 6] + f0)))
                f1 = v[i + 1] * v[i + 1] + (v[i + 3] * v[i + 3] + (v[i + 5] * v[i + 5] + (v[i + 7] * v[i + 7] + f1)))
                i += 8
            while i < n:
                e0 = u[i] * u[i] + e0
                f0 = v[i] * v[i] + f0
                if i + 1 < n:
                    e1 = u[i + 1] * u[i + 1] + e1
                    f1 = v[i + 1] * v[i + 1] + f1
                else:
                    e1 = 0.0 * 0.0 + e1
                    f1 = 0.0 * 0.0 + f1
                i += 2
            Sll = (e0 + e1) + 0.0
            Srr = (f0 + f1) + 0.0
            # L @ yc (OpenBLAS dgemv_t: rows 0..39 by its 4x4 kernel, row 40 by its 4x1 kernel)
            if k < 40:
                l0 = 0.0
                l1 = 0.0
                l2 = 0.0
                l3 = 0.0
                g0 = 0.0
                g1 = 0.0
                g2 = 0.0
                g3 = 0.0
                for i in range(0, NB, 4):
                    l0 = _fma(u[i], yc[i], l0)
                    l1 = _fma(u[i + 1], yc[i + 1], l1)
                    l2 = _fma(u[i + 2], yc[i + 2], l2)
                    l3 = _fma(u[i + 3], yc[i + 3], l3)
                    g0 = _fma(v[i], yc[i], g0)
                    g1 = _fma(v[i + 1], yc[i + 1], g1)
                    g2 = _fma(v[i + 2], yc[i + 2], g2)
                    g3 = _fma(v[i + 3], yc[i + 3], g3)
                Sly = (l0 + l2) + (l1 + l3) if NB > 0 else 0.0
                Sry = (g0 + g2) + (g1 + g3) if NB > 0 else 0.0
            else:
                p0 = 0.0
                p1 = 0.0
                q0 = 0.0
                q1 = 0.0
                s0 = 0.0
                s1 = 0.0
                t0 = 0.0
                t1 = 0.0
                i = 0
                if NB & 2:
                    q0 = u[0] * yc[0]
                    q1 = u[1] * yc[1]
                    t0 = v[0] * yc[0]
                    t1 = v[1] * yc[1]
                    i = 2
                while i < NB:
                    p0 = p0 + u[i] * yc[i]
                    p1 = p1 + u[i + 1] * yc[i + 1]
                    q0 = q0 + u[i + 2] * yc[i + 2]
                    q1 = q1 + u[i + 3] * yc[i + 3]
                    s0 = s0 + v[i] * yc[i]
                    s1 = s1 + v[i + 1] * yc[i + 1]
                    t0 = t0 + v[i + 2] * yc[i + 2]
                    t1 = t1 + v[i + 3] * yc[i + 3]
                    i += 4
                Sly = (p0 + q0) + (p1 + q1) if NB > 0 else 0.0
                Sry = (s0 + t0) + (s1 + t1) if NB > 0 else 0.0
            if m3 == 3:
                Sly = Sly + _fma(u[NB + 2], yc[NB + 2], _fma(u[NB], yc[NB], u[NB + 1] * yc[NB + 1]))
                Sry = Sry + _fma(v[NB + 2], yc[NB + 2], _fma(v[NB], yc[NB], v[NB + 1] * yc[NB + 1]))
            elif m3 == 2:
                Sly = Sly + _fma(u[NB], yc[NB], u[NB + 1] * yc[NB + 1])
                Sry = Sry + _fma(v[NB], yc[NB], v[NB + 1] * yc[NB + 1])
            elif m3 == 1:
                Sly = _fma(u[NB], yc[NB], Sly)
                Sry = _fma(v[NB], yc[NB], Sry)
            wl = Sl / Sll if Sll > 0 else 0.0
            wr = Sr / Srr if Srr > 0 else 0.0
            c = (-wl * Sly - wr * Sry) / max(n - wl * Sl - wr * Sr, 1e-300)
            a = (c * Sl - Sly) / Sll if Sll > 0 else 0.0
            b = (c * Sr - Sry) / Srr if Srr > 0 else 0.0
            e0 = 0.0
            e1 = 0.0
            i = 0
            while n - i >= 8:
                r0 = c - a * u[i] - b * v[i] - yc[i]
                r1 = c - a * u[i + 1] - b * v[i + 1] - yc[i + 1]
                r2 = c - a * u[i + 2] - b * v[i + 2] - yc[i + 2]
                r3 = c - a * u[i + 3] - b * v[i + 3] - yc[i + 3]
                r4 = c - a * u[i + 4] - b * v[i + 4] - yc[i + 4]
                r5 = c - a * u[i + 5] - b * v[i + 5] - yc[i + 5]
                r6 = c - a * u[i + 6] - b * v[i + 6] - yc[i + 6]
                r7 = c - a * u[i + 7] - b * v[i + 7] - yc[i + 7]
                e0 = r0 * r0 + (r2 * r2 + (r4 * r4 + (r6 * r6 + e0)))
                e1 = r1 * r1 + (r3 * r3 + (r5 * r5 + (r7 * r7 + e1)))
                i += 8
            while i < n:
                r0 = c - a * u[i] - b * v[i] - yc[i]
                e0 = r0 * r0 + e0
                if i + 1 < n:
                    r1 = c - a * u[i + 1] - b * v[i + 1] - yc[i + 1]
                    e1 = r1 * r1 + e1
                else:
                    e1 = 0.0 * 0.0 + e1
                i += 2
            rr = math.sqrt(((e0 + e1) + 0.0) / n)
            if not (a >= 0 and b >= 0):
                rr = np.inf
            rms[k] = rr
            if rr < r_min or rr != rr:  # (numpy's min is nan if any is)
                r_min = rr if r_min == r_min else r_min
        if not math.isfinite(r_min):
            continue
        tie = r_min * (1.0 + 1e-9) + 1e-300
        kb = -1
        db = 0.0
        for k in range(41):
            if rms[k] <= tie:
                dk = abs(x0[k] - x[jm])
                if kb < 0 or dk < db:
                    kb = k
                    db = dk
        if rms[kb] < best_r:
            best_x = x0[kb]
            best_r = rms[kb]
    return best_x, best_r


@njit_cached
def _shake(x, y):  # pragma: no cover - compiled
    # 3 std of the residual of the least-squares parabola through (x, y), as retime.follow._peak_time
    # computes it: V.T @ V (OpenBLAS dsyrk: one chain of fused multiply-adds per entry), V.T @ y (dgemv_n's
    # three-row loop), LAPACK's dgesv (numba's np.linalg.solve), V @ coef (dgemv_t, three columns)
    m = x.shape[0]
    # the six entries of A's upper triangle, each its own chain over the rows (in one pass: they do not wait on
    # one another); V's columns are x², x and 1
    s00 = 0.0
    s01 = 0.0
    s02 = 0.0
    s11 = 0.0
    s12 = 0.0
    s22 = 0.0
    for k in range(m):
        xk = x[k]
        x2 = xk * xk
        s00 = _fma(x2, x2, s00)
        s01 = _fma(x2, xk, s01)
        s02 = _fma(x2, 1.0, s02)
        s11 = _fma(xk, xk, s11)
        s12 = _fma(xk, 1.0, s12)
        s22 = _fma(1.0, 1.0, s22)
    A = np.empty((3, 3))
    A[0, 0] = s00 + 1e-18
    A[1, 1] = s11 + 1e-18
    A[2, 2] = s22 + 1e-18
    A[0, 1] = A[1, 0] = s01 + 0.0
    A[0, 2] = A[2, 0] = s02 + 0.0
    A[1, 2] = A[2, 1] = s12 + 0.0
    # V.T @ y: dgemv_n's loop for three rows, four columns a step in two fused pairs, then one at a time
    t0 = 0.0
    t1 = 0.0
    t2 = 0.0
    k = 0
    while k < (m & -4):
        xa, xb, xc, xd = x[k], x[k + 1], x[k + 2], x[k + 3]
        ya, yb, yc, yd = y[k], y[k + 1], y[k + 2], y[k + 3]
        t0 += _fma(xa * xa, ya, xb * xb * yb)
        t1 += _fma(xa, ya, xb * yb)
        t2 += _fma(1.0, ya, 1.0 * yb)
        t0 += _fma(xc * xc, yc, xd * xd * yd)
        t1 += _fma(xc, yc, xd * yd)
        t2 += _fma(1.0, yc, 1.0 * yd)
        k += 4
    while k < m:
        t0 = _fma(x[k] * x[k], y[k], t0)
        t1 = _fma(x[k], y[k], t1)
        t2 = _fma(1.0, y[k], t2)
        k += 1
    rhs = np.empty(3)
    rhs[0] = t0
    rhs[1] = t1
    rhs[2] = t2
    coef = np.linalg.solve(A, rhs)
    r = np.empty(m)
    for k in range(m):
        fit = _fma(1.0, coef[2], _fma(x[k] * x[k], coef[0], x[k] * coef[1]))
        r[k] = y[k] - fit
    mean = _sum(r) / m
    for k in range(m):
        e = r[k] - mean
        r[k] = e * e
    return 3.0 * math.sqrt(_sum(r) / m)


@njit_cached
def _peak_time(tt, g, level, size, brief, quantum):  # pragma: no cover - compiled
    # retime.follow._peak_time; the second value is OK or NUMPY
    n = g.shape[0]
    jm = 0
    for i in range(1, n):
        if g[i] > g[jm]:
            jm = i
    if quantum > 0.0:
        q0, q1 = run_above(g, jm, g[jm] - _pmin(_pmax(level, quantum), 2.0))
        quiet_q = quiet_level(g[q0:q1 + 1], level, size)
        if quiet_q >= 0.0:
            t_q = still_middle(tt, g, jm, g[q0:q1 + 1], quiet_q, _pmax(level, quantum))
            if t_q == t_q:
                return t_q, OK
    left, right = run_above(g, jm, g[jm] - level)
    w = max(right - left, 2)
    a0, a1 = max(0, left - w), min(n - 1, right + w)
    lev = g[jm] - level
    depth = _pmin(level, 2.0)
    t0_, t1_ = run_above(g, jm, g[jm] - depth)
    quiet = quiet_level(g[t0_:t1_ + 1], level, size)
    if quiet >= 0.0:
        t_s = still_middle(tt, g, jm, g[t0_:t1_ + 1], quiet, level)
        if t_s == t_s:
            return t_s, OK
    elif t1_ - t0_ < 6 and level < 2.0:
        depth = _pmin(top_depth(g, jm, 11), 2.0)
        w0, w1 = run_above(g, jm, g[jm] - depth)
        quiet = quiet_level(g[w0:w1 + 1], level, size)
        if quiet >= 0.0:
            t0_, t1_ = w0, w1
    b0, b1 = max(0, t0_ - 2), min(n - 1, t1_ + 2)
    if b1 - b0 >= 8 and 0 < jm < n - 1:
        if b1 + 1 - b0 >= _GEMV_T_MAX:
            return 0.0, NUMPY
        if tt[t1_] - tt[t0_] <= brief or quiet >= 0.0:  # (else no tip would be taken: none is fitted)
            x_tip, rms_tip = _tip_fit(tt[b0:b1 + 1] - tt[jm], g[b0:b1 + 1], jm - b0)
            if (rms_tip <= 0.05 * level and tt[t1_] - tt[t0_] <= brief) or (quiet >= 0.0 and rms_tip <= 0.01 * _pmax(level, depth)):
                return tt[jm] + x_tip, OK
    if a1 - a0 >= 4:
        if a1 + 1 - a0 > _SYRK_MAX:
            return 0.0, NUMPY
        shake = _shake(tt[a0:a1 + 1] - tt[jm], g[a0:a1 + 1])
        lev_q = _pmin(level, _pmax(shake, 1e-4 * size))
        left, right = run_above(g, jm, g[jm] - lev_q)
        lev = g[jm] - lev_q
    if right - left <= 4 and 0 < jm < n - 1:
        return _vertex(tt[jm - 1], tt[jm], tt[jm + 1], g[jm - 1], g[jm], g[jm + 1]), OK
    e0, e1 = run_edges(tt, g, left, right, lev)
    return 0.5 * (e0 + e1), OK


@njit_cached
def follow_loop(key_idx, j_lo, j_hi, t_in, t_out, screen, marc, aligned, raw, T_all, arc_t, sig, sig_ext,
                s_key, s_ext, s_motion, s_timing, cos_turn, level, size, turn_near_rel, dense_turn,
                dense_side, corner, quantum, corner_reach):  # pragma: no cover
    """Every key's time and distance, as the loop of :func:`retime.follow.follow_keys` reads them.

    Arrays as that function names them (``raw`` is ``aligned`` when the take
    has no raw positions), all float64 and C-contiguous but the int64
    ``key_idx``, ``j_lo``, ``j_hi`` and ``corner`` (the dense corner's turn
    that a pass beside it belongs to, -1 elsewhere: :func:`retime.follow._corner_of`),
    the bool ``dense_turn`` and the int8 ``dense_side``; ``corner_reach`` is the hand's corner scale, pixels
    (``reach_rel`` of the path's size).

    Returns
    -------
    T, dist : ndarray, shape (k,)
        Seconds (before the running maximum) and pixels.
    turn : ndarray of bool, shape (k,)
    status : ndarray of int8, shape (k,)
        ``OK``, or ``NUMPY`` where the key is left to the numpy path (its
        ``T`` and ``dist`` are then not set).
    """
    k = key_idx.shape[0]
    n = T_all.shape[0]
    T = np.zeros(k)
    dist = np.zeros(k)
    turn = np.zeros(k, np.bool_)
    status = np.zeros(k, np.int8)
    P = np.empty(2)
    d = np.empty(2)
    # a dense corner's turn first: the passes beside it are read on its side of the take
    for q in np.argsort(~dense_turn, kind="mergesort"):
        a, b = j_lo[q], j_hi[q]
        if b - a < 2:
            a, b = max(0, a - 1), min(n - 1, b + 1)
        P[0] = screen[key_idx[q], 0]
        P[1] = screen[key_idx[q], 1]
        X = aligned[a:b + 1]
        Xr = raw[a:b + 1]
        tt = T_all[a:b + 1]
        m = b + 1 - a
        ti0, ti1 = t_in[q, 0], t_in[q, 1]
        to0, to1 = t_out[q, 0], t_out[q, 1]
        moving_in = ti0 != 0 or ti1 != 0
        moving_out = to0 != 0 or to1 != 0
        if (moving_in and moving_out and _dot2(ti0, ti1, to0, to1) < cos_turn and dense_side[q] == 0) or dense_turn[q]:
            turn[q] = True
            d[0], d[1] = _unit2(ti0 - to0, ti1 - to1)
            dd = np.empty(m)
            _dist(Xr, P, dd)
            jn = 0
            for i in range(1, m):
                if dd[i] < dd[jn]:
                    jn = i
            s_near = arc_t[a + jn]
            lo_k = s_near - 0.5 * (sig[q] - sig_ext[q]) - 1e-9
            hi_k = s_near + 0.5 * (sig_ext[q + 2] - sig[q]) + 1e-9
            h0 = -1
            h1 = -1
            for i in range(m):
                s = arc_t[a + i]
                if s >= lo_k and s <= hi_k:
                    if h0 < 0:
                        h0 = i
                    h1 = i + 1
            if h0 < 0:
                status[q] = NUMPY
                continue
            if dense_turn[q]:  # (follow_keys: a corner over dense keys, its whole dwell and every sample further
                gw = np.empty(m)  # into the corner than the key's point, within its scale, where the pen reached it)
                _project(Xr, P, d, gw)
                if dd[jn] <= 3.0 * level or gw[jn] >= 0.0:
                    d0, d1 = jn, jn + 1
                    while d0 > 0 and (dd[d0 - 1] <= 3.0 * level or not (gw[d0 - 1] < 0.0 or dd[d0 - 1] > corner_reach)):
                        d0 -= 1
                    while d1 < m and (dd[d1] <= 3.0 * level or not (gw[d1] < 0.0 or dd[d1] > corner_reach)):
                        d1 += 1
                    h0, h1 = min(h0, d0), max(h1, d1)
            if h1 - h0 < 5:
                h0, h1 = max(0, h0 - 2), min(m, h1 + 2)
            th = tt[h0:h1]
            g = np.empty(h1 - h0)
            _project(Xr[h0:h1], P, d, g)
            i_lo = _searchsorted_left(marc, s_key[q] - 0.5 * (s_key[q] - s_ext[q]))
            i_hi = _searchsorted_right(marc, s_key[q] + 0.5 * (s_ext[q + 2] - s_key[q]))
            i_end = max(i_hi, i_lo + 1)
            if i_lo >= marc.shape[0]:
                status[q] = NUMPY
                continue
            gm = np.empty(min(i_end, marc.shape[0]) - i_lo)
            _project(screen[i_lo:i_end], P, d, gm)
            jt = 0
            for i in range(1, gm.shape[0]):
                if gm[i] > gm[jt]:
                    jt = i
            past = gm[jt]
            jg = np.argmax(g)  # (follow_keys: the edges of the samples looked at, and the pen just outside them)
            gl = np.full(1, -np.inf)
            gr = np.full(1, -np.inf)
            if a + h0 > 0:
                _project(raw[a + h0 - 1:a + h0], P, d, gl)
            if a + h1 < n:
                _project(raw[a + h1:a + h1 + 1], P, d, gr)
            edge = (jg == 0 and gl[0] >= g[0] - 1e-9 * size) or (jg == h1 - h0 - 1 and gr[0] >= g[jg] - 1e-9 * size)
            r0, r1 = run_above(g, jg, g[jg] - level)
            # (follow_keys: the pen runs through the key's point on one side of its turn only)
            jc = h0 + np.argmin(dd[h0:h1])
            through = dd[jc] <= level and level < 0.25 * dd[h0 + jg]
            for i in range(max(jc - 1, 0), min(jc + 2, m)):
                if dd[i] > 0.5 * dd[h0 + jg]:
                    through = False
            if through:
                o0, o1 = (h0, h0 + jg) if jc > h0 + jg else (h0 + jg + 1, h1)
                for i in range(o0, o1):
                    if dd[i] <= 0.5 * dd[h0 + jg]:
                        through = False
            if r0 == 0 and r1 == h1 - h0 - 1 and min(gl[0], gr[0]) >= g[jg] - level:
                t_q, st = _interp(sig[q], arc_t, T_all), OK
            elif past > _pmax(turn_near_rel * size, 0.5) or edge or through:
                gn = np.empty(h1 - h0)
                for i in range(h1 - h0):
                    gn[i] = -dd[h0 + i]
                t_q, st = _peak_time(th, gn, level, size, 0.025, quantum)
            else:
                t_q, st = _peak_time(th, g, level, size, 0.025, quantum)
                if st == OK:
                    i_tip = i_lo + jt
                    ds = marc[key_idx[q]] - marc[i_tip]
                    if ds != 0.0 and h1 - h0 >= 2:
                        sh = arc_t[a + h0:a + h1]
                        ads = abs(ds)
                        rate = (_interp(s_key[q] + 0.5 * ads, s_motion, s_timing)
                                - _interp(s_key[q] - 0.5 * ads, s_motion, s_timing)) / ads
                        s_tip = _interp(t_q, th, sh)
                        t_q = _interp(s_tip + rate * ds, sh, th)
            if st != OK:
                status[q] = st
                continue
            T[q] = t_q
        else:
            if moving_in or moving_out:
                d[0], d[1] = _unit2(ti0 + to0, ti1 + to1)
            else:
                d[0] = 0.0
                d[1] = 0.0
            nc = 0
            cr = np.empty(m)
            if d[0] != 0 or d[1] != 0:
                gp = np.empty(m)
                _project(X, P, d, gp)
                for i in range(m - 1):
                    ga = gp[i] - 0.0
                    gb = gp[i + 1] - 0.0
                    if ga < 0 and gb >= 0:
                        f = ga / (ga - gb)
                        cr[nc] = tt[i] + f * (tt[i + 1] - tt[i])
                        nc += 1
            if nc > 1 and corner[q] >= 0 and status[corner[q]] == OK:
                # beside a dense corner: only the crossings on this key's side of its turn (if there are any)
                kept = 0
                for i in range(nc):
                    kept += dense_side[q] * (cr[i] - T[corner[q]]) >= 0
                if kept > 0:
                    kept = 0
                    for i in range(nc):
                        if dense_side[q] * (cr[i] - T[corner[q]]) >= 0:
                            cr[kept] = cr[i]
                            kept += 1
                    nc = kept
            if nc > 0:
                c0, c1 = 0, nc - 1  # the crossings kept: cr[c0], cr[c1] (or one, at c0 == c1)
                if nc > 1:
                    dc = np.empty(nc)
                    dmin = np.inf
                    for i in range(nc):
                        u = _interp(cr[i], tt, X[:, 0]) - P[0]
                        v = _interp(cr[i], tt, X[:, 1]) - P[1]
                        dc[i] = math.sqrt(u * u + v * v)
                    dmin = dc[0]
                    for i in range(1, nc):
                        if dc[i] < dmin:
                            dmin = dc[i]
                    lim = dmin + 2.0 * level
                    kept = 0
                    for i in range(nc):
                        if dc[i] <= lim:
                            cr[kept] = cr[i]
                            kept += 1
                    c1 = kept - 1
                    if kept > 1:
                        dd = np.empty(m)
                        _dist(X, P, dd)
                        k_a = _searchsorted_left(tt, cr[0])
                        k_b = _searchsorted_left(tt, cr[kept - 1])
                        top = dd[k_a]
                        for i in range(k_a + 1, min(k_b + 1, m)):
                            if dd[i] > top:
                                top = dd[i]
                        if top > _pmax(4.0 * level, 0.005 * size):
                            t_exp = _interp(sig[q], arc_t, T_all)
                            best = 0
                            for i in range(1, kept):
                                if abs(cr[i] - t_exp) < abs(cr[best] - t_exp):
                                    best = i
                            c0 = best
                            c1 = best
                T[q] = cr[c0] if dense_side[q] < 0 else cr[c1] if dense_side[q] > 0 else 0.5 * (cr[c0] + cr[c1])
            else:
                dd = np.empty(m)
                _dist(X, P, dd)
                jn = 0
                for i in range(1, m):
                    if dd[i] < dd[jn]:
                        jn = i
                T[q] = tt[jn]
        u = _interp(T[q], tt, X[:, 0]) - P[0]
        v = _interp(T[q], tt, X[:, 1]) - P[1]
        dist[q] = math.sqrt(_dot2(u, v, u, v))
    return T, dist, turn, status


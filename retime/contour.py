"""Contour matching (Terra & Metoyer 2007, §3.3.3) and the geometry it shares with the robust matcher.

The paper matches the two paths sample to sample with a dynamic program.
With both paths resampled at equal arc-length steps (otherwise the dense,
slow stretches of a sketch are nearly free to skip) and the sketch's
endpoints put onto the motion path's by a rotation, a uniform scale and a
translation, the cost of stepping from the matched pair ``(i, j)`` to
``(i', j')`` is

    ``‖(m_{i'} − t_{j'}) − (m_i − t_j)‖²``

with steps (1, 1), (1, 0) and (0, 1): the offset between the paths should
change as little as possible.  The program fills an ``n × m`` table in
O(nm) time keeping two rows of costs and one byte per cell (the step
taken) for the traceback.

The kernel is compiled with numba when it is installed (a hard dependency
of the package; see ``benchmarks/bench_contour_speed.py`` for why) and
falls back to a numpy row scan otherwise: within a row, the (0, 1) steps
make a running minimum, ``D[i, j] = C_j + min_{k<=j}(A_k − C_k)`` with
``C`` the cumulative left-step cost, which ``np.minimum.accumulate``
computes exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retime.errors import CorrespondenceError
from retime.interp import interp_columns
from retime.jit import compiled, njit_cached

# traceback codes of the paper's program
_DIAG, _UP, _LEFT = 0, 1, 2


# --------------------------------------------------------------------------- geometry
def resample_by_arc(points: np.ndarray, arc: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Resample a polyline at ``n`` equal arc-length steps.

    Parameters
    ----------
    points : ndarray, shape (k, d)
        Positions (any units).
    arc : ndarray, shape (k,)
        Cumulative arc length of ``points``, non-decreasing, same units.
    n : int
        Number of output samples (>= 2).

    Returns
    -------
    pts : ndarray, shape (n, d)
        Resampled positions; the first and last are the path's ends.
    s : ndarray, shape (n,)
        Arc length of each output sample, ``linspace(0, arc[-1], n)``.

    Notes
    -----
    :class:`ArcTable` does the same for one polyline resampled several times.
    """
    return ArcTable(points, arc).resample(n)


class ArcTable:
    """A polyline's distinct arc positions and its coordinates there, to resample it several times.

    Parameters
    ----------
    points : ndarray, shape (k, d)
    arc : ndarray, shape (k,)
        As for :func:`resample_by_arc`.
    """

    def __init__(self, points: np.ndarray, arc: np.ndarray):
        p = np.asarray(points, dtype=np.float64)
        a = np.asarray(arc, dtype=np.float64)
        if p.ndim != 2 or a.shape != (p.shape[0],) or p.shape[0] < 1:
            raise CorrespondenceError(f"resample_by_arc: points must be (k, d) and arc (k,), got {p.shape}, {a.shape}")
        self.points = p
        self.length = float(a[-1])
        self.au, first = unique_sorted(a)
        # contiguous columns (np.interp would copy a strided one on every call); all of them when all distinct
        every = first.shape[0] == p.shape[0]
        self.columns = [np.ascontiguousarray(p[:, k] if every else p[first, k]) for k in range(p.shape[1])]

    def resample(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """:func:`resample_by_arc` ``(points, arc, n)``."""
        if n < 2:
            raise CorrespondenceError(f"resample_by_arc: n must be at least 2, got {n}")
        s = np.linspace(0.0, self.length, n)
        if self.au.shape[0] == 1:
            return np.repeat(np.array([[c[0] for c in self.columns]]), n, axis=0), s
        out = interp_columns(s, self.au, self.columns)
        out[-1] = self.points[-1]
        return out, s


def unique_sorted(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(a, return_index=True)`` of a non-decreasing array in one pass (the same two arrays).

    Parameters
    ----------
    a : ndarray, shape (k,)
        Non-decreasing values (an arc length); anything else goes to ``np.unique``.

    Returns
    -------
    values : ndarray, shape (u,)
        The distinct values, increasing.
    first : ndarray of int, shape (u,)
        Index of each one's first occurrence.
    """
    a = np.asarray(a)
    if a.ndim != 1 or a.shape[0] < 2 or not bool((a[1:] >= a[:-1]).all()):
        return np.unique(a, return_index=True)
    keep = np.empty(a.shape[0], dtype=bool)
    keep[0] = True
    np.not_equal(a[1:], a[:-1], out=keep[1:])
    first = np.flatnonzero(keep)
    return a[first], first


def extent(points: np.ndarray) -> np.ndarray:
    """Size of the bounding box of ``points`` (shape (n, k)) along each axis, shape (k,), same units.

    ``points.max(axis=0) - points.min(axis=0)``, a column at a time (much
    faster for a few columns; max and min are exact, so the same values).
    """
    p = np.asarray(points, dtype=np.float64)
    return np.array([float(p[:, i].max() - p[:, i].min()) for i in range(p.shape[1])])


def row_norms(v: np.ndarray) -> np.ndarray:
    """Euclidean length of each row: ``np.linalg.norm(v, axis=1)``, the same values, summed column by column.

    numpy sums a short row (up to 8 components) left to right, as this
    does; a column at a time avoids its slow per-row loop over a handful of
    components (about 5x faster for 40,000 rows of 2 or 3).

    Parameters
    ----------
    v : ndarray, shape (n, k)

    Returns
    -------
    ndarray, shape (n,)
        Same units as ``v``.
    """
    v = np.asarray(v, dtype=np.float64)
    if v.ndim != 2 or v.shape[1] == 0 or v.shape[1] > 8:
        return np.sqrt(np.sum(v * v, axis=-1))
    s = v[:, 0] * v[:, 0]
    for i in range(1, v.shape[1]):
        s += v[:, i] * v[:, i]
    return np.sqrt(s)


@dataclass(frozen=True)
class Similarity:
    """A 2-D similarity without reflection: ``x -> scale * R @ x + shift``.

    Attributes
    ----------
    scale : float
        Uniform scale (> 0).
    angle : float
        Rotation, radians (counter-clockwise in x-right, y-up terms; on a
        y-down screen it turns clockwise).
    shift : ndarray, shape (2,)
        Translation, same units as the output.
    """

    scale: float
    angle: float
    shift: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        """``scale * R``, shape (2, 2)."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        return self.scale * np.array([[c, -s], [s, c]])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Apply to points ``x`` (k, 2); returns (k, 2)."""
        x = np.asarray(x, dtype=np.float64)
        shift = np.asarray(self.shift, dtype=np.float64)
        if (self.scale == 1.0 and self.angle == 0.0 and shift.shape == (2,) and x.ndim == 2 and x.shape[1] == 2
                and not (shift != 0.0).any() and not np.signbit(shift).any() and np.isfinite(x).all()):
            # the identity (a take drawn over the path, kept as drawn): each product sum is a coordinate plus a
            # signed zero, and adding the zero shift makes a -0.0 +0.0, as x + 0.0 does
            return x + 0.0
        out = x @ self.matrix.T
        if out.ndim == 2 and out.shape[1] == 2 and shift.shape == (2,):
            # the shift a column at a time: the same sums, without numpy's slow broadcast over rows of two
            out[:, 0] += shift[0]
            out[:, 1] += shift[1]
            return out
        return out + shift

    def rotate(self, v: np.ndarray) -> np.ndarray:
        """Rotate (not scale, not shift) vectors ``v`` (k, 2)."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        return np.asarray(v, dtype=np.float64) @ np.array([[c, -s], [s, c]]).T

    @classmethod
    def identity(cls) -> "Similarity":
        return cls(1.0, 0.0, np.zeros(2))


def align_endpoints(src: np.ndarray, dst: np.ndarray) -> Similarity:
    """The similarity taking the ends of ``src`` onto the ends of ``dst``.

    Parameters
    ----------
    src, dst : ndarray, shapes (k, 2), (l, 2)
        Paths; only their first and last points are used.

    Returns
    -------
    Similarity
        When ``src``'s ends (nearly) coincide — a closed stroke — its
        centroid and spread are matched to ``dst``'s instead, without
        rotation.
    """
    a0, a1 = src[0], src[-1]
    b0, b1 = dst[0], dst[-1]
    va, vb = a1 - a0, b1 - b0
    la, lb = float(np.hypot(*va)), float(np.hypot(*vb))
    size_a = float(np.linalg.norm(extent(src))) or 1.0
    size_b = float(np.linalg.norm(extent(dst))) or 1.0
    if la < 0.02 * size_a or lb < 0.02 * size_b:
        scale = size_b / size_a
        shift = dst.mean(axis=0) - scale * src.mean(axis=0)
        return Similarity(scale, 0.0, shift)
    scale = lb / la
    angle = float(np.arctan2(vb[1], vb[0]) - np.arctan2(va[1], va[0]))
    tr = Similarity(scale, angle, np.zeros(2))
    return Similarity(scale, angle, b0 - tr(a0[None])[0])


def procrustes(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None) -> Similarity:
    """Least-squares similarity (rotation, uniform scale, shift; no reflection) taking ``src`` onto ``dst``.

    Parameters
    ----------
    src, dst : ndarray, shape (k, 2)
        Corresponding points.
    weights : ndarray, shape (k,), optional
        Non-negative weights.

    Returns
    -------
    Similarity
        Minimises ``sum w ‖T(src) − dst‖²`` over similarities with a proper
        rotation (the reflection a plain SVD may pick is excluded).
    """
    a = np.asarray(src, dtype=np.float64)
    b = np.asarray(dst, dtype=np.float64)
    w = np.ones(a.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 2 or w.shape != (a.shape[0],):
        raise CorrespondenceError(f"procrustes: expected two (k, 2) arrays and (k,) weights, got {a.shape}, {b.shape}")
    sw = float(w.sum())
    if not sw > 0:
        return Similarity.identity()
    ma = (w[:, None] * a).sum(axis=0) / sw
    mb = (w[:, None] * b).sum(axis=0) / sw
    a0, b0 = a - ma, b - mb
    var = float((w * (a0**2).sum(axis=1)).sum())
    if not var > 1e-300:
        return Similarity(1.0, 0.0, mb - ma)
    # in complex form the optimal similarity is a single complex factor: z_b = k z_a
    za = a0[:, 0] + 1j * a0[:, 1]
    zb = b0[:, 0] + 1j * b0[:, 1]
    k = complex((w * np.conj(za) * zb).sum()) / var
    scale = abs(k)
    if not scale > 0:
        return Similarity(1.0, 0.0, mb - ma)
    angle = float(np.angle(k))
    tr = Similarity(scale, angle, np.zeros(2))
    return Similarity(scale, angle, mb - tr(ma[None])[0])


@dataclass(frozen=True)
class SimilarityND:
    """A similarity without reflection in any dimension: ``x -> scale * R @ x + shift``.

    The d-dimensional counterpart of :class:`Similarity` (used by the 3-D
    matcher, :mod:`retime.take3d`); ``R`` is a proper rotation
    (``R.T @ R = I``, ``det R = +1``).

    Attributes
    ----------
    scale : float
        Uniform scale (> 0), output units per input unit.
    R : ndarray, shape (d, d)
        Rotation.
    shift : ndarray, shape (d,)
        Translation, output units.
    """

    scale: float
    R: np.ndarray
    shift: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        """``scale * R``, shape (d, d)."""
        return self.scale * self.R

    @property
    def angle(self) -> float:
        """Rotation angle, radians, in [0, pi] (the angle about the axis in 3-D; signed in 2-D)."""
        d = self.R.shape[0]
        if d == 2:
            return float(np.arctan2(self.R[1, 0], self.R[0, 0]))
        c = (float(np.trace(self.R)) - (d - 2)) / 2.0
        return float(np.arccos(np.clip(c, -1.0, 1.0)))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Apply to points ``x`` (k, d); returns (k, d)."""
        return np.asarray(x, dtype=np.float64) @ self.matrix.T + self.shift

    def rotate(self, v: np.ndarray) -> np.ndarray:
        """Rotate (not scale, not shift) vectors ``v`` (k, d)."""
        return np.asarray(v, dtype=np.float64) @ self.R.T

    @classmethod
    def identity(cls, d: int = 3) -> "SimilarityND":
        return cls(1.0, np.eye(d), np.zeros(d))


def procrustes_nd(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None) -> SimilarityND:
    """Least-squares similarity without reflection in any dimension (Umeyama's method).

    Parameters
    ----------
    src, dst : ndarray, shape (k, d)
        Corresponding points (any units; the scale converts between them).
    weights : ndarray, shape (k,), optional
        Non-negative weights.

    Returns
    -------
    SimilarityND
        Minimises ``sum w ‖T(src) − dst‖²`` over ``T = scale * R + shift``
        with ``det R = +1``: when the best orthogonal map is a reflection,
        the singular direction of least weight is flipped instead, which
        gives the best *proper* rotation.
    """
    a = np.asarray(src, dtype=np.float64)
    b = np.asarray(dst, dtype=np.float64)
    w = np.ones(a.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 2 or w.shape != (a.shape[0],):
        raise CorrespondenceError(f"procrustes_nd: expected two (k, d) arrays and (k,) weights, got {a.shape}, {b.shape}")
    d = a.shape[1]
    sw = float(w.sum())
    if not sw > 0:
        return SimilarityND.identity(d)
    ma = (w[:, None] * a).sum(axis=0) / sw
    mb = (w[:, None] * b).sum(axis=0) / sw
    a0, b0 = a - ma, b - mb
    var = float((w * (a0**2).sum(axis=1)).sum())
    if not var > 1e-300:
        return SimilarityND(1.0, np.eye(d), mb - ma)
    H = (w[:, None] * b0).T @ a0  # (d, d): sum w b a^T
    U, S, Vt = np.linalg.svd(H)
    D = np.ones(d)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[-1] = -1.0
    R = (U * D) @ Vt
    scale = float((S * D).sum()) / var
    if not scale > 0:
        return SimilarityND(1.0, np.eye(d), mb - ma)
    return SimilarityND(scale, R, mb - scale * (R @ ma))


def index_at_arc(arc: np.ndarray, s: np.ndarray, side: str = "nearest") -> np.ndarray:
    """Sample indices at arc positions.

    Parameters
    ----------
    arc : ndarray, shape (n,)
        Cumulative arc length, non-decreasing.
    s : ndarray, shape (k,)
        Arc positions, same units.
    side : {"nearest", "first", "last"}
        ``nearest``: the sample nearest in arc (the first of a still run);
        ``first``/``last``: the first sample at or after / the last sample at
        or before ``s`` (within a tolerance), so a still run at an end
        counts as part of the end.

    Returns
    -------
    ndarray of int, shape (k,)
    """
    a = np.asarray(arc, dtype=np.float64)
    q = np.atleast_1d(np.asarray(s, dtype=np.float64))
    n = a.shape[0]
    tol = 1e-9 * max(float(a[-1]), 1e-300)
    # (integer indices kept within 0..n-1: np.minimum / np.maximum, without np.clip's overhead)
    if side == "first":
        return np.minimum(np.searchsorted(a, q - tol, side="left"), n - 1)
    if side == "last":
        return np.maximum(np.minimum(np.searchsorted(a, q + tol, side="right") - 1, n - 1), 0)
    hi = np.minimum(np.searchsorted(a, q, side="left"), n - 1)
    lo = np.maximum(hi - 1, 0)
    lo = np.minimum(np.searchsorted(a, a[lo] - tol, side="left"), n - 1)
    return np.where(np.abs(a[lo] - q) <= np.abs(a[hi] - q), lo, hi)


# --------------------------------------------------------------------------- the paper's dynamic program
def _numba_kernels():
    """The numba kernels ``(fill, trace)`` of the paper's program (:func:`retime.jit.compiled`); None without numba."""
    return compiled(_build_kernels)


def _build_kernels():
    """Compile (or load from cache) the kernels; called once, by :func:`retime.jit.compiled`."""

    @njit_cached
    def fill(M, T, back):  # pragma: no cover - compiled
        n = M.shape[0]
        m = T.shape[0]
        prev = np.empty(m)
        cur = np.empty(m)
        tx = np.empty(m)
        ty = np.empty(m)
        cl = np.empty(m)
        tx[0] = 0.0
        ty[0] = 0.0
        cl[0] = 0.0
        for j in range(1, m):
            tx[j] = T[j, 0] - T[j - 1, 0]
            ty[j] = T[j, 1] - T[j - 1, 1]
            cl[j] = tx[j] * tx[j] + ty[j] * ty[j]
        prev[0] = 0.0
        back[0, 0] = 0
        for j in range(1, m):
            prev[j] = prev[j - 1] + cl[j]
            back[0, j] = 2
        for i in range(1, n):
            ax = M[i, 0] - M[i - 1, 0]
            ay = M[i, 1] - M[i - 1, 1]
            cu = ax * ax + ay * ay
            left = prev[0] + cu
            cur[0] = left
            back[i, 0] = 1
            for j in range(1, m):
                dx = ax - tx[j]
                dy = ay - ty[j]
                d = prev[j - 1] + dx * dx + dy * dy
                b = 0
                u = prev[j] + cu
                if u < d:
                    d = u
                    b = 1
                lft = left + cl[j]
                if lft < d:
                    d = lft
                    b = 2
                cur[j] = d
                back[i, j] = b
                left = d
            for j in range(m):
                prev[j] = cur[j]
        return prev[m - 1]

    @njit_cached
    def trace(back, i, j):  # pragma: no cover - compiled
        out = np.empty((i + j + 1, 2), np.int64)
        k = 0
        while True:
            out[k, 0] = i
            out[k, 1] = j
            k += 1
            if i == 0 and j == 0:
                break
            b = back[i, j]
            if b == 0:
                i -= 1
                j -= 1
            elif b == 1:
                i -= 1
            else:
                j -= 1
        return out[:k][::-1].copy()

    return fill, trace


def _fill_numpy(M: np.ndarray, T: np.ndarray, back: np.ndarray) -> float:
    """The paper's program by rows with numpy (exact; the (0, 1) steps as a running minimum)."""
    n, m = M.shape[0], T.shape[0]
    dT = np.diff(T, axis=0)
    cl = np.concatenate([[0.0], (dT**2).sum(axis=1)])
    C = np.cumsum(cl)
    bx, by = dT[:, 0], dT[:, 1]
    D = C.copy()
    back[0, 0] = _DIAG
    back[0, 1:] = _LEFT
    A = np.empty(m)
    for i in range(1, n):
        ax, ay = M[i, 0] - M[i - 1, 0], M[i, 1] - M[i - 1, 1]
        cu = ax * ax + ay * ay
        dg = (bx - ax) ** 2 + (by - ay) ** 2
        dg += D[:-1]
        up = D + cu
        A[0] = up[0]
        np.minimum(dg, up[1:], out=A[1:])
        B = A - C
        cm = np.minimum.accumulate(B)
        row = back[i]
        row[0] = _UP
        row[1:] = dg > up[1:]
        row[cm < B] = _LEFT
        D = cm + C
    return float(D[-1])


def _trace_numpy(back: np.ndarray, i: int, j: int) -> np.ndarray:
    out = []
    while True:
        out.append((i, j))
        if i == 0 and j == 0:
            break
        b = back[i, j]
        if b == _DIAG:
            i, j = i - 1, j - 1
        elif b == _UP:
            i -= 1
        else:
            j -= 1
    return np.array(out[::-1], dtype=np.int64)


def contour_dp(M: np.ndarray, T: np.ndarray, *, engine: str = "auto") -> tuple[np.ndarray, float]:
    """The paper's contour dynamic program with its traceback.

    Parameters
    ----------
    M : ndarray, shape (n, 2)
        Motion-path samples (resampled by arc length), pixels.
    T : ndarray, shape (m, 2)
        Timing-path samples, already aligned to ``M`` (same units).
    engine : {"auto", "numba", "numpy"}
        ``auto`` uses numba when it is installed.

    Returns
    -------
    path : ndarray of int, shape (k, 2)
        Matched index pairs ``(i, j)`` from (0, 0) to (n − 1, m − 1), each
        step one of (1, 1), (1, 0), (0, 1).
    cost : float
        Total cost, squared units.

    Notes
    -----
    Memory: two rows of float64 and one byte per cell (``n * m`` bytes).
    """
    M = np.ascontiguousarray(M, dtype=np.float64)
    T = np.ascontiguousarray(T, dtype=np.float64)
    if M.ndim != 2 or M.shape[1] != 2 or T.ndim != 2 or T.shape[1] != 2:
        raise CorrespondenceError(f"contour_dp: M and T must be (n, 2) and (m, 2), got {M.shape}, {T.shape}")
    n, m = M.shape[0], T.shape[0]
    if n < 2 or m < 2:
        raise CorrespondenceError(f"contour_dp: both paths need at least 2 samples, got {n} and {m}")
    if engine not in ("auto", "numba", "numpy"):
        raise CorrespondenceError(f"contour_dp: engine must be auto, numba or numpy, got {engine!r}")
    back = np.empty((n, m), dtype=np.uint8)
    kern = _numba_kernels() if engine != "numpy" else None
    if engine == "numba" and kern is None:
        raise CorrespondenceError("contour_dp: engine='numba' but numba is not installed (pip install numba)")
    if kern is not None:
        fill, trace = kern
        cost = float(fill(M, T, back))
        path = trace(back, n - 1, m - 1)
    else:
        cost = _fill_numpy(M, T, back)
        path = _trace_numpy(back, n - 1, m - 1)
    return path, cost


def mean_match(path: np.ndarray, n: int) -> np.ndarray:
    """For each row ``i`` of a monotone path, the mean column it is matched to.

    Parameters
    ----------
    path : ndarray of int, shape (k, 2)
        Monotone ``(i, j)`` pairs covering every row ``0..n-1``.
    n : int

    Returns
    -------
    ndarray, shape (n,)
        Fractional column index per row, non-decreasing.
    """
    i = path[:, 0]
    sums = np.bincount(i, weights=path[:, 1].astype(np.float64), minlength=n)
    cnt = np.bincount(i, minlength=n)
    if np.any(cnt == 0):
        raise CorrespondenceError("mean_match: the path skips a row")
    return sums / cnt

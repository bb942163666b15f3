"""Features on motion and timing paths.

Min–max peaks (Terra & Metoyer 2007, §3.3.1): the turning points of x and y,
where dx/dt or dy/dt changes sign.  Turning points closer than ``u`` pixels
to the previous one (a wobble, jitter) are dropped: a turning point is kept
only once the coordinate has come back by at least ``u`` (hysteresis), which
also makes the result independent of the sample rate.

Curvature features (§3.3.2): the bend angle at each sample, measured with
the neighbours an arc distance ``theta_d`` before and after it; samples
bent sharper than ``theta_h`` form clusters, and each cluster gives one
feature at its sharpest sample.  Both thresholds are relative: ``theta_d``
is a fraction of the path's own size, so zoom and sketch scale do not
change the result.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from retime.contour import extent, row_norms, unique_sorted
from retime.interp import interp_columns
from retime.jit import compiled


class FeatureKind(IntEnum):
    """What kind of point a feature is."""

    START = 0
    END = 1
    X_MIN = 2
    X_MAX = 3
    Y_MIN = 4
    Y_MAX = 5
    HOLD = 6
    USER = 7
    CURVE = 8
    MATCH = 9


@dataclass
class Features:
    """Features found on one path.

    Attributes
    ----------
    index : ndarray of int, shape (k,)
        Sample indices, increasing.
    kind : ndarray of int, shape (k,)
        :class:`FeatureKind` codes.
    """

    index: np.ndarray
    kind: np.ndarray

    def __len__(self) -> int:
        return int(self.index.shape[0])


def turning_points(v: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Turning points of a 1-D signal with hysteresis ``u``.

    Parameters
    ----------
    v : ndarray, shape (n,)
        Samples of one coordinate, pixels.
    u : float
        Least swing, pixels, for a turning point to count; the first one
        must also lie ``u`` from the start.

    Returns
    -------
    index : ndarray of int, shape (k,)
        Sample indices of the kept turning points (a plateau gives its middle).
    is_max : ndarray of bool, shape (k,)
    """
    v = np.asarray(v, dtype=np.float64)
    n = v.shape[0]
    if n < 3:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=bool)
    kern = _turning_kernel()
    if kern is not None:  # the same candidates and hysteresis in one compiled pass
        return kern(np.ascontiguousarray(v), float(u))
    return _turning_points_numpy(v, u)


def _turning_points_numpy(v: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`turning_points` with numpy (``v`` float64, at least 3 samples)."""
    n = v.shape[0]
    d = v[1:] - v[:-1]
    nz = np.nonzero(d != 0)[0]
    if nz.size < 2:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=bool)
    sg = np.sign(d[nz])
    ch = np.nonzero(sg[1:] != sg[:-1])[0]
    # candidate extremum in the middle of the plateau between the two moving steps
    cand = (nz[ch] + 1 + nz[ch + 1]) // 2
    # the sequence start, candidates, end
    seq = np.concatenate([[0], cand, [n - 1]])
    vals = v[seq]
    kern = _hysteresis_kernel()
    if kern is not None:
        keep_i, keep_max = kern(np.ascontiguousarray(vals), float(u))
    else:
        keep_i, keep_max = _hysteresis(vals, u)
    idx = seq[keep_i]
    ok = (idx > 0) & (idx < n - 1)
    return idx[ok], keep_max[ok]


def _turning_kernel():
    """:func:`turning_points` compiled (None without numba): candidates and :func:`_hysteresis` in one pass."""
    return compiled(_build_turning_kernel)


def _build_turning_kernel():
    from retime.features_kernels import turning

    return turning


def _hysteresis(vals: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
    """The turning points kept among candidate values ``vals`` (k,) with hysteresis ``u``.

    Returns their positions in ``vals`` (int) and whether each is a maximum
    (bool); :func:`_hysteresis_kernel` is the same loop compiled.
    """
    keep_i: list[int] = []
    keep_max: list[bool] = []
    trend = 0
    ref = vals[0]
    ext_j = 0
    for j in range(1, vals.shape[0]):
        x = vals[j]
        if trend == 0:
            if x - ref >= u:
                trend, ext_j = 1, j
            elif ref - x >= u:
                trend, ext_j = -1, j
        elif trend > 0:
            if x >= vals[ext_j]:
                ext_j = j
            elif vals[ext_j] - x >= u:
                keep_i.append(ext_j)
                keep_max.append(True)
                trend, ext_j = -1, j
        else:
            if x <= vals[ext_j]:
                ext_j = j
            elif x - vals[ext_j] >= u:
                keep_i.append(ext_j)
                keep_max.append(False)
                trend, ext_j = 1, j
    return np.asarray(keep_i, dtype=np.int64), np.asarray(keep_max, dtype=bool)


def _hysteresis_kernel():
    """:func:`_hysteresis` compiled with numba (None without numba): a noisy take has thousands of candidates."""
    return compiled(_build_hysteresis_kernel)


def _build_hysteresis_kernel():
    from retime.features_kernels import hysteresis

    return hysteresis


def minmax_features(points: np.ndarray, arc: np.ndarray, u: float) -> Features:
    """Min–max features of a 2-D path.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Screen positions, pixels.
    arc : ndarray, shape (n,)
        Arc length, pixels.
    u : float
        Minimum feature separation, pixels.  Features nearer than ``u`` (in
        arc length) to an end of the path are dropped: the ends are always
        matched anyway.

    Returns
    -------
    Features
        Interior features sorted by sample index (start and end excluded).
    """
    ix, mx = turning_points(points[:, 0], u)
    iy, my = turning_points(points[:, 1], u)
    idx = np.concatenate([ix, iy]).astype(int)
    kind = np.concatenate(
        [np.where(mx, FeatureKind.X_MAX, FeatureKind.X_MIN), np.where(my, FeatureKind.Y_MAX, FeatureKind.Y_MIN)]
    ).astype(int)
    order = np.lexsort((kind, idx))
    idx, kind = idx[order], kind[order]
    total = arc[-1]
    ok = (arc[idx] >= u) & (arc[idx] <= total - u)
    return Features(idx[ok], kind[ok])


def path_size(points: np.ndarray) -> float:
    """Diagonal of the bounding box of ``points`` (n, 2), same units."""
    p = np.asarray(points, dtype=np.float64)
    if p.shape[0] == 0:
        return 0.0
    return float(np.linalg.norm(extent(p)))


def bend_angles(points: np.ndarray, arc: np.ndarray, theta_d: float) -> np.ndarray:
    """Bend angle at every sample of a path.

    The angle at sample ``i`` is the angle between the chords to the path's
    points an arc distance ``theta_d`` before and after it (interpolated
    along the polyline): pi on a straight stretch, small at a sharp corner.

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Positions, pixels.
    arc : ndarray, shape (n,)
        Cumulative arc length, pixels, non-decreasing.
    theta_d : float
        Arc distance to the neighbours, pixels (> 0).

    Returns
    -------
    ndarray, shape (n,)
        Radians in [0, pi]; pi where a neighbour falls off the path or the
        chords have no length.
    """
    p = np.asarray(points, dtype=np.float64)
    s = np.asarray(arc, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or s.shape != (p.shape[0],):
        raise ValueError(f"bend_angles: points must be (n, 2) and arc (n,), got {p.shape} and {s.shape}")
    if not theta_d > 0:
        raise ValueError(f"bend_angles: theta_d must be positive, got {theta_d}")
    n = p.shape[0]
    out = np.full(n, np.pi)
    if n < 3 or not s[-1] > 0:
        return out
    # strictly increasing arc for interpolation (a still span collapses onto one point anyway)
    su, first = unique_sorted(s)
    # contiguous columns of the distinct samples (np.interp copies a strided column on every call)
    px, py = (np.ascontiguousarray(p[:, c] if first.shape[0] == n else p[first, c]) for c in range(2))
    kern = compiled(_build_bend_kernel)
    if kern is not None:  # the same chords, lengths and cosines in one compiled pass (np.arccos as below)
        cosang, ok = kern(s, np.ascontiguousarray(p), su, px, py, float(theta_d), float(1e-12 * theta_d))
        out[ok] = np.arccos(np.clip(cosang[ok], -1.0, 1.0))
        return out
    sb, sf = s - theta_d, s + theta_d
    a = interp_columns(sb, su, (px, py))
    a -= p
    b = interp_columns(sf, su, (px, py))
    b -= p
    na = row_norms(a)
    nb = row_norms(b)
    ok = (sb >= 0) & (sf <= s[-1]) & (na > 1e-12 * theta_d) & (nb > 1e-12 * theta_d)
    sel: slice | np.ndarray = ok
    k = np.flatnonzero(ok)
    if k.size and k[-1] - k[0] + 1 == k.size:  # one run (the usual case): views, not copies
        sel = slice(int(k[0]), int(k[-1]) + 1)
    cosang = np.einsum("ij,ij->i", a[sel], b[sel]) / (na[sel] * nb[sel])
    out[sel] = np.arccos(np.clip(cosang, -1.0, 1.0))
    return out


def _build_bend_kernel():
    from retime.features_kernels import bend_cos

    return bend_cos


def curvature_features(
    points: np.ndarray,
    arc: np.ndarray,
    theta_d: float | None = None,
    theta_h: float = np.deg2rad(135.0),
    d_rel: float = 0.04,
) -> Features:
    """Curvature features of a path (Terra & Metoyer 2007, §3.3.2).

    Parameters
    ----------
    points : ndarray, shape (n, 2)
        Positions, pixels.
    arc : ndarray, shape (n,)
        Cumulative arc length, pixels.
    theta_d : float, optional
        Arc distance to the neighbours, pixels (default ``d_rel`` times the
        path's bounding-box diagonal, so the result does not depend on zoom).
    theta_h : float
        Bend angle, radians, below which a sample is a feature candidate.
    d_rel : float
        ``theta_d`` as a fraction of the path's size when not given.

    Returns
    -------
    Features
        One :data:`FeatureKind.CURVE` feature per cluster of candidates (a
        run of consecutive samples), at the sample bent the most; features
        within ``theta_d`` of an end are dropped (the ends are matched anyway).
    """
    p = np.asarray(points, dtype=np.float64)
    s = np.asarray(arc, dtype=np.float64)
    if theta_d is None:
        theta_d = d_rel * max(path_size(p), 1e-12)
    ang = bend_angles(p, s, theta_d)
    cand = ang < theta_h
    if not np.any(cand):
        return Features(np.zeros(0, dtype=int), np.zeros(0, dtype=int))
    edges = np.diff(np.concatenate([[0], cand.astype(np.int8), [0]]))
    starts = np.nonzero(edges == 1)[0]
    idx = _first_argmin_per_run(ang, cand, starts)
    ok = (s[idx] >= theta_d) & (s[idx] <= s[-1] - theta_d) & (idx > 0) & (idx < p.shape[0] - 1)
    idx = idx[ok]
    return Features(idx, np.full(idx.shape, int(FeatureKind.CURVE), dtype=int))


def _first_argmin_per_run(values: np.ndarray, mask: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Per run of True in ``mask`` (beginning at ``starts``), the index of its smallest value (the first of equals).

    ``a + argmin(values[a:b])`` for every run ``[a, b)``, in one pass over
    the runs' samples (no NaN among them: they are where a comparison held).
    """
    pos = np.flatnonzero(mask)
    vals = values[pos]
    head = np.searchsorted(pos, starts)  # where each run begins among the masked samples
    rid = np.repeat(np.arange(starts.shape[0]), np.diff(np.append(head, pos.shape[0])))
    hit = np.flatnonzero(vals == np.minimum.reduceat(vals, head)[rid])
    first = np.ones(hit.shape[0], dtype=bool)
    first[1:] = rid[hit[1:]] != rid[hit[:-1]]
    return pos[hit[first]].astype(int)


def merge_features(*fs: Features) -> Features:
    """Features of several kinds on one path, sorted by sample (ties by kind)."""
    idx = np.concatenate([f.index for f in fs]).astype(int) if fs else np.zeros(0, dtype=int)
    kind = np.concatenate([f.kind for f in fs]).astype(int) if fs else np.zeros(0, dtype=int)
    order = np.lexsort((kind, idx))
    return Features(idx[order], kind[order])

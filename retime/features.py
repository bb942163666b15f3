"""Features on motion and timing paths.

Min–max peaks (Terra & Metoyer 2007, §3.3.1): the turning points of x and y,
where dx/dt or dy/dt changes sign.  Turning points closer than ``u`` pixels
to the previous one (a wobble, jitter) are dropped: a turning point is kept
only once the coordinate has come back by at least ``u`` (hysteresis), which
also makes the result independent of the sample rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np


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
    d = np.diff(v)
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
    keep_i: list[int] = []
    keep_max: list[bool] = []
    trend = 0
    ref = vals[0]
    ext_j = 0
    for j in range(1, seq.shape[0]):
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
    idx = seq[np.asarray(keep_i, dtype=int)] if keep_i else np.zeros(0, dtype=int)
    ok = (idx > 0) & (idx < n - 1)
    is_max = np.asarray(keep_max, dtype=bool) if keep_i else np.zeros(0, dtype=bool)
    return idx[ok], is_max[ok]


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

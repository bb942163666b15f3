"""Pairs of a correspondence and the pieces every method builds them from.

A :class:`Correspondence` is an ordered list of :class:`Pair` (a
motion-path sample matched to a timing-path sample).  The helpers here
(:func:`pair_features`, :func:`assemble_pairs`, :func:`dense_pairs`,
:func:`residual_confidence`) are shared by the 2-D methods
(:mod:`retime.correspondence`) and the 3-D match (:mod:`retime.take3d`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from retime.contour import Similarity, index_at_arc
from retime.errors import CorrespondenceError
from retime.features import FeatureKind, Features
from retime.paths import MotionPath, TimingPath

@dataclass
class Pair:
    """One matched point.

    Attributes
    ----------
    motion : int
        Sample index on the motion path.
    timing : int
        Sample index on the timing path.
    kind : int
        :class:`FeatureKind` of the feature.
    confidence : float
        0..1, how sure the method is.
    pinned : bool
        Set by the user; kept by any recomputation.
    """

    motion: int
    timing: int
    kind: int
    confidence: float = 1.0
    pinned: bool = False


@dataclass
class Correspondence:
    """Matched points, ends included, sorted along both paths.

    Attributes
    ----------
    pairs : list of Pair
        Numbered from 0 in order; the same number names the point on both paths.
    method : str
    motion_features, timing_features : Features or None
        Features the method found (for pictures and reports).
    notes : list of str
        Things the user should know (unpaired features, fallbacks).
    transform : Similarity or None
        The sketch-to-screen normalisation the method used, if any.
    confidence : float
        0..1 for the whole correspondence.
    dense : tuple of two ndarrays, shape (m,) each, or None
        A dense map behind the pairs, where the method computed one:
        motion arc positions (pixels, increasing) and the matched timing
        arc positions (pixels, non-decreasing).  Key times are read off
        the take near it (:mod:`retime.follow`).
    """

    pairs: list[Pair]
    method: str
    motion_features: Features | None = None
    timing_features: Features | None = None
    notes: list[str] = field(default_factory=list)
    transform: Similarity | None = None
    confidence: float = 1.0
    dense: tuple[np.ndarray, np.ndarray] | None = None

    def validate(self, n_motion: int, n_timing: int) -> None:
        """Check order and range; raise :class:`CorrespondenceError` if broken."""
        if len(self.pairs) < 2:
            raise CorrespondenceError("a correspondence needs at least the two end points")
        m = [p.motion for p in self.pairs]  # (a few dozen integers: plain Python is quicker than numpy here)
        t = [p.timing for p in self.pairs]
        if min(m) < 0 or max(m) >= n_motion or min(t) < 0 or max(t) >= n_timing:
            raise CorrespondenceError("a correspondence refers to a sample outside its path")
        if any(b <= a for a, b in zip(m, m[1:])) or any(b <= a for a, b in zip(t, t[1:])):
            raise CorrespondenceError("correspondences must follow both paths in the same order without repeats")


def pair_features(
    fm: Features,
    fp: Features,
    rel_m: np.ndarray,
    rel_p: np.ndarray,
    max_shift: float = 0.25,
) -> list[tuple[int, int, float]]:
    """Pair features in sequence, one to one.

    When both paths have the same feature kinds in the same order, they are
    paired in order.  Otherwise an order-preserving alignment pairs features
    of equal kind whose relative arc positions are closest (a feature may
    stay unpaired).

    Parameters
    ----------
    fm, fp : Features
        Features on the motion and timing path.
    rel_m, rel_p : ndarray, shapes (len(fm),), (len(fp),)
        Relative arc positions (0..1) of the features.
    max_shift : float
        Largest relative arc distance for an out-of-order-count pairing.

    Returns
    -------
    list of (i, j, confidence)
        Indices into ``fm`` and ``fp``.
    """
    m, n = len(fm), len(fp)
    if m == 0 or n == 0:
        return []
    if m == n and np.array_equal(fm.kind, fp.kind):
        conf = np.clip(1.0 - np.abs(rel_m - rel_p) / max_shift, 0.0, 1.0)
        return [(i, i, float(conf[i])) for i in range(m)]
    # order-preserving alignment maximising the summed match score
    score = np.where(
        fm.kind[:, None] == fp.kind[None, :],
        1.0 - np.abs(rel_m[:, None] - rel_p[None, :]) / max_shift,
        -np.inf,
    )
    S = np.zeros((m + 1, n + 1))
    back = np.zeros((m + 1, n + 1), dtype=np.int8)  # 0 diag, 1 up (skip motion), 2 left (skip timing)
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            best, arg = S[i - 1, j], 1
            if S[i, j - 1] > best:
                best, arg = S[i, j - 1], 2
            sc = score[i - 1, j - 1]
            if sc > 0 and S[i - 1, j - 1] + sc > best:
                best, arg = S[i - 1, j - 1] + sc, 0
            S[i, j], back[i, j] = best, arg
    out = []
    i, j = m, n
    while i > 0 and j > 0:
        a = back[i, j]
        if a == 0:
            out.append((i - 1, j - 1, float(score[i - 1, j - 1])))
            i, j = i - 1, j - 1
        elif a == 1:
            i -= 1
        else:
            j -= 1
    return out[::-1]


def assemble_pairs(
    motion: MotionPath,
    timing: TimingPath,
    inner: list[Pair],
    start: Pair,
    end: Pair,
) -> list[Pair]:
    """Ends plus interior pairs, dropping those out of order or on an end."""
    n_m, n_t = len(motion.t), len(timing.t)
    out = [start]
    for p in sorted(inner, key=lambda q: (q.motion, q.timing)):
        if p.motion <= out[-1].motion or p.timing <= out[-1].timing:
            continue
        if p.motion >= n_m - 1 or p.timing >= end.timing:
            continue
        out.append(p)
    while len(out) > 1 and (out[-1].timing >= end.timing or out[-1].motion >= n_m - 1):
        out.pop()
    out.append(end)
    if out[-1].timing >= n_t or out[0].timing < 0:
        raise CorrespondenceError("a correspondence refers to a sample outside the performance")
    return out


def dense_pairs(
    motion: MotionPath,
    timing: TimingPath,
    s_motion: np.ndarray,
    s_timing: np.ndarray,
    confidence: np.ndarray,
    n_pairs: int | None = 48,
    extra_motion: np.ndarray | None = None,
    max_gap: float | None = None,
) -> tuple[list[Pair], Pair, Pair]:
    """Pairs from a dense arc-to-arc match.

    Parameters
    ----------
    motion, timing : MotionPath, TimingPath
    s_motion : ndarray, shape (k,)
        Motion arc positions, pixels, increasing from 0 to the path's length.
    s_timing : ndarray, shape (k,)
        Matched timing arc positions, pixels, non-decreasing.
    confidence : ndarray, shape (k,)
        0..1 at each matched position.
    n_pairs : int or None
        Interior pairs spread evenly along the motion path's arc (None: none).
    extra_motion : ndarray of int, optional
        Further motion samples to pair (e.g. features).
    max_gap : float, optional
        Fill in evenly spaced pairs wherever two successive pairs lie
        further apart than this fraction of the motion path's arc length.

    Returns
    -------
    inner : list of Pair
        Interior pairs (kind ``MATCH``), not on a motion hold.
    start, end : Pair
        The ends of the match (the take's start/end sample where the match begins/ends).
    """
    L = float(motion.arc[-1])
    q = np.linspace(0.0, L, n_pairs + 2)[1:-1] if n_pairs else np.zeros(0)
    if extra_motion is not None and len(extra_motion):
        q = np.concatenate([q, motion.arc[np.asarray(extra_motion, dtype=int)]])
    if q.size:  # positions closer than 1 % of the arc are one point (a min-max and a curvature feature at a corner)
        q = np.sort(q)
        q = q[np.concatenate([[True], np.diff(q) > 0.01 * L])]
    if max_gap:
        pos = np.unique(np.concatenate([[0.0], q, [L]]))
        fill = []
        pl = pos.tolist()  # (Python floats: the same arithmetic without numpy's per-scalar cost)
        for a, b in zip(pl[:-1], pl[1:]):
            k = math.ceil((b - a) / (max_gap * L) - 1e-9)
            if k > 1:
                fill.append(a + (b - a) * np.arange(1, k) / k)
        q = np.concatenate([q] + fill)
    mi = np.unique(index_at_arc(motion.arc, q)) if q.size else np.zeros(0, dtype=int)
    mi = mi[(mi > 0) & (mi < len(motion.t) - 1)]
    if motion.holds():  # (no holds: nothing to leave out)
        mi = mi[~motion.hold_mask()[mi]]
    qa = motion.arc[mi]
    st = np.interp(qa, s_motion, s_timing)
    cf = np.interp(qa, s_motion, confidence)
    ti = index_at_arc(timing.arc, st)
    match = int(FeatureKind.MATCH)
    inner = [Pair(a, b, match, c) for a, b, c in zip(mi.tolist(), ti.tolist(), cf.tolist())]
    t0 = int(index_at_arc(timing.arc, s_timing[:1], "first")[0])
    t1 = int(index_at_arc(timing.arc, s_timing[-1:], "last")[0])
    start = Pair(0, t0, int(FeatureKind.START), float(confidence[0]))
    end = Pair(len(motion.t) - 1, t1, int(FeatureKind.END), float(confidence[-1]))
    return inner, start, end


def residual_confidence(res: np.ndarray, scale: float = 0.05) -> np.ndarray:
    """Confidence 0..1 of residuals ``res`` (fractions of the path's size, any shape): 1 / (1 + (res / scale)²)."""
    return 1.0 / (1.0 + (np.asarray(res) / scale) ** 2)


__all__ = ["Pair", "Correspondence", "pair_features", "assemble_pairs", "dense_pairs", "residual_confidence"]

"""Correspondence between a motion path and a timing path.

A correspondence is an ordered list of :class:`Pair` (a motion-path sample
matched to a timing-path sample), the two ends always included, strictly
increasing on both paths.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from retime.errors import CorrespondenceError
from retime.features import FeatureKind, Features, minmax_features
from retime.paths import MotionPath, TimingPath

METHODS = ("minmax",)
DEFAULT_METHOD = "minmax"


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
    """Matched points, ends included, sorted along both paths."""

    pairs: list[Pair]
    method: str
    motion_features: Features | None = None
    timing_features: Features | None = None
    notes: list[str] = field(default_factory=list)

    def validate(self, n_motion: int, n_timing: int) -> None:
        """Check order and range; raise :class:`CorrespondenceError` if broken."""
        if len(self.pairs) < 2:
            raise CorrespondenceError("a correspondence needs at least the two end points")
        m = np.array([p.motion for p in self.pairs])
        t = np.array([p.timing for p in self.pairs])
        if m.min() < 0 or m.max() >= n_motion or t.min() < 0 or t.max() >= n_timing:
            raise CorrespondenceError("a correspondence refers to a sample outside its path")
        if np.any(np.diff(m) <= 0) or np.any(np.diff(t) <= 0):
            raise CorrespondenceError("correspondences must follow both paths in the same order without repeats")


def feature_gap(motion: MotionPath, fraction: float = 0.03, minimum_px: float = 4.0) -> float:
    """Default minimum feature separation ``u`` in pixels: a fraction of the path's size on screen.

    Scaling with the projected path keeps results the same under zoom.
    """
    return max(minimum_px, fraction * motion.size)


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


def minmax_correspondence(motion: MotionPath, timing: TimingPath, u: float | None = None) -> Correspondence:
    """The paper's default: min–max peaks on both paths, ends matched, paired in sequence.

    Parameters
    ----------
    motion : MotionPath
    timing : TimingPath
    u : float, optional
        Minimum feature separation, pixels (default :func:`feature_gap`).
    """
    if u is None:
        u = feature_gap(motion)
    fm = minmax_features(motion.screen, motion.arc, u)
    fp = minmax_features(timing.smooth, timing.arc, u)
    rel_m = motion.arc[fm.index] / motion.arc[-1]
    rel_p = timing.arc[fp.index] / timing.arc[-1]
    matches = pair_features(fm, fp, rel_m, rel_p)
    pairs = [Pair(0, 0, FeatureKind.START)]
    for i, j, conf in matches:
        pm, pt = int(fm.index[i]), int(fp.index[j])
        if pm <= pairs[-1].motion or pt <= pairs[-1].timing:
            continue
        if pm >= len(motion.t) - 1 or pt >= len(timing.t) - 1:
            continue
        pairs.append(Pair(pm, pt, int(fm.kind[i]), conf))
    pairs.append(Pair(len(motion.t) - 1, len(timing.t) - 1, FeatureKind.END))
    notes = []
    if len(fm) != len(fp):
        notes.append(
            f"min-max found {len(fm)} features on the motion path and {len(fp)} on the performance; "
            f"{len(matches)} paired by kind and position — check the picture"
        )
    corr = Correspondence(pairs, "minmax", fm, fp, notes)
    corr.validate(len(motion.t), len(timing.t))
    return corr


def correspond(method: str, motion: MotionPath, timing: TimingPath, u: float | None = None) -> Correspondence:
    """Dispatch on ``method`` (see :data:`METHODS`)."""
    if method == "minmax":
        return minmax_correspondence(motion, timing, u)
    raise CorrespondenceError(f"unknown correspondence method {method!r}; expected one of {', '.join(METHODS)}")

"""The error measure and the statistics of Terra & Metoyer's study (2007, section 6).

The paper scores a retimed animation against the timing it was meant to
have: both timings are offset so that their first keys coincide, and the
error is the mean absolute difference of the key times over the remaining
keys (2..N), in frames at 24 fps.  Two conditions are compared over the
same subjects with the Wilcoxon signed-rank test; its Table 3 reports the
signed-rank sum ``W`` (the sum of the ranks of ``|d|`` with the signs of
``d``), its normal approximation ``z = W / sqrt(n (n + 1) (2n + 1) / 6)``
and the two-tailed ``p``.

Pure numpy/scipy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from retime.errors import RetimeError

__all__ = ["PAPER_FPS", "paper_error", "key_errors", "signed_rank_sum", "signed_rank_z", "Comparison", "compare"]

#: frame rate the paper counts its errors in
PAPER_FPS = 24.0


def _times(name: str, v: np.ndarray) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    if a.ndim != 1 or a.shape[0] < 2:
        raise RetimeError(f"{name}: expected a 1-D array of at least two key times (s), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise RetimeError(f"{name}: key times must be finite seconds")
    return a


def key_errors(times: np.ndarray, desired: np.ndarray, fps: float = PAPER_FPS) -> np.ndarray:
    """Signed error of every key after the first, frames, once the first keys are aligned.

    Parameters
    ----------
    times : array_like, shape (k,)
        Key times of the result, s (any origin).
    desired : array_like, shape (k,)
        Key times it should have, s (any origin).
    fps : float
        Frames per second the error is counted in.

    Returns
    -------
    ndarray, shape (k - 1,)
        ``((times[i] - times[0]) - (desired[i] - desired[0])) * fps`` for
        ``i = 1 .. k - 1``: positive where the result is late.

    Raises
    ------
    RetimeError
        Shapes that differ, fewer than two keys, non-finite times, or ``fps <= 0``.
    """
    t = _times("times", times)
    d = _times("desired", desired)
    if t.shape != d.shape:
        raise RetimeError(f"times and desired: expected the same number of keys, got {t.shape[0]} and {d.shape[0]}")
    if not (np.isfinite(fps) and fps > 0):
        raise RetimeError(f"fps={fps!r}: expected a positive frame rate")
    return ((t[1:] - t[0]) - (d[1:] - d[0])) * float(fps)


def paper_error(times: np.ndarray, desired: np.ndarray, fps: float = PAPER_FPS) -> float:
    """The paper's error: mean absolute key-time error over keys 2..N, frames, first keys aligned.

    Parameters
    ----------
    times : array_like, shape (k,)
        Key times of the result, s.
    desired : array_like, shape (k,)
        Key times it should have, s.
    fps : float
        Frames per second (the paper: 24).

    Returns
    -------
    float
        Frames, >= 0.

    Examples
    --------
    >>> paper_error([10.0, 10.5, 11.0], [0.0, 0.5, 1.25])   # key 3 is 0.25 s = 6 frames early
    3.0
    """
    return float(np.mean(np.abs(key_errors(times, desired, fps))))


def signed_rank_sum(x: np.ndarray, y: np.ndarray) -> tuple[float, int]:
    """Wilcoxon's signed-rank sum ``W`` of the paired differences ``x - y`` and the pairs used.

    Zero differences are dropped (Wilcoxon's convention); tied ``|d|``
    share their mean rank.

    Parameters
    ----------
    x, y : array_like, shape (n,)
        Paired observations (e.g. the errors of two methods, per subject).

    Returns
    -------
    W : float
        Sum over the non-zero differences of ``sign(d) * rank(|d|)``;
        ``W = W+ - W-``, so ``W+ = (n (n + 1) / 2 + W) / 2``.
    n : int
        Number of non-zero differences.
    """
    d = np.asarray(x, dtype=np.float64) - np.asarray(y, dtype=np.float64)
    if d.ndim != 1:
        raise RetimeError(f"x, y: expected 1-D paired arrays, got shape {d.shape}")
    d = d[d != 0]
    if d.size == 0:
        return 0.0, 0
    r = stats.rankdata(np.abs(d))
    return float(np.sum(np.sign(d) * r)), int(d.size)


def signed_rank_z(w: float, n: int) -> tuple[float, float]:
    """Normal approximation of the signed-rank sum: ``z`` and the two-tailed ``p``.

    Parameters
    ----------
    w : float
        Signed-rank sum ``W = W+ - W-`` (as the paper's Table 3 reports it).
    n : int
        Number of non-zero paired differences, >= 1.

    Returns
    -------
    z : float
        ``W / sqrt(n (n + 1) (2 n + 1) / 6)`` (no continuity correction).
    p : float
        ``2 * (1 - Phi(|z|))``.
    """
    if n < 1:
        raise RetimeError(f"n={n!r}: expected at least one non-zero paired difference")
    sd = np.sqrt(n * (n + 1) * (2 * n + 1) / 6.0)
    z = float(w) / sd
    return float(z), float(2.0 * stats.norm.sf(abs(z)))


@dataclass(frozen=True)
class Comparison:
    """Two methods compared over the same subjects (one scene).

    Attributes
    ----------
    n : int
        Subjects whose two errors differ (the test's sample size).
    n_total : int
        Subjects compared.
    w : float
        Signed-rank sum of ``a - b`` (positive: ``a`` has the larger errors).
    z : float
        Its normal approximation.
    p : float
        Two-tailed p of the normal approximation (the paper's), from
        :func:`scipy.stats.wilcoxon` (``method="approx"``, no continuity
        correction, its variance corrected for ties); 1 when no pair differs.
    p_exact : float
        Two-tailed p of :func:`scipy.stats.wilcoxon`'s default method
        (exact for small samples without ties); 1 when no pair differs.
    a_better : float
        Share of the subjects with a smaller error under ``a``, 0..1.
    b_better : float
        Share with a smaller error under ``b``.
    """

    n: int
    n_total: int
    w: float
    z: float
    p: float
    p_exact: float
    a_better: float
    b_better: float


def compare(a: np.ndarray, b: np.ndarray) -> Comparison:
    """Wilcoxon signed-rank comparison of paired errors ``a`` and ``b`` (e.g. frames, per subject).

    Parameters
    ----------
    a, b : array_like, shape (n,)
        Errors of two methods on the same subjects, in the same order.

    Returns
    -------
    Comparison
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 1:
        raise RetimeError(f"a, b: expected paired 1-D arrays of one length, got {x.shape} and {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise RetimeError("a, b: errors must be finite")
    w, n = signed_rank_sum(x, y)
    nt = int(x.shape[0])
    a_better = float(np.mean(x < y)) if nt else 0.0
    b_better = float(np.mean(y < x)) if nt else 0.0
    if n == 0:
        return Comparison(0, nt, 0.0, 0.0, 1.0, 1.0, a_better, b_better)
    z, _ = signed_rank_z(w, n)
    approx = stats.wilcoxon(x, y, zero_method="wilcox", alternative="two-sided", method="approx", correction=False)
    exact = stats.wilcoxon(x, y, zero_method="wilcox", alternative="two-sided")
    return Comparison(n, nt, w, z, float(approx.pvalue), float(exact.pvalue), a_better, b_better)

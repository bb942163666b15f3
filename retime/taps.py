"""Tap timing: one tap per key (or per feature of the path) instead of a traced stroke.

A performer who knows *when* things should happen but not how to trace the
path at that speed taps a key, a button or the pen once per key of the
target, in order, while the path plays or is shown.  The taps become a
:class:`~retime.warp.TimeWarp` whose knots are the target's key times, so
:func:`retime.retime.apply_warp` moves every key onto its tap, keeping the
spatial path exactly as retiming a stroke does.

Two modes (:data:`TAP_MODES`):

``keys``
    One tap per key time of the target's channels (its own and its
    parents', :func:`retime.retime.warp_knots`), first to last.  Key times
    that lie strictly inside another driving channel's moving segment are
    not tapped: they follow their neighbours so the channels stay in step
    (as in every retiming).  Each tapped key lands on its tap exactly
    (to rounding; put on frames with ``snap``).
``features``
    One tap per feature of the motion path in the view: its start, the
    turning points of x and y on screen (Terra & Metoyer 2007, §3.3.1, with
    the default feature gap) and its end.  Between two features the warp is
    linear in animation time, so keys between them keep their relative
    spacing; a feature that is itself at a key lands on its tap exactly.

Tap times may have any origin: the first tap is put at the first key's time
(or at ``start``), like the first sample of a take.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retime.errors import PerformanceError, RetimeError
from retime.features import minmax_features
from retime.paths import MotionPath
from retime.scene import Animation, Scene, Target
from retime.warp import TimeWarp

TAP_MODES = ("keys", "features")


@dataclass(frozen=True)
class TapTiming:
    """A warp built from taps.

    Attributes
    ----------
    warp : TimeWarp
        Old animation time to new time, seconds; its knots are the free key
        times of the target (:func:`retime.retime.warp_knots`).
    mode : str
        One of :data:`TAP_MODES`.
    tapped : ndarray, shape (k,)
        The old animation times the taps stand for (key times, or feature
        times of the motion path), seconds.
    taps : ndarray, shape (k,)
        The taps, seconds, shifted by ``offset`` (new times of ``tapped``).
    offset : float
        Added to the taps as given, seconds (puts the first tap at ``start``).
    """

    warp: TimeWarp
    mode: str
    tapped: np.ndarray
    taps: np.ndarray
    offset: float


def feature_times(motion: MotionPath, gap: float | None = None) -> np.ndarray:
    """The animation times of the motion path's features, ends included.

    Parameters
    ----------
    motion : MotionPath
        The target's path in the view.
    gap : float, optional
        Minimum feature separation, pixels (default
        :func:`retime.correspondence.feature_gap`).

    Returns
    -------
    ndarray, shape (k,)
        Seconds of animation time, strictly increasing, ``k >= 2``: the
        start, every x or y turning point on screen (one time where an x
        and a y turning point coincide), the end.
    """
    from retime.correspondence import feature_gap

    u = feature_gap(motion) if gap is None else float(gap)
    f = minmax_features(motion.screen, motion.arc, u)
    idx = np.unique(np.concatenate([[0], f.index, [motion.t.shape[0] - 1]]))
    return motion.t[idx]


def expected_taps(
    scene: Scene,
    animation: Animation,
    target: Target,
    mode: str = "keys",
    *,
    motion: MotionPath | None = None,
    gap: float | None = None,
) -> np.ndarray:
    """The old animation times one tap each is expected for.

    Parameters
    ----------
    scene, animation, target
        What the taps time.
    mode : {"keys", "features"}
    motion : MotionPath
        The target's motion path in the view; required for ``features``.
    gap : float, optional
        Feature separation, pixels, for ``features``.

    Returns
    -------
    ndarray, shape (k,)
        Seconds, strictly increasing.
    """
    from retime.retime import warp_knots

    if mode not in TAP_MODES:
        raise RetimeError(f"taps mode {mode!r}: expected one of {', '.join(TAP_MODES)}")
    if mode == "keys":
        key_times, ok = warp_knots(scene, animation, target)
        return key_times[ok]
    if motion is None:
        raise RetimeError("taps mode 'features' needs the target's motion path (motion=...)")
    return feature_times(motion, gap)


def check_taps(taps: np.ndarray, expected: int, what: str = "key", name: str = "taps") -> np.ndarray:
    """Validate taps: finite, as many as expected, strictly increasing.

    Parameters
    ----------
    taps : array_like, shape (k,)
        Tap times, seconds, any origin.
    expected : int
        How many taps there must be.
    what : str
        What one tap stands for, for messages (``"key time"``, ``"feature"``).
    name : str
        The taps' source (a file name), for messages.

    Returns
    -------
    ndarray, shape (k,)
        The taps as float64.

    Raises
    ------
    PerformanceError
        NaN or infinite taps; a count other than ``expected`` (the message
        says how many were expected); a tap not later than the one before.
    """
    t = np.asarray(taps, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(t)):
        raise PerformanceError(f"{name}: tap times must be finite numbers of seconds")
    if t.shape[0] != expected:
        fewer = "too few" if t.shape[0] < expected else "too many"
        raise PerformanceError(
            f"{name}: {t.shape[0]} tap(s), {fewer}: expected {expected}, one per {what} of the target, in order"
        )
    d = np.diff(t)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0))
        if d[k] < 0:
            raise PerformanceError(
                f"{name}: tap {k + 2} ({t[k + 1]:.6g} s) goes backwards (tap {k + 1} was at {t[k]:.6g} s); "
                "taps must come in the order of the keys"
            )
        raise PerformanceError(
            f"{name}: taps {k + 1} and {k + 2} are both at {t[k]:.6g} s; two keys cannot land at one time"
        )
    return t


def tap_timing(
    scene: Scene,
    animation: Animation,
    target: Target,
    taps: np.ndarray,
    mode: str = "keys",
    *,
    motion: MotionPath | None = None,
    start: float | None = None,
    gap: float | None = None,
    name: str = "taps",
) -> TapTiming:
    """Turn taps into a time warp that puts the tapped keys (or features) on them.

    Parameters
    ----------
    scene, animation, target
        What the taps time.
    taps : array_like, shape (k,)
        Tap times, seconds, any origin, strictly increasing; one per
        :func:`expected_taps`.
    mode : {"keys", "features"}
    motion : MotionPath, optional
        The target's motion path in the view (required for ``features``).
    start : float, optional
        New time of the first key, seconds (default: it keeps its time).
    gap : float, optional
        Feature separation, pixels (``features``).
    name : str
        The taps' source, for messages.

    Returns
    -------
    TapTiming
        Apply ``.warp`` with :func:`retime.retime.apply_warp`.

    Raises
    ------
    PerformanceError
        Wrong number of taps, taps not strictly increasing.
    RetimeError
        Fewer than two free key times.
    """
    from retime.retime import warp_knots

    tapped = expected_taps(scene, animation, target, mode, motion=motion, gap=gap)
    what = "key time" if mode == "keys" else "feature of the path (start and end included)"
    try:
        t = check_taps(taps, tapped.shape[0], what, name)
    except PerformanceError as exc:
        if np.asarray(taps).reshape(-1).shape[0] == tapped.shape[0]:
            raise
        shown = ", ".join(f"{x:.4g}" for x in tapped[:8]) + (", ..." if tapped.shape[0] > 8 else "")
        raise PerformanceError(f"{exc} (at {shown} s of the animation)") from None
    key_times, ok = warp_knots(scene, animation, target)
    knots = key_times[ok]
    if knots.shape[0] < 2:
        raise RetimeError("only one key time can move freely; nothing to retime")
    first = float(knots[0])
    if mode == "keys":
        new = t.copy()
    else:
        # linear through (feature time, tap) with slope 1 beyond the ends (the ends are features)
        new = np.interp(knots, tapped, t)
    offset = (first if start is None else float(start)) - float(new[0])
    return TapTiming(TimeWarp(knots, new + offset), mode, tapped, t + offset, offset)


def taps_from_buttons(t: np.ndarray, buttons: np.ndarray, mask: int = 1) -> np.ndarray:
    """Tap times from a device's button bitmask: the samples where a button goes down.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds, non-decreasing.
    buttons : ndarray of int, shape (n,)
        Button bitmask per sample (bit 0: primary button / pen tip).
    mask : int
        Which buttons count as a tap (any of them going down).

    Returns
    -------
    ndarray, shape (k,)
        Times of the samples at which a button in ``mask`` is pressed that
        was not pressed in the sample before (a button already down in the
        first sample does not count).
    """
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    b = np.asarray(buttons).astype(np.uint64).reshape(-1) & np.uint64(mask)
    if b.shape != t.shape:
        raise PerformanceError(f"taps_from_buttons: t {t.shape} and buttons {b.shape} must have one entry per sample")
    if t.shape[0] < 2:
        return np.zeros(0)
    down = (b[1:] & ~b[:-1]) != 0
    return t[1:][down]

"""Passes crossed beyond the centre of the path's bend: timed by arc length between their neighbours.

:func:`retime.follow.follow_keys` times a key the path runs through when the
pen crosses the line through the key's point normal to the path.  On a bend,
those lines of neighbouring keys all meet near the bend's centre of curvature,
a radius ``R`` inside it.  A pen that cuts the bend (a loose hand's wobble
across a tight corner of baked keys a pixel or two apart) passes near that
centre, or beyond it, where every key's line of the bend is crossed at about
the same moment, some of them more than once or only touched: the crossing
then says nothing of when the pen went by the key.  Where the pen's reading
lies further inside the bend than ``R`` and the keys either side are read
outside that and lie within the hand's corner scale, the key is timed by arc
length between their readings (the hand's speed hardly changes over a few
pixels).  See ``docs/following.md`` ("Passes beyond a bend's centre").
"""

from __future__ import annotations

import numpy as np

from retime.follow_raw import unit
from retime.interp import interp_columns


def bend_passes(T: np.ndarray, is_pass: np.ndarray, eligible: np.ndarray, kept: np.ndarray, aligned: np.ndarray,
                t: np.ndarray, P: np.ndarray, s_ext: np.ndarray, t_in: np.ndarray, t_out: np.ndarray,
                reach: np.ndarray, scale: float) -> np.ndarray:
    """Re-time, in place, the passes whose reading lies beyond the centre of the path's bend at the key.

    Parameters
    ----------
    T : ndarray, shape (k,)
        The keys' readings, seconds (changed in place).
    is_pass : ndarray of bool, shape (k,)
        Keys read as passes.
    eligible : ndarray of bool, shape (k,)
        Passes that may be re-timed (not beside a dense corner's turn, whose dwell their readings bracket).
    kept : ndarray of bool, shape (k,)
        Readings that stand (not out of order): only those time a neighbour.
    aligned : ndarray, shape (n, 2)
        The smoothed take on the motion path's screen, pixels, at times ``t`` (shape (n,), seconds).
    P : ndarray, shape (k, 2)
        The keys' points, pixels.
    s_ext : ndarray, shape (k + 2,)
        0, the keys' arc positions, the path's length, pixels (:func:`retime.follow._key_reach`).
    t_in, t_out : ndarray, shape (k, 2)
        The path's unit directions into and out of each key over ``reach`` (shape (k,), pixels of arc).
    scale : float
        The hand's corner scale, pixels: both neighbouring keys within it, and the two readings that time a key
        within twice it of each other along the path.

    Returns
    -------
    ndarray of bool, shape (k,)
        The keys re-timed.
    """
    k = T.shape[0]
    done = np.zeros(k, dtype=bool)
    if k < 3:
        return done
    s_key = s_ext[1:-1]
    dense = np.maximum(s_key - s_ext[:-2], s_ext[2:] - s_key) < scale
    turning = np.any(t_in, axis=1) & np.any(t_out, axis=1)
    cand = eligible & dense & turning
    if not np.any(cand):
        return done
    theta = np.arccos(np.clip(np.sum(t_in * t_out, axis=1), -1.0, 1.0))
    radius = np.where(theta > 1e-9, reach / np.maximum(theta, 1e-300), np.inf)  # (the bend's, over the reach)
    x = interp_columns(T, t, (aligned[:, 0], aligned[:, 1]))
    depth = np.sum((x - P) * unit(t_out - t_in), axis=1)  # (how far inside the bend the pen was read)
    beyond = cand & (depth > radius)
    ok = np.nonzero(~beyond & kept)[0]
    for q in np.nonzero(beyond)[0].tolist():
        j = int(np.searchsorted(ok, q))
        if not 0 < j < ok.shape[0]:
            continue
        qa, qb = int(ok[j - 1]), int(ok[j])
        if not (is_pass[qa] and is_pass[qb]) or s_key[qb] - s_key[qa] > 2.0 * scale:
            continue
        f = (s_key[q] - s_key[qa]) / max(float(s_key[qb] - s_key[qa]), 1e-300)
        T[q] = T[qa] + f * (T[qb] - T[qa])
        done[q] = True
    return done

"""When the pen came to rest at, or left, a point of the motion path: the readings the anchors are timed by.

The take seen on the motion path's screen (:class:`PenOnPath`) answers when
the pen reached or left a point (:func:`edge`: on its distance from the rest
or its speed), when a movement between two timed marks stopped
(:func:`movement_stop_at`, :func:`retime.stops.movement_stop`), when it
came to rest beside the path's end (:func:`stop_at_rest`) and, where the
last key is too near the stop to show a movement, when the keys' timing
says it got there (:func:`arrival_at_keys_rate`).  :mod:`retime.anchors`
makes the ends' and holds' anchors from them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from operator import attrgetter
from typing import Any, Protocol

import numpy as np

from retime.follow_raw import crossings, position_runs
from retime.interp import interp_columns
from retime.paths import MotionPath, TimingPath
from retime.quantiles import median, median_columns


class Timed(Protocol):
    """A span of old time held to a span of performance time, seconds (:class:`retime.anchors.Anchor`)."""

    t0: float
    t1: float
    T0: float
    T1: float


_old_start = attrgetter("t0")  # an anchor's old start time


def edge(motion: MotionPath, timing: TimingPath, X: np.ndarray | None, noise: float, i: int, j_rest: int,
         j_move: int, arrive: bool, reach: float, by_speed: bool = False, strict: bool = False,
         min_rest: float = 0.12, exact: bool = False) -> float | None:
    """When the pen leaves (``arrive=False``) or reaches motion sample ``i``'s point, resting at ``j_rest``.

    ``by_speed``: read on the pen's speed (:func:`retime.onsets.onset_by_speed`), else on its distance
    from the rest (:func:`retime.stops.rest_edge`); either read again on the raw samples
    (:func:`retime.onsets.refine_onset`) except at the path's end.  ``strict`` (the path's end): a pen that over
    ``min_rest`` seconds up to ``j_rest`` runs on along the path into the point is tracing it, not resting (a
    path that creeps into its end, traced exactly, curls enough to shiver), and None is returned.  ``exact``: the
    take is the path itself (:attr:`PenOnPath.exact`).
    """
    from retime.follow import key_direction
    from retime.onsets import onset_by_speed, refine_onset
    from retime.stops import rest_edge, rest_radius, still_from

    if X is None:
        return None
    # the way the path comes in (an arrival) or goes out, one side only
    t_dir = key_direction(motion, i, max(min(0.01 * motion.size, reach), 1e-9), arrive)
    d = -t_dir if arrive else t_dir
    if not np.any(d):
        return None
    n = len(timing.t)
    j_rest, j_move = min(max(int(j_rest), 0), n - 1), min(max(int(j_move), 0), n - 1)  # (np.clip, without its cost)
    if arrive and j_move < j_rest:
        # a pen that runs on past the point before settling back reached it where it first crossed the line
        # through the point across the path (its rest is then no sign of when it arrived), if it got 0.3 % of the
        # size past it; and one that runs on past where it comes to rest, by a rest radius, and settles back
        # reached its rest where it first crossed the rest's line (a hand's wobble, or the take's normalisation
        # onto the path, may hold its rest a few pixels before or beyond the point); not where the path itself
        # runs past its point and comes back to it (a hook into the end), as the pen then does
        past = max(3.0 * noise, 0.003 * motion.size)
        back = max(3.0 * noise, min(past, rest_radius(noise)))
        g = (X[j_move : j_rest + 1] - motion.screen[i]) @ t_dir
        tt = timing.t[j_move : j_rest + 1]
        levels = [(0.0, past)]
        rest = g[-min(5, g.shape[0]):]  # (the rest: its last samples, still within a shake)
        if float(np.ptp(rest)) <= max(2.0 * noise, 0.5) and int(np.argmax(g)) < g.shape[0] - rest.shape[0]:
            levels.append((median(rest), back))
        for level, by in levels:
            up = crossings(g, tt, level, True)
            if up.size and float(g[tt >= up[0]].max()) - level > by:
                if _runs_past(motion, i, t_dir, reach, back):
                    break  # (the path's own run past, whichever line the pen crossed)
                return float(up[0])
    if by_speed:  # (the start: a pen may land beside the point and glide onto it before it rests)
        # a pen seen still (without noise: its positions repeated) within 0.3 s (onset_by_speed's slide), from the
        # first sample or after a glide onto the point seen over five samples or more, is read directly where it
        # first moves from there (rest_edge): after a glide at once, as the slide's reading on the speed can put the
        # onset in the still stretch; from the first sample where the speed shows none (a rest shorter than 0.12 s
        # before a start at speed, whose onset the speed's smoothing smears into it).  (Not a pen that jumps off in
        # a report or two, as a mouse does, and then stands still: it has left, not landed; real mouse strokes
        # 8-60 px off, read 0.5-8.7 frames late.  Nor samples that only agree within their noise: read as a rest,
        # they put keys of the accuracy suite's noisy takes off.)
        k_still = None  # (samples after j_rest)
        if j_move > j_rest:
            k = still_from(timing.t[j_rest : j_move + 1], X[j_rest : j_move + 1], exact=True)
            if k is not None and (k == 0 or k >= 5) and timing.t[j_rest + k] - timing.t[j_rest] <= 0.3:
                k_still = k
        e = None
        if k_still:
            e = rest_edge(timing.t, X, d, j_rest + k_still, j_move, reach, noise, min_rest=0.03, exact=exact)
        if e is None:
            k_out = int(np.searchsorted(motion.arc, float(motion.arc[i]) + reach, side="right"))  # (the way out)
            way_out = (motion.screen[i : max(k_out, i + 2)], motion.arc[i : max(k_out, i + 2)])
            e = onset_by_speed(timing.t, X, d, j_rest, j_move, reach, noise, slide=0.3, path=way_out, exact=exact)
        if e is None:
            e = rest_edge(timing.t, X, d, j_rest, j_move, reach, noise, exact=exact)
        if e is None and k_still == 0:
            e = rest_edge(timing.t, X, d, j_rest, j_move, reach, noise, min_rest=0.03, exact=exact)
    else:
        if strict and arrive and _traces_in(motion, timing, X, noise, i, j_rest, reach, min_rest):
            return None
        e = rest_edge(timing.t, X, d, j_rest, j_move, reach, noise, min_rest, strict, exact)
        # a hand that creeps while it rests shows no still stretch; its speed still shows the onset
        if e is None and not strict:  # (strict: an end, where a slow target traced exactly looks like a creeping pen)
            e = onset_by_speed(timing.t, X, d, j_rest, j_move, reach, noise, min(min_rest, 0.1))
    # read again on the raw samples, a minimum-jerk rise out of the rest; not at the end of the path, where the
    # pen runs on past the point and settles back, so what follows the arrival is no rest at its level
    if e is not None and not strict:
        r = refine_onset(timing.t, X, d, e, j_rest, j_move, noise, reach)
        e = e if r is None else r
    return e


def _traces_in(motion: MotionPath, timing: TimingPath, X: np.ndarray, noise: float, i: int, j_rest: int,
               reach: float, min_rest: float) -> bool:
    """Whether the pen, over the ``min_rest`` seconds up to ``j_rest``, runs on along the path into sample ``i``'s
    point (:func:`retime.onsets.traces`, over the ``reach`` pixels of arc before it): tracing, not resting."""
    from retime.onsets import traces

    k = int(np.searchsorted(motion.arc, float(motion.arc[i]) - reach, side="left"))
    j0 = int(np.searchsorted(timing.t, float(timing.t[j_rest]) - min_rest, side="left"))
    if i - k < 1 or j_rest - j0 < 2:
        return False
    return traces(X[j0 : j_rest + 1], (motion.screen[k : i + 1], motion.arc[k : i + 1]), max(2.0 * noise, 0.5))


def _runs_past(motion: MotionPath, i: int, t_dir: np.ndarray, reach: float, past: float) -> bool:
    """Whether the path, over the ``reach`` pixels of arc before sample ``i``, crosses the line through its point
    across ``t_dir`` (shape (2,)) and runs on beyond it by more than ``past`` pixels before coming back."""
    k0 = int(np.searchsorted(motion.arc, float(motion.arc[i]) - reach, side="left"))
    gp = (motion.screen[k0 : i + 1] - motion.screen[i]) @ t_dir
    up = crossings(gp, motion.t[k0 : i + 1], 0.0, True)
    return bool(up.size) and float(gp[motion.t[k0 : i + 1] >= up[0]].max()) > past


@dataclass
class PenOnPath:
    """The take seen on the motion path's screen, for reading when the pen came to rest or left a point.

    ``X``, ``noise``: :func:`retime.anchors.pen_frame`; ``prov``: the provisional anchors (ends, pins, correspondences).
    """

    motion: MotionPath
    timing: TimingPath
    X: np.ndarray | None
    noise: float
    prov: list[Timed]

    @cached_property
    def quantum(self) -> float:
        """The device's position step on this screen, pixels: 0 unless the raw positions lie on a grid.

        A mouse reports whole pixels of its window (the studio scales them into the viewport); where the take's
        raw positions lie on such a grid, the least non-zero step of ``X`` between samples (a pixel under the
        correspondence's normalisation): :func:`retime.follow_raw.device_step`.
        """
        from retime.follow_raw import device_step

        return device_step(self.timing.screen, self.X)

    @cached_property
    def exact(self) -> bool:
        """Whether the take is the path itself, played at some timing (:func:`retime.stops.on_path`).

        Judged on the raw take (the normalisation onto the path moves a take by hundredths of a pixel), at most
        400 of its samples.  Such a take's velocity turns where the path does, which is no resting pen's shiver.
        """
        from retime.stops import on_path

        P = self.timing.screen
        step = max(1, P.shape[0] // 400)
        return bool(on_path(P[::step], (self.motion.screen, self.motion.arc)))

    @cached_property
    def reports(self) -> tuple[np.ndarray, np.ndarray]:
        """:func:`reports` of the take on this screen: times (m,), s, and positions (m, 2), pixels."""
        return reports(self.timing.t, self.X)

    @property
    def end_tol(self) -> float:
        """How far from an end of the path the pen still rests on it: 2 % of the size or four shakes, pixels."""
        return max(0.02 * self.motion.size, 4.0 * self.noise)

    def reach_to(self, i: int, j: int) -> float:
        """Arc length between motion samples ``i`` and ``j`` (at least 0.1 % of the path), pixels."""
        return max(abs(float(self.motion.arc[j] - self.motion.arc[i])), 1e-3 * float(self.motion.arc[-1]))

    def edge(self, i: int, j_rest: int, j_move: int, arrive: bool, i_other: int, **kw: Any) -> float | None:
        """:func:`edge` at motion sample ``i``, the movement's scale the way to ``i_other``."""
        return edge(self.motion, self.timing, self.X, self.noise, i, j_rest, j_move, arrive,
                    self.reach_to(i, i_other), exact=self.exact, **kw)

    def refine(self, T_old: float, i: int, j_rest: int, j_move: int, arrive: bool, i_other: int) -> float:
        """:meth:`edge`, or ``T_old`` where the pen shows none."""
        e = self.edge(i, j_rest, j_move, arrive, i_other)
        return T_old if e is None else e

    def neighbour_T(self, t_old: float, before: bool) -> float | None:
        """The performance time of the nearest provisional anchor before (after) old time ``t_old``."""
        prov = self.prov
        cands = [a.T1 for a in prov if a.t1 < t_old] if before else [a.T0 for a in prov if a.t0 > t_old]
        if not cands:
            return None
        return max(cands) if before else min(cands)


def arrival_at_keys_rate(take: PenOnPath, keys: list[Timed], t_stop: float, span: float = 0.5) -> float | None:
    """When the pen reaches the stop at old time ``t_stop`` (the end, a hold), from how it passed the keys before.

    A key less than 2 % of the path's size before the stop leaves no movement to fit
    (:func:`retime.stops.movement_stop`), and what the pen shows over the last few pixels is its run past the end
    and settling back, or the last fraction of a pixel of its creep.  The old time from the last key ``k`` to the
    stop then follows the keys' timing: the performance times of the keys over the last ``span`` seconds (at least
    four times the gap to the stop) of old time up to ``k``, at least four of them and no hold among them, fitted
    by a quadratic in old time (least squares: a smooth timing's rate and its change), extrapolated to the stop.
    Only where the pen shows that it got there about then: within twice that time after ``k`` it comes within half
    the key's distance from the stop (at least two shakes); a pen that stands short of the end and jumps onto it
    later (a mouse's last report) has not.  ``keys``: followed key anchors (any order).  Returns seconds of
    performance time, or None.
    """
    motion, t, X = take.motion, take.timing.t, take.X
    ks = sorted((a for a in keys if a.t0 < t_stop), key=_old_start)
    if not ks or X is None:
        return None
    k = ks[-1]
    s_k, s_stop = np.interp([k.t0, t_stop], motion.t, motion.arc)
    sel = [a for a in ks if a.t0 >= k.t0 - max(span, 4.0 * (t_stop - k.t0))]
    if s_stop - s_k >= 0.02 * motion.size or len(sel) < 4:
        return None
    if any(motion.t[i1] > sel[0].t0 and motion.t[i0] < t_stop for i0, i1 in motion.holds()):
        return None
    x = np.array([a.t0 - k.t0 for a in sel])
    c = np.polyfit(x, np.array([a.T0 for a in sel]), 2)
    gap = t_stop - k.t0
    e = k.T0 + float(np.polyval(c, gap) - np.polyval(c, 0.0))
    if not (e > k.T0 and 2.0 * c[0] * gap + c[1] > 0 and 2.0 * c[0] * x[0] + c[1] > 0):
        return None
    p_k, p_stop = interp_columns(np.array([k.t0, t_stop]), motion.t, (motion.screen[:, 0], motion.screen[:, 1]))
    near = max(0.5 * float(np.linalg.norm(p_k - p_stop)), 2.0 * take.noise)
    seen = X[(t > k.T0) & (t <= k.T0 + 2.0 * (e - k.T0))]
    if seen.shape[0] == 0 or float(np.min(np.linalg.norm(seen - p_stop, axis=1))) > near:
        return None
    return e


def movement_stop_at(take: PenOnPath, t_stop: float, marks: list[Timed], arrive: bool,
                     least_way: float = 0.0) -> float | None:
    """:func:`retime.stops.movement_stop` at old time ``t_stop``: the arrival from the last mark before it, or
    the departure to the first after it (the nearest at least ``least_way`` pixels of arc away, where one is).

    ``marks`` are anchors already timed (keys the pen passed, the ends, holds): an arrival comes from where
    one ends (``t1``, ``T1``), a departure goes to where one begins (``t0``, ``T0``).
    """
    from retime.stops import REPORTS_TAIL, movement_stop

    ends = [(a.t1, a.T1) if arrive else (a.t0, a.T0) for a in marks]
    cands = [m for m in ends if (m[0] < t_stop if arrive else m[0] > t_stop)]
    if not cands or take.X is None:
        return None
    t_old, T_other = max(cands) if arrive else min(cands)
    motion = take.motion
    au, px, py = motion.distinct_arc()
    s_stop, s_other = np.interp([t_stop, t_old], motion.t, motion.arc)
    if least_way > 0 and abs(s_other - s_stop) < least_way:  # (the nearest mark too near: the next far enough)
        cands.sort(reverse=arrive)
        s_c = np.interp([m[0] for m in cands], motion.t, motion.arc)
        far = np.nonzero(np.abs(s_c - s_stop) >= least_way)[0]
        if far.size:
            (t_old, T_other), s_other = cands[int(far[0])], s_c[far[0]]
    e = movement_stop(take.timing.t, take.X, au, px, py, float(s_stop), float(s_other), motion.size, T_other,
                      take.noise, take.quantum, take.exact)
    if e is None and take.quantum > 0:  # (a rounding device's steps: read on the moments its reports changed)
        tr, Xr = take.reports
        e = movement_stop(tr, Xr, au, px, py, float(s_stop), float(s_other), motion.size, T_other, take.noise,
                          take.quantum, tail=REPORTS_TAIL)
    if e is None and arrive and s_stop >= float(au[-1]):
        e = stop_at_rest(take, au, px, py, float(s_other), T_other)
    return e


def stop_at_rest(take: PenOnPath, au: np.ndarray, px: np.ndarray, py: np.ndarray, s_other: float,
                 T_other: float, rest: float = 0.1) -> float | None:
    """The end's movement stop (:func:`retime.stops.movement_stop`) at where the pen comes to rest beside the end.

    The normalisation is never exact: a hand that stops a little short of, beside or past the path's end, or runs
    past it and settles, shows no rest *at* it, and every window of the fit fails its run-past check.  Where the
    take's last ``rest`` seconds are still (within four shakes, at least 1.5 px, of their median) and within 2 % of
    the size (or four shakes) of the end, the rest is the stop: its projection onto the path short of the end (the
    pen shifted by the rest's offset where that is further beside the path), else the path carried on straight to
    it.  ``au``, ``px``, ``py``: :meth:`MotionPath.distinct_arc`; ``s_other`` (pixels of arc) and ``T_other`` (s):
    the key the movement comes from.  None where the take shows no such rest.
    """
    from retime.stops import arc_of_points, movement_stop, rest_radius

    t, X, noise, size = take.timing.t, take.X, take.noise, take.motion.size
    if X is None:
        return None
    last = X[t >= t[-1] - rest]
    if last.shape[0] < 5:
        return None
    R = median_columns(last)
    lim = rest_radius(noise)
    end = np.array([px[-1], py[-1]])
    dr = float(np.linalg.norm(R - end))
    tol = take.end_tol
    if not (float(np.max(np.linalg.norm(last - R, axis=1))) <= lim and 1e-9 * size < dr <= tol):
        return None
    if dr <= lim:
        # a rest within four shakes of the end the fit did not take: only a pen that ran on past it by more (a hand's
        # overshoot) and settled back; not one that never got further once there (a mouse's last step onto it)
        d_end = np.linalg.norm(X[int(np.searchsorted(t, T_other)):] - end, axis=1)
        reached = np.nonzero(d_end <= lim)[0]
        if reached.size == 0 or not float(d_end[reached[0]:].max()) > lim:
            return None
    # (onto the path's last stretch only: a path that retraces itself passes the end's place earlier too)
    k = min(int(np.searchsorted(au, float(au[-1]) - 2.0 * tol)), au.shape[0] - 2)
    s_r = float(arc_of_points(R[None, :], np.column_stack([px[k:], py[k:]]), au[k:])[0])
    if s_r < float(au[-1]):  # short of the end: the stop is on the path
        if float(np.linalg.norm(R - [np.interp(s_r, au, px), np.interp(s_r, au, py)])) <= lim:
            return movement_stop(t, X, au, px, py, s_r, s_other, size, T_other, noise, take.quantum, take.exact)
        # (beside it beyond that radius: the normalisation's error, as a hand without tremor shows it; taken off)
        return movement_stop(t, X + (end - R), au, px, py, float(au[-1]), s_other, size, T_other, noise,
                             take.quantum, take.exact)
    au2 = np.append(au, float(au[-1]) + dr)  # past it (or beside it): the path carried on to the rest
    return movement_stop(t, X, au2, np.append(px, R[0]), np.append(py, R[1]), float(au2[-1]), s_other, size,
                         T_other, noise, take.quantum, take.exact)


def reports(t: np.ndarray, X: np.ndarray, least_rest: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """A rounding device's take as the moments its reported position changed, and its rests.

    Such a device (a mouse's whole pixels) reports a new position when the pen crosses the boundary half way
    to it: at each change the pen is at the middle of the two positions, while a report that stands says
    nothing of where in it the pen is, unless it stands for ``least_rest`` seconds or more (a rest, kept).
    ``t`` (n,), seconds; ``X`` (n, 2), pixels.  Returns the changes at those middles and the rests' samples, in
    time order (the arrays themselves where nothing changes).
    """
    if X.shape[0] < 3:
        return t, X
    ch = position_runs(X)  # (each report's first sample: the first sample, then every change)
    if ch.shape[0] < 2:
        return t, X
    ends = np.append(ch[1:], X.shape[0])  # (each report's samples are ch[i]..ends[i]-1)
    keep = np.repeat(t[ends - 1] - t[ch] >= least_rest, ends - ch)  # (every sample of a rest)
    keep[ch] = True  # (and each report's first)
    P = X.astype(np.float64).copy()
    P[ch[1:]] = 0.5 * (X[ch[1:] - 1] + X[ch[1:]])
    return t[keep], P[keep]

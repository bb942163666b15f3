"""When the pen leaves a point where it rests, or comes to rest at one: the stops of a take.

A take's start, its end and every hold are timed by when the pen leaves or
reaches a resting point (:func:`retime.anchors.build_anchors`), not by a
distance radius: a hand that has come to rest still creeps and shakes, and
a hand that leaves eases out over a fraction of a pixel first.

:func:`movement_stop`
    first, where the stop's neighbouring key is far enough away: the whole
    movement between the key and the stop, fitted as a minimum-jerk
    movement's head or tail in the two-thirds power law's coordinate
    (:func:`power_law_coordinate`);
:func:`rest_edge`
    on the pen's distance from the rest: the samples between twice its
    shake and a few per cent of the way to the next key, fitted by a power
    law in time and extrapolated to zero;
:func:`retime.onsets.onset_by_speed`
    on its (smoothed) speed along the way out, for a hand that creeps while
    it rests (and the start, where the pen may land beside the point and
    glide onto it);
:func:`retime.onsets.refine_onset`
    either estimate read again on the raw samples: a rest, then the cubic
    rise of a minimum-jerk movement, fitted by least squares;
:func:`still_until`
    a take seen without noise: where the pen first moves, read directly.

Every threshold scales with the pen's shake (:func:`retime.shake.jitter_level`).
"""

from __future__ import annotations

import numpy as np

from retime.interp import interp_columns
from retime.shake import difference_noise
from retime.jit import compiled
from retime.quantiles import median, median_columns, percentile


#: pixels: a pen seen still without noise that leaves (or reaches) its rest by a step larger than this is on a
#: device that rounds its positions (a mouse's whole pixels), not moving by a movement's first fraction of a
#: pixel; an absolute figure, since the shake measured on such a take says nothing about it
QUANTUM_STEP = 0.05
#: seconds: :func:`movement_stop` looks this much further past the closest report of such a device for the stop,
#: where its step is under FINE_GRID of the path's size and it reports nothing more: its last report into a rest
#: comes as the pen crosses half way to it, and a pen easing in goes on unseen (a coarser grid's few reports say
#: too little of that)
QUANTUM_TAIL = 0.1
FINE_GRID = 0.005
#: seconds: QUANTUM_TAIL where the stop is fitted again on the moments the reports changed
#: (:func:`retime.pen_rest.movement_stop_at`, after the fit on every sample showed none): a pen easing into its
#: last cell may go on unseen for 0.2 s, and the fit on its reports, each one a crossing, still shows the way in
#: (ease-final-hold mouse-studio seed 39: -5.23 frames, read where the reports end, to -0.39)
REPORTS_TAIL = 0.15

#: the two-thirds power law's floor as a radius of curvature in path sizes, ``α = 1 / (STRAIGHT_RADIUS · size)`` in
#: :func:`power_law_coordinate` (Viviani & Stucchi 1992): the performer model's ``straight_radius``; at one size every
#: stop on a curve read early into it and late out of it (mid-hold careful, 9 seeds: -0.22..+0.19 frame, now 0.07)
STRAIGHT_RADIUS = 2.0

#: seconds: :func:`movement_stop`'s fit may put the stop this much later (in arrival order) than the pen's own way
#: between four and one rest radius allows (:func:`latest_stop`; twice this into a rest); a fit any later is of
#: another movement
LATE_FIT = 0.02


def rest_radius(noise: float) -> float:
    """How far from a stop a pen at rest there may be: four shakes (``noise``, pixels), at least 1.5 px.

    A resting hand's shake and creep stay within it, and so does a mouse a pixel or so beside its rest
    (``retime.stops_kernels.stop_fit`` has the same figure).
    """
    return max(4.0 * noise, 1.5)


def still_until(t: np.ndarray, X: np.ndarray, js: np.ndarray, rest_n: int, floor: float, reach: float,
                 least: int = 7, step_in: bool = False) -> float | None:
    """Where a pen seen without noise first moves from its rest at ``js[0]`` (samples ``js`` in search order).

    The rest's samples (the first ``rest_n``) must agree to within
    :func:`difference_noise` (from their second differences), and
    that must lie far below the shake ``floor`` (pixels): a real hand's
    tremor never passes.  Returns the time, seconds, at which the
    distance from the rest crosses that tolerance after at least
    ``least`` still samples, or None.  A rest entered or left by a step
    (a rounding device's whole pixel) gives None, or with ``step_in``
    the time of the rest's first sample in time order (an arrival: the
    device's first report of the rest, to within the last half pixel).
    """
    if rest_n < 3:
        return None
    eps = max(difference_noise(X[js[:rest_n]], 2), 1e-9 * max(reach, 1.0))
    if not eps < 0.1 * floor:
        return None
    dist = np.linalg.norm(X[js] - X[js[0]], axis=1)
    moved = np.nonzero(dist > eps)[0]
    m = int(moved[0]) if moved.size else js.size
    if not least <= m < js.size:
        return None
    if dist[m] > QUANTUM_STEP:
        # the first step is a jump, not a movement's first fraction of a pixel: a device that rounds (a mouse's
        # whole pixels) showed nothing until the pen had moved half a pixel, so this is no exact reading
        return float(t[js[m - 1]]) if step_in and js[-1] < js[0] else None
    f = (eps - dist[m - 1]) / (dist[m] - dist[m - 1])
    return float(t[js[m - 1]] + f * (t[js[m]] - t[js[m - 1]]))


def shivers(X: np.ndarray) -> bool:
    """Whether the pen's samples ``X`` (shape (n, d), pixels) shiver: its velocity turns back three times or more.

    A resting hand shivers (its tremor, a sensor's noise turn it back and forth on each axis); a slowly moving
    target traced exactly turns a time or two at most.
    """
    dv = np.diff(X, axis=0)
    return int(np.sum(np.abs(np.diff(np.sign(dv), axis=0)) > 1)) >= 3


def still_from(t: np.ndarray, X: np.ndarray, least: float = 0.03, exact: bool = False) -> int | None:
    """The first sample of the first run where the pen's samples ``X`` (shape (n, d), pixels) stand still, or None.

    Three samples or more in a row, spanning at least ``least`` seconds of ``t`` (shape (n,), either order),
    each within the sampling noise of the one before (:func:`retime.shake.difference_noise` of the second
    differences, at least 1e-9 of the samples' spread): a pen at rest without noise (a device that rounds, a
    driver that smooths, an event-driven device's silence filled in as a held position) stands so; a path
    traced exactly does not, but where it creeps by steps as fine as their noise (:func:`shows_rest`).
    ``exact``: the run's positions repeat (to 1e-9 of the samples' spread), not only agree within their noise.
    """
    if X.shape[0] < 3:
        return None
    tiny = 1e-9 * max(float(np.ptp(X, axis=0).max()), 1.0)
    eps = tiny if exact else max(difference_noise(X, 2), tiny)
    still = np.linalg.norm(np.diff(X, axis=0), axis=1) <= eps
    edges = np.diff(np.concatenate([[0], still.astype(np.int8), [0]]))
    i, j = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]  # (runs of still steps i..j-1: samples i..j)
    ok = np.nonzero((j - i >= 2) & (np.abs(t[j] - t[i]) >= least))[0]
    return int(i[ok[0]]) if ok.size else None


def shows_rest(t: np.ndarray, X: np.ndarray, exact: bool = False) -> bool:
    """Whether the pen's samples ``X`` (n, d) at times ``t`` (n,) show a rest: they :func:`shivers` or stand
    still (:func:`still_from`).  A pen that does neither (a path traced exactly, moving all along) never rested.

    ``exact``: the take is the path itself (:func:`on_path`, :attr:`retime.pen_rest.PenOnPath.exact`), whose
    velocity turns only where the path does (a hook out of a start, a bend): those turns are no shiver; and it
    rests only where its positions repeat (a target creeping out of its first key at 1 px/s, sampled at 1 kHz,
    steps as finely as its second differences' noise: it stood still for 0.1 s, its start 83 ms late).
    """
    if still_from(t, X, exact=exact) is not None:
        return True
    return shivers(X) and not exact


def on_path(P: np.ndarray, path: tuple[np.ndarray, np.ndarray], tol: float = 0.02) -> bool:
    """Whether pen samples ``P`` (n, 2) lie on the polyline ``path`` (points (m, 2), arcs (m,)) as the path does.

    Nine in ten of them within ``tol``, a fiftieth of a pixel: a take that is the path itself, played at some
    timing (an animation's projection, a replay of one), lies that close to a finely sampled path (1e-4 px from
    its chords where it bends gently, 0.007 px about a hook finer than a step), but for the few samples where a
    sharp bend bows the curve away from a chord (0.44 px); no hand, and no device that senses one, stays that
    close (a tablet's shake and a smoothed hand's wobble are tenths of a pixel, a mouse's step a whole one).
    """
    if P.shape[0] < 3 or path[0].shape[0] < 2 or P.shape[1] != 2:
        return False
    return percentile(path_offsets(P, path)[1], 90) <= tol * tol


def path_offsets(P: np.ndarray, path: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pen samples ``P`` (n, 2) projected onto the polyline ``path`` (points (m, 2), arcs (m,), m >= 2, pixels):
    their arc positions (n,), pixels, and their squared distances from it (n,), pixels²."""
    pts, arc = path
    s = arc_of_points(P, pts, arc)
    on = interp_columns(s, arc, (pts[:, 0], pts[:, 1]))
    return s, np.sum((P - on) ** 2, axis=1)


def power_onset(x: np.ndarray, y: np.ndarray, powers: tuple[float, ...], step: int) -> tuple[float, float] | None:
    """Where ``y = a (x − x0)^p`` (``p`` among ``powers``, the best straight fit of ``y^(1/p)``) starts.

    ``step`` is +1 for a rise with ``x``, −1 for a rise against it.  Returns
    (relative residual, x0), or None when no power gives a rise that way.
    """
    A = np.column_stack([x, np.ones_like(x)])
    best = None
    for p in powers:
        yp = y ** (1.0 / p)
        coef, *_ = np.linalg.lstsq(A, yp, rcond=None)
        if not coef[0] * step > 0:
            continue
        r = float(np.sqrt(np.mean((A @ coef - yp) ** 2)) / max(np.ptp(yp), 1e-300))
        if best is None or r < best[0]:
            best = (r, float(-coef[1] / coef[0]))
    return best


def rest_edge(
    t: np.ndarray,
    X: np.ndarray,
    direction: np.ndarray,
    j_rest: int,
    j_move: int,
    reach: float,
    noise: float,
    min_rest: float = 0.12,
    strict: bool = False,
    exact: bool = False,
) -> float | None:
    """When the pen leaves (or reaches) a point where it rests: the onset of its motion, extrapolated.

    The pen eases out of a rest: its distance from the resting point grows
    like ``a (t − t0)^p`` (``p = 3`` for a minimum-jerk start, 2 for a
    constant push), so the first time it is measurably away comes late by
    however long the distance takes to exceed the shake.  Over the samples
    between ``2 noise`` and ``0.05 reach`` from the rest, ``g^(1/p)`` is
    fitted by a straight line in time for ``p`` in 1..3 (the best fit
    wins) and extrapolated to zero.  A way shorter than that (a path that
    curls into its end) is fitted up to 0.9 of how far the pen gets along
    it, if that is clear of the shake.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds.
    X : ndarray, shape (n, d)
        Pen positions, pixels.
    direction : ndarray, shape (d,)
        Unit direction the pen moves in as it leaves.
    j_rest : int
        A sample where the pen rests.
    j_move : int
        A later sample (earlier, to find an arrival) where it is well on its
        way; the search runs from ``j_rest`` towards ``j_move``.
    reach : float
        Distance, pixels, of the first key along the way (the scale of the
        movement).
    noise : float
        The pen's shake, pixels (:func:`retime.shake.jitter_level`).
    min_rest : float
        Seconds the pen must stay within the shake from ``j_rest`` on for
        a rest (else it is already moving and there is no onset to find).
    strict : bool
        Also ask that the rest moves less than a pixel and is slow next to
        the movement (an end of the path, where a slowly moving target is
        easily taken for a resting pen).
    exact : bool
        The take is the path itself: it rests only where its positions
        repeat, and its turns are no shiver (:func:`shows_rest`).

    A rest seen without noise (seven or more samples from ``j_rest`` on
    that agree to within four sigmas of the sampling noise, far below the
    shake floor) ends where the pen first moves beyond that: no model of
    the approach is needed.

    Returns
    -------
    float or None
        Seconds; None when the samples do not show an onset.
    """
    step = 1 if j_move >= j_rest else -1
    js = np.arange(j_rest, j_move + step, step)
    if js.size < 4:
        return None
    # the rest: at least ``min_rest`` seconds (and 3 samples) still within the shake
    rest_n = max(3, int(np.searchsorted(step * (t[js] - t[js[0]]), min_rest)))
    if rest_n >= js.size:
        return None
    # where it rests: the first few samples (a slow start moves the median of a longer stretch)
    base = median_columns(X[js[: min(rest_n, 5)]])
    g = (X[js] - base) @ direction
    lo = max(2.0 * noise, 0.5)  # pixels: sub-pixel motion is a rest for any pointing device
    hi = max(0.05 * reach, 3.0 * lo)
    shaking = shivers(X[js[: rest_n + 1]]) and not exact
    if not shaking and still_from(t[js], X[js], exact=exact) is None:
        return None  # (a pen gliding smoothly all the way, as a path traced exactly that never stops, never rests)
    if float(np.ptp(g[:rest_n])) > (min(lo, 1.0) if strict and not shaking else lo):
        return None  # (the pen is moving from the first sample on; strict: a creeping hand is onset_by_speed's)
    # a rest is slow next to the movement out of it (a pen tracing on at speed, however little it covers, is none)
    sp = np.linalg.norm(np.diff(X[js], axis=0), axis=1) / np.maximum(np.abs(np.diff(t[js])), 1e-12)
    if (strict and not shaking and sp.size > rest_n
            and median(sp[:rest_n]) > 0.1 * percentile(sp, 90)):
        return None
    # a rest seen without noise (its samples agree to a few sigmas of the sampling noise, from second
    # differences, far below the shake floor): the pen is still from the rest to where it stopped, and that
    # is read directly, at seven still samples or more
    # (at the end of the path, strict, a rest a mouse stepped into: its first report; the fit below, on the steps
    # of an approach that kept its speed to the last pixel, ran into the rest and was held where the search began)
    still = still_until(t, X, js, rest_n, lo, reach, step_in=strict)
    if still is not None:
        return _before_settling(t[js], g, still) if step < 0 else still
    above = np.nonzero(g > hi)[0]
    if above.size == 0:
        # a way into (out of) the point shorter than the reach, as where a path curls into its end: up to
        # most of how far the pen gets along it, if that is clear of the shake
        hi = 0.9 * float(g.max())
        above = np.nonzero(g > hi)[0] if hi >= 1.5 * lo else above
        if above.size == 0:
            return None
    jb = int(above[0])
    below = np.nonzero(g[:jb] <= lo)[0]
    if below.size == 0:
        return None
    ja = int(below[-1])
    sel = np.arange(ja + 1, jb + 1)
    sel = sel[g[sel] > lo]
    if sel.size < 3 or np.unique(g[sel]).size < 3:
        # too few samples between the shake and the reach (or a rounding device's one or two steps there, which
        # no power fits: a mouse's last pixel before its rest): where the pen crossed the shake
        k = ja
        f = (lo - g[k]) / (g[k + 1] - g[k]) if g[k + 1] != g[k] else 0.0
        return float(t[js[k]] + f * (t[js[k + 1]] - t[js[k]]))
    tt = t[js[sel]]
    best = power_onset(tt, g[sel], (1.0, 1.5, 2.0, 2.5, 3.0), step)
    if best is None:
        return None
    t0 = float(best[1])
    # never before the rest's own samples nor past the first clear sample of motion
    lim_a, lim_b = float(t[js[0]]), float(t[js[sel[0]]])
    return float(np.clip(t0, min(lim_a, lim_b), max(lim_a, lim_b)))


def _before_settling(tt: np.ndarray, g: np.ndarray, still: float) -> float:
    """Where a pen seen still without noise from ``still`` (seconds) on first reached its rest, searched back in time.

    ``tt`` (n,), seconds, and ``g`` (n,), pixels along the way in from the rest (positive towards where the pen
    came from), in search order from the rest.  A pen that stood still only after settling back from beyond the
    point (``g`` below zero where it last moved) arrived where it first crossed the rest's line on the way in, not
    where it came to rest after the overshoot: that crossing, or ``still`` where the pen came straight in.
    """
    k = int(np.searchsorted(-tt, -still, side="right"))  # (the first sample before the still stretch)
    if k >= g.shape[0] or not g[k] < 0.0:
        return still
    ins = np.nonzero(g[k:] > 0.0)[0]
    if ins.size == 0:
        return still
    b = k + int(ins[0])
    f = g[b - 1] / (g[b - 1] - g[b])
    return float(tt[b - 1] + f * (tt[b] - tt[b - 1]))


def power_law_coordinate(points: np.ndarray, step: float, size: float,
                         straight_radius: float = STRAIGHT_RADIUS) -> np.ndarray:
    """Progress along ``points`` (a path on a uniform arc grid) in the two-thirds power law's coordinate.

    A hand slows in curves: its speed goes as curvature^(-1/3) (Lacquaniti,
    Terzuolo & Viviani 1983), so its progress is uniform in
    ``u = ∫ ((κ + α) / α)^(1/3) ds`` rather than in arc length, with
    ``α = 1 / (straight_radius · size)`` keeping straight stretches finite
    (:data:`STRAIGHT_RADIUS`).  Curvature is taken on the path smoothed
    over two grid steps, and at most ``1 / (2 step)``.

    Parameters
    ----------
    points : ndarray, shape (m, 2)
        The path at arc positions ``step`` apart, pixels.
    step : float
        Their spacing, pixels.
    size : float
        The path's size, pixels.
    straight_radius : float
        The radius of curvature, in path sizes, at which the law's floor
        equals the curvature.

    Returns
    -------
    ndarray, shape (m,)
        ``u`` from the first point, pixels of straight-line equivalent.
    """
    from retime.smooth import gaussian_rows

    if points.shape[0] < 3:
        return np.arange(points.shape[0], dtype=np.float64) * step
    sm = gaussian_rows(np.ascontiguousarray(points, dtype=np.float64), 2.0)
    kernels = compiled(_build_stop_kernels)
    floor = float(straight_radius) * float(size)  # (1 / α, pixels)
    if kernels is not None and sm.shape[1] == 2:
        return kernels.power_law(sm, float(step), floor)
    d1 = np.gradient(sm, step, axis=0)
    tang = d1 / np.maximum(np.linalg.norm(d1, axis=1, keepdims=True), 1e-300)
    kappa = np.minimum(np.linalg.norm(np.gradient(tang, step, axis=0), axis=1), 0.5 / step)
    alpha = 1.0 / max(floor, 1e-300)
    w = ((kappa + alpha) / alpha) ** (1.0 / 3.0)
    return np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * step)])


def movement_stop(t: np.ndarray, X: np.ndarray, au: np.ndarray, px: np.ndarray, py: np.ndarray, s_stop: float,
                  s_other: float, size: float, t_other: float, noise: float = 0.0,
                  quantum: float = 0.0, exact: bool = False, tail: float = QUANTUM_TAIL) -> float | None:
    """When the pen's movement along the path between a stop and a key stops there (or starts from there).

    A minimum-jerk movement starts and ends with zero velocity and
    acceleration, so the way left to go to the stop is
    ``a x³ + b x⁴ + c x⁵`` in the time ``x`` before it (exactly, for the
    quintic of a movement between a key passed at any speed and a stop);
    likewise the way gone from a stop after it.  The pen's progress (its
    samples projected onto the path, in :func:`power_law_coordinate`) over
    the last 75 to 95 % of the way from the key (five windows, the median of
    their stops), and the rest at the stop, is fitted by least squares for
    every stop time on a 10 ms grid, then 1 ms about the best (at most
    about 150 samples over the way).  The fit rests on the whole movement,
    far above the shake, where the few samples nearest the stop (a fraction
    of a pixel, under tremor and a run past the point) show nothing.

    Parameters
    ----------
    t : ndarray, shape (n,)
        The take's sample times, seconds.
    X : ndarray, shape (n, 2)
        Its positions on the path's screen, pixels.
    au, px, py : ndarray, shape (m,)
        The path's distinct arc positions (increasing), pixels, and their
        screen x and y (:meth:`retime.paths.MotionPath.distinct_arc`).
    s_stop : float
        Arc position of the stop, pixels.
    s_other : float
        Arc position of the key the movement comes from (``s_other <
        s_stop``: an arrival) or goes to (``s_other > s_stop``: a departure).
    size : float
        The path's size, pixels.
    t_other : float
        Seconds: when the pen passed that key (samples beyond it are not used).
    noise : float
        The pen's shake, pixels (:func:`retime.shake.jitter_level`).
    quantum : float
        The device's position step, pixels (a mouse's whole pixel; 0 for a device that does not round): the
        pen comes closest to the stop where it first comes within this of its closest approach, since such a
        pen may sit a pixel nearer or further while it rests.
    exact : bool
        The take is the path itself (:func:`shows_rest`): its turns are no shiver of a resting pen.
    tail : float
        Seconds the fit's windows run further where such a device's step is under :data:`FINE_GRID` of the
        size and it reports nothing more (:data:`QUANTUM_TAIL`; :data:`REPORTS_TAIL` on its reports).

    Returns
    -------
    float or None
        Seconds; None when the take does not show such a movement (a way
        shorter than 2 % of the path's size, too few samples, the pen
        within four shakes of the stop for less than 0.1 s, no samples at
        rest beyond the stop, a fit that is not a steady movement, or one
        that leaves a rest earlier, or reaches one later, than the pen's
        way through its last rest radii allows: :func:`latest_stop`), or
        when its rest is seen without noise (:func:`rest_edge` reads where
        such a pen first moves directly, exactly).
    """
    arrive = s_other < s_stop
    seg = abs(s_stop - s_other)
    if not seg >= 0.02 * size or X is None:
        return None
    # the samples on the stop's side of the key, in the order of an arrival (a departure reversed in time)
    if arrive:
        j0 = int(np.searchsorted(t, t_other))
        tt, P = t[j0:], X[j0:]
    else:
        j1 = int(np.searchsorted(t, t_other, side="right"))
        tt, P = -t[:j1][::-1], X[:j1][::-1]
    if tt.shape[0] < 12:
        return None
    # a take that does not rest at the stop for 0.1 s (it ends, or begins, about as the pen gets there) shows
    # no stop the fit could find (it needs rest samples beyond the stop): none, at no cost
    p0 = np.array([np.interp(s_stop, au, px), np.interp(s_stop, au, py)])
    near = np.nonzero(np.sum((P - p0) ** 2, axis=1) <= rest_radius(noise) ** 2)[0]
    if near.size == 0 or tt[-1] - tt[near[0]] < 0.1:
        return None
    # (nor one that neither shivers nor stands still there: a path traced exactly through its end, or out of a
    # start where the target already moves, never rests, and a fit that assumes a rest puts the stop late)
    if not shows_rest(tt[near[0]:], P[near[0]:], exact):
        return None
    t_near = float(tt[near[0]])
    h = size / 2000.0
    # the power-law coordinate on a grid running a little past both ends where the path goes on (its
    # smoothing would otherwise bend the curvature at the stop), then cut at the stop
    a, b = min(s_stop, s_other), max(s_stop, s_other)
    lo, hi = max(a - 20.0 * h, float(au[0])), min(b + 20.0 * h, float(au[-1]))
    sg = np.linspace(lo, hi, max(int(np.ceil((hi - lo) / h)) + 1, 3))
    pg = np.column_stack([np.interp(sg, au, px), np.interp(sg, au, py)])
    ug = power_law_coordinate(pg, float(sg[1] - sg[0]), size)
    u_stop = float(np.interp(s_stop, sg, ug))
    inside = sg < s_stop if arrive else sg > s_stop
    if arrive:
        sg, ug, pg = np.append(sg[inside], s_stop), np.append(ug[inside], u_stop), np.vstack([pg[inside], p0])
    else:
        sg, ug, pg = np.append(s_stop, sg[inside]), np.append(u_stop, ug[inside]), np.vstack([p0, pg[inside]])
    s_p = arc_of_points(P, pg, sg)
    way = np.abs(s_stop - s_p)
    # the fit over the last 75, 80, ... 95 % of the way, and the median of what they give: where the way
    # begins, the pen is still coming out of the key's own movement and its drift in tempo, and how much of
    # that a single window takes in moved its stop by a few hundredths of a second
    # (at most ~150 samples over the way: a fast device's samples add no information the shake has not)
    D = np.abs(u_stop - np.interp(s_p, sg, ug))
    u_way = abs(u_stop - float(np.interp(s_other, sg, ug)))
    # the latest stop the pen's own way into (out of) its last rest radii allows, from four of a rounding device's
    # steps at least, where its half-step errors no longer time the way; into a rest only where the pen's shake does
    # not set the radius (its first crossing would come early) nor does it run past the point by half the radius
    # (an overshoot speeds the way in), with twice the slack
    lv = max(rest_radius(noise), 4.0 * quantum)
    t_latest = None
    if not arrive or (4.0 * noise <= rest_radius(0.0) and _past(P[near[0]:], p0, au, px, py, s_stop - lv)
                      <= 0.5 * rest_radius(noise)):
        t_latest = latest_stop(tt, D, abs(u_stop - float(np.interp(s_stop - lv if arrive else s_stop + lv, sg, ug))))
        if t_latest is not None:
            t_latest += (2.0 if arrive else 1.0) * LATE_FIT
    # a hesitation on the way out (in): the movement is the one before (after) it; on the way in a deep dip only
    i_h = _after_hesitation(tt, D, way, seg, size, 0.3 if arrive else 0.5)
    if i_h > 0:
        tt, P, way, D = tt[i_h:], P[i_h:], way[i_h:], D[i_h:]
        seg, u_way = float(way[0]), float(D[0])
    stride = max(1, int(np.ceil(np.count_nonzero(way <= 0.75 * seg) / 150.0)))
    if stride > 1:
        tt, P, way, D = tt[::stride], P[::stride], way[::stride], D[::stride]
    fracs = (0.75, 0.8, 0.85, 0.9, 0.95)
    unseen = tail if 0.0 < quantum <= FINE_GRID * size else 0.0
    kernels = compiled(_build_stop_kernels)
    if kernels is not None and P.shape[1] == 2:
        still, found = kernels.stop_fit(np.ascontiguousarray(tt, dtype=np.float64),
                                        np.ascontiguousarray(P, dtype=np.float64), D,
                                        np.ascontiguousarray(way, dtype=np.float64), float(seg), float(noise),
                                        p0, u_way, np.asarray(fracs), QUANTUM_STEP, float(quantum), unseen)
        if still or found.shape[0] < 3:
            return None
        t1 = float(np.median(found))
        return _came_near(t1, t_near, arrive, t_latest)
    wins = []
    for frac in fracs:
        w = _window(tt, P, D, way, frac * seg, noise, p0, float(quantum), unseen)
        if w == "still":
            return None
        if w is not None:
            wins.append(w)
    if len(wins) < 3:
        return None
    ests = _fit_windows(tt, D, wins, u_way)
    if len(ests) < 3:
        return None
    return _came_near(float(np.median(ests)), t_near, arrive, t_latest)


def _came_near(t1: float, t_near: float, arrive: bool, t_latest: float | None = None) -> float | None:
    """:func:`movement_stop`'s stop ``t1`` (arrival order, seconds), or None where the pen's way shows no such stop.

    A pen still further from the stop than its rest radius (:func:`rest_radius`), first within it at ``t_near``,
    has not stopped there: a fit that puts the stop before (a take whose way in ends in a steady deceleration,
    not the quintic's, such as a path traced exactly with a Bézier ease into its end: 163 ms early, 3.5 px from
    it at 46 px/s) describes no movement of the pen's.  Nor one that puts it after ``t_latest`` (:func:`latest_stop`
    with its slack, :data:`LATE_FIT`; None: not known).  Returned in the take's own time (negated back for a
    departure).
    """
    if t1 < t_near or (t_latest is not None and t1 > t_latest):
        return None
    return t1 if arrive else -t1


def _past(P: np.ndarray, p: np.ndarray, au: np.ndarray, px: np.ndarray, py: np.ndarray, s_from: float) -> float:
    """How far the pen samples ``P`` (n, 2) get beyond the point ``p`` (2,), along the path's way into it from arc
    ``s_from`` (``au``, ``px``, ``py`` as :func:`movement_stop` has them), pixels (negative: never as far)."""
    e = p - np.array([np.interp(s_from, au, px), np.interp(s_from, au, py)])
    e = e / max(float(np.linalg.norm(e)), 1e-300)
    return float(np.max((P - p) @ e)) if P.shape[0] else -np.inf


def latest_stop(tt: np.ndarray, D: np.ndarray, level: float, k: float = 4.0) -> float | None:
    """The latest stop a minimum-jerk movement allows, from the pen's way from ``k`` times ``level`` to it, seconds.

    Near its stop such a movement's way left grows as the cube of the time to it (``10 W (x / T)³``, and
    less beyond: the quintic's next terms are negative), so the pen that took ``Δ`` seconds from ``k``
    levels to one has at most ``Δ / (k^(1/3) − 1)`` seconds left.  A fit of the whole movement that stops
    later (a hesitation on the way, which the quintic cannot bend to, makes it longer) is of another
    movement: the pen out of a start that hesitates on its way to the first key was read 90-100 ms before it
    left (turn-cubicspline careful s52, turn-corner s44), and into the end of two-keys after a hesitation
    and a slow stretch 0.12 s after it stopped (careful s42).

    ``tt`` (n,), seconds, and ``D`` (n,), the way left in the power law's coordinate (where the movement is
    minimum-jerk; pixels), in :func:`movement_stop`'s arrival order; ``level``: the way of one rest radius
    (:func:`rest_radius`) there.  Crossings are interpolated between samples: the first within ``level``,
    the last beyond ``k`` levels before it.  None if the way does not run from ``k`` levels into one.
    """
    inside = np.nonzero(D <= level)[0]
    if inside.size == 0 or inside[0] == 0 or not level > 0:
        return None
    n = int(inside[0]) + 1
    far = np.nonzero(D[: n - 1] > k * level)[0]
    if far.size == 0:
        return None
    j = int(far[-1])

    def crossing(i: int, lv: float) -> float:
        return float(tt[i] + (tt[i + 1] - tt[i]) * (D[i] - lv) / max(float(D[i] - D[i + 1]), 1e-300))

    t_in, t_far = crossing(n - 2, level), crossing(j, k * level)
    return t_in + (t_in - t_far) / (k ** (1.0 / 3.0) - 1.0)


def _after_hesitation(tt: np.ndarray, D: np.ndarray, way: np.ndarray, seg: float, size: float, depth: float) -> int:
    """The sample (in :func:`movement_stop`'s arrival order) of the last hesitation on the way to the stop, or 0.

    The pen's speed in the power law's coordinate (``D``: the way left in it at times ``tt``, seconds; ``way``:
    pixels of arc left, of ``seg``), smoothed over 20 ms: a local minimum with the pen over 0.3 of its peak over
    the way both before it and between it and the stop (a move of its own either side: the far one may be the
    slower), under ``depth`` of the slower side's, and 2 % of the path's ``size`` still to go.  A minimum-jerk
    movement's speed rises and falls once; a hand that hesitates on the way makes two.  ``depth`` is 0.3 on the
    way in, where a sloppy hand's tremor slows it by half (an ease into a hold), 0.5 on the way out.
    """
    from retime.smooth import gaussian_rows

    n = tt.shape[0]
    dt = median(np.diff(tt)) if n >= 5 else 0.0
    on = way <= seg
    if not dt > 0 or not on.any():
        return 0
    v = -np.gradient(gaussian_rows(D[:, None].astype(np.float64), max(0.02 / dt, 0.5))[:, 0], tt)
    peak = float(v[on].max())
    if not peak > 0:
        return 0
    m = np.arange(1, n - 1)
    before = np.maximum.accumulate(np.where(on, v, 0.0))  # (the fastest on the way up to each sample)
    after = np.maximum.accumulate(v[::-1])[::-1]  # (the fastest from each sample on to the stop)
    dip = m[(v[m] <= v[m - 1]) & (v[m] <= v[m + 1]) & on[m] & (way[m] >= 0.02 * size) & (after[m] >= 0.3 * peak)
            & (before[m] >= 0.3 * peak) & (v[m] < depth * np.minimum(after[m], before[m]))]
    return int(dip[-1]) if dip.size else 0


def settles_back(tt: np.ndarray, P: np.ndarray, p: np.ndarray, k: int, radius: float, bound: float,
                 within: float = 0.5, hold: float = 0.1) -> bool:
    """Whether the pen, past the point ``p`` (shape (2,)) at sample ``k``, comes back to rest on it: an overshoot.

    Within ``within`` seconds of sample ``k`` the pen is back within ``radius`` of ``p`` and stays there for
    ``hold`` seconds, having gone no further than ``bound`` from it meanwhile (pixels; ``tt``, ``P`` as
    :func:`_window` has them).  A hand overshoots a stop by a few pixels and settles back; a take drawn on past
    the end of the path does not come back.
    """
    d2 = np.sum((P[k:] - p) ** 2, axis=1)
    tk = tt[k:]
    inside = d2 <= radius * radius
    gone = np.nonzero(~inside)[0]
    if gone.size == 0:
        return True
    # (back after it went beyond the radius: a pen that rests a moment and then runs on does not settle)
    for j in np.nonzero(inside & (tk - tk[0] <= within) & (np.arange(tk.shape[0]) > gone[0]))[0]:
        if float(d2[:j].max()) > bound * bound:
            return False
        out = np.nonzero(~inside[j:])[0]
        last = tk[-1] if out.size == 0 else tk[j + int(out[0]) - 1]
        if last - tk[j] >= hold:
            return True
    return False


def _window(tt: np.ndarray, P: np.ndarray, D: np.ndarray, way: np.ndarray, reach: float, noise: float,
            p_stop: np.ndarray, close_tol: float = 0.0, unseen: float = 0.0) -> tuple[int, int] | str | None:
    """The samples ``[k0, k1)`` (arrival order) that :func:`movement_stop` fits over ``reach`` pixels of arc.

    From the last sample further than ``reach`` from the stop, to a quarter of the movement (at least
    0.12 s, and ``unseen`` seconds more where the position stands meanwhile) past where the pen first comes
    closest to the point (a hand that rests a little beside it later, or drifts back along a curve, is no
    longer the movement).  ``"still"`` for a pen seen still
    there without noise; None for too few samples, or a pen that moves on more than four shakes (at least
    1.5 px) from the point ``p_stop`` (shape (2,)) meanwhile.  "Closest" is within ``close_tol`` (the
    device's quantum, :func:`movement_stop`'s ``quantum``) of the least way left.
    """
    out = np.nonzero(way > reach)[0]
    k0 = int(out[-1]) + 1 if out.size else 0
    if tt.shape[0] - k0 < 8:
        return None
    dk = D[k0:]
    kc = k0 + int(np.argmax(dk <= float(dk.min()) + close_tol))  # (close_tol 0: the first closest sample)
    t_close = float(tt[kc])
    quarter = 0.25 * (t_close - float(tt[k0]))
    k1 = int(np.searchsorted(tt, t_close + max(0.12 + unseen, quarter), side="right"))
    if unseen > 0 and np.any(P[kc:k1] != P[kc]):  # (only a pen unseen since: a device that reported a move saw it)
        k1 = int(np.searchsorted(tt, t_close + max(0.12, quarter), side="right"))
    rest = P[kc:k1]
    # a pen that runs on past the point (a take drawn beyond the path's end) does not rest there: no stop
    # of a minimum-jerk movement to fit (the crossing of the point times it, :func:`retime.pen_rest.edge`);
    # one that overshoots it a little and settles back on it does (a hand without tremor, or smoothed by its
    # driver, whose shake gives a rest radius smaller than the overshoot)
    if (rest.shape[0] and float(np.max(np.sum((rest - p_stop) ** 2, axis=1))) > rest_radius(noise) ** 2
            and not settles_back(tt, P, p_stop, kc, rest_radius(noise), 0.1 * reach)):
        return None
    if rest.shape[0] >= 7:
        eps = difference_noise(rest, 2)
        lim = 0.1 * max(2.0 * noise, 0.5)
        # (and it came to rest by a fraction of a pixel: a step of a rounding device's whole pixel into the rest
        # hides the end of the movement, which the fit then shows)
        step_in = float(np.linalg.norm(P[kc] - P[kc - 1])) if kc > 0 else 0.0
        if eps < lim and float(np.max(np.linalg.norm(rest - rest[-1], axis=1))) <= 4.0 * eps and step_in <= QUANTUM_STEP:
            return "still"  # (a pen seen still, without noise: read directly)
    if k1 - k0 < 8 or tt[k1 - 1] - tt[k0] < 0.05:
        return None
    return k0, k1


def _fit_windows(tt: np.ndarray, D: np.ndarray, wins: list[tuple[int, int]], u_way: float) -> list[float]:
    """Each window's stop time: :func:`_tail_fits` on a 10 ms grid, then 1 ms about its best, all at once.

    A window whose best is the last of its grid (no rest beyond the stop shows) or whose fitted way does
    not grow steadily with the time from the stop (to 2 % of ``u_way``) gives none.
    """
    grids = [np.arange(float(tt[k0]) + 0.01, float(tt[k1 - 1]) - 0.01, 0.01) for k0, k1 in wins]
    keep = [i for i, g in enumerate(grids) if g.shape[0] >= 3]
    if not keep:
        return []
    wins, grids = [wins[i] for i in keep], [grids[i] for i in keep]
    sse, _ = _tail_fits(tt, D, grids, wins)
    fines, ok = [], []
    at = 0
    for g in grids:
        k = int(np.argmin(sse[at : at + g.shape[0]]))
        ok.append(k < g.shape[0] - 1)
        fines.append(np.arange(g[max(k - 1, 0)], g[min(k + 1, g.shape[0] - 1)] + 1e-12, 0.001))
        at += g.shape[0]
    sse_f, coef = _tail_fits(tt, D, fines, wins)
    out, at = [], 0
    for (k0, k1), f, good in zip(wins, fines, ok):
        kf = at + int(np.argmin(sse_f[at : at + f.shape[0]]))
        at += f.shape[0]
        if not good:
            continue  # (no rest beyond the stop in the take: the stop is not shown)
        t1 = float(f[kf - at + f.shape[0]])
        span = float(tt[k1 - 1] - tt[k0])
        x = np.linspace(0.0, max(t1 - float(tt[k0]), 1e-9) / span, 64)
        c = coef[kf]
        fit = c[0] * x ** 3 + c[1] * x ** 4 + c[2] * x ** 5
        if float(np.min(np.diff(fit))) >= -0.02 * u_way:
            out.append(t1)
    return out


def arc_of_points(P: np.ndarray, pg: np.ndarray, sg: np.ndarray) -> np.ndarray:
    """Arc positions (shape (n,)) of points ``P`` (n, 2) projected onto the polyline ``pg`` (m, 2) at arcs ``sg``."""
    m = pg.shape[0]
    stride = 8
    kernels = compiled(_build_stop_kernels)
    if kernels is not None and P.shape[1] == 2 and m >= 2:
        return kernels.project(np.ascontiguousarray(P, dtype=np.float64), np.ascontiguousarray(pg, dtype=np.float64),
                               np.ascontiguousarray(sg, dtype=np.float64), stride)
    coarse = pg[::stride]
    jc = np.argmin(np.sum((P[:, None, :] - coarse[None, :, :]) ** 2, axis=2), axis=1) * stride
    cand = np.clip(jc[:, None] + np.arange(-stride, stride + 1)[None, :], 0, m - 1)
    jn = cand[np.arange(P.shape[0]), np.argmin(np.sum((pg[cand] - P[:, None, :]) ** 2, axis=2), axis=1)]
    best_s = sg[jn].copy()
    best_d = np.sum((pg[jn] - P) ** 2, axis=1)
    for a in (np.maximum(jn - 1, 0), np.minimum(jn, m - 2)):
        v = pg[a + 1] - pg[a]
        f = np.clip(np.sum((P - pg[a]) * v, axis=1) / np.maximum(np.sum(v * v, axis=1), 1e-300), 0.0, 1.0)
        d = np.sum((pg[a] + f[:, None] * v - P) ** 2, axis=1)
        better = d < best_d
        best_s = np.where(better, sg[a] + f * (sg[a + 1] - sg[a]), best_s)
        best_d = np.where(better, d, best_d)
    return best_s


def _build_stop_kernels():
    import retime.stops_kernels

    return retime.stops_kernels


def _tail_fits(t: np.ndarray, D: np.ndarray, grids: list[np.ndarray],
               wins: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares fits of ``D ≈ a x³ + b x⁴ + c x⁵ + r``, ``x = max(t1 − t, 0) / span``, for each end ``t1``.

    ``grids[i]`` are the ends tried over the samples ``wins[i] = (k0, k1)`` (``span`` their duration);
    all windows at once, the normal equations from power sums of ``x``.  Returns the residual sums of
    squares and the coefficients (a, b, c, r), shapes (e,) and (e, 4), the grids' ends laid end to end.
    """
    lo, hi = min(w[0] for w in wins), max(w[1] for w in wins)
    ts, Ds = t[lo:hi], D[lo:hi]
    ends = np.concatenate(grids)
    reps = [g.shape[0] for g in grids]
    k0 = np.repeat(np.array([w[0] - lo for w in wins], dtype=np.int64), reps)
    k1 = np.repeat(np.array([w[1] - lo for w in wins], dtype=np.int64), reps)
    span = np.repeat([float(t[w[1] - 1] - t[w[0]]) for w in wins], reps)
    kernels = compiled(_build_stop_kernels)
    if kernels is not None:
        return kernels.tail_fits(np.ascontiguousarray(ts, dtype=np.float64),
                                 np.ascontiguousarray(Ds, dtype=np.float64), k0, k1, span, ends)
    j = np.arange(hi - lo)
    inside = (j[None, :] >= k0[:, None]) & (j[None, :] < k1[:, None])
    x = np.where(inside, np.maximum(ends[:, None] - ts[None, :], 0.0), 0.0) / span[:, None]
    x3 = x * x * x
    x4 = x3 * x
    x5 = x4 * x
    S3, S4, S5 = x3.sum(axis=1), x4.sum(axis=1), x5.sum(axis=1)
    S6, S7, S8 = np.einsum("en,en->e", x3, x3), np.einsum("en,en->e", x3, x4), np.einsum("en,en->e", x4, x4)
    S9, S10 = np.einsum("en,en->e", x4, x5), np.einsum("en,en->e", x5, x5)
    cD = np.concatenate([[0.0], np.cumsum(Ds)])
    cD2 = np.concatenate([[0.0], np.cumsum(Ds * Ds)])
    n = (k1 - k0).astype(np.float64)
    G = np.stack([np.stack([S6, S7, S8, S3], axis=1), np.stack([S7, S8, S9, S4], axis=1),
                  np.stack([S8, S9, S10, S5], axis=1), np.stack([S3, S4, S5, n], axis=1)], axis=1)
    g = np.stack([x3 @ Ds, x4 @ Ds, x5 @ Ds, cD[k1] - cD[k0]], axis=1)
    G = G + np.eye(4)[None] * (1e-12 * np.trace(G, axis1=1, axis2=2)[:, None, None] + 1e-300)
    coef = np.linalg.solve(G, g[:, :, None])[:, :, 0]
    sse = (cD2[k1] - cD2[k0]) - np.einsum("ei,ei->e", coef, g)
    return sse, coef

"""The robust matcher behind ``auto``: a sketch is a rotated, scaled, wobbly copy of the path that runs long.

Steps:

1. resample the motion path at equal screen arc-length steps; resample the
   sketch finely, smooth it in space (a fraction of its size, so jitter and
   the shiver of a dwell do not add arc length) and resample it again;
2. normalise the sketch onto the path with a similarity (Procrustes:
   rotation, uniform scale, shift; never a reflection), first from a
   proportional-arc guess, then refitted to the match, a few rounds (a
   fit ends when its refit moves less than a tolerance, or when it comes
   close to a similarity another fit converged to: it would end there);
3. align by a slope-constrained dynamic program (steps (1, k) and (k, 1),
   k <= 3, so neither path can be skipped or stretched more than 3×) over a
   cost of squared distance plus a tangent-direction term (so a loop's two
   passes through a crossing are told apart);
4. the sketch's ends are open: the match may start anywhere in its first
   ``max_cut`` of arc and end anywhere in its last, so overshoot is cut off
   rather than stretched into the animation;
5. open ends are ambiguous where the path ends straight on (a copy of the
   path scaled up about a sharp corner or reversal and trimmed lies on it
   as well as the take does): a match fitted from the identity (the sketch
   drawn over the path) that stays in place is preferred if it fits as
   well; otherwise an end is cut only if holding it to the take's end fits
   visibly worse (:func:`_prefer_uncut`);
6. every matched point carries a confidence from its distance to the path
   after alignment, relative to the path's size.

Every threshold is relative to a path's size, so zoom changes nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from retime.contour import (ArcTable, Similarity, SimilarityND, extent, procrustes, procrustes_nd, row_norms,
                            unique_sorted)
from retime.errors import CorrespondenceError
from retime.interp import interp_columns
from retime.alignment import first_visit, refine_end, project_local, slope_dp_points
from retime.paths import arc_length
from retime.quantiles import median, percentile
from retime.smooth import gaussian_rows

_INF = np.inf
#: a fit whose similarity comes this close (log scale plus rotation, radians; shift 10x this of the path's
#: size) to one another fit converged to, with the same ends, is taken to converge there too
_JOIN = 1e-3


@dataclass
class DenseMatch:
    """A dense monotone match between a motion path and a sketch.

    Attributes
    ----------
    s_motion : ndarray, shape (n,)
        Screen arc positions on the motion path, pixels, increasing, from 0
        to its length.
    s_timing : ndarray, shape (n,)
        Matched arc positions on the timing path (its ``arc``), pixels,
        non-decreasing.
    residual : ndarray, shape (n,)
        Distance between each motion point and its match after alignment,
        as a fraction of the motion path's size.
    transform : Similarity
        Sketch (``timing.smooth`` pixels) onto the motion path's screen.
    cost : float
        Mean alignment cost per matched cell (dimensionless).
    """

    s_motion: np.ndarray
    s_timing: np.ndarray
    residual: np.ndarray
    transform: Similarity
    cost: float


def _unit_tangents(p: np.ndarray) -> np.ndarray:
    if p.ndim == 2 and p.shape[0] >= 2 and p.dtype == np.float64:
        # np.gradient(p, axis=0) written out (central differences halved, one-sided at the ends: its very
        # arithmetic), without its general-purpose overhead
        g = np.empty_like(p)
        np.subtract(p[2:], p[:-2], out=g[1:-1])
        g[1:-1] /= 2.0
        g[0] = p[1] - p[0]
        g[-1] = p[-1] - p[-2]
    else:
        g = np.gradient(p, axis=0)
    nrm = row_norms(g)
    w = np.where(nrm > 0, nrm, 1.0)
    for c in range(g.shape[1]):  # a column at a time: the same quotients as dividing by w[:, None]
        g[:, c] /= w
    return g


class _Sketch:
    """The sketch, smoothed in space and resampled by its own (smoothed) arc, with original arc kept."""

    def __init__(self, points: np.ndarray, arc: np.ndarray, fine: int, smooth_rel: float,
                 table: ArcTable | None = None, size: float | None = None):
        if size is None:
            size = float(np.linalg.norm(extent(points))) or 1.0
        P, s = (table or ArcTable(points, arc)).resample(fine)
        step = s[1] - s[0] if fine > 1 else 1.0
        sigma = smooth_rel * size / max(step, 1e-300)
        if sigma > 0.3:
            P = gaussian_rows(P, sigma)
            P[0], P[-1] = points[0], points[-1]
        self.P = P
        self.s_orig = s
        self.arc = arc_length(P)
        self.length = float(self.arc[-1])
        # the distinct arc positions and the points and original arc there, once (every sampling uses them)
        au, first = unique_sorted(self.arc)
        self._au = au
        every = first.shape[0] == P.shape[0]  # (no sample repeats, the usual case: nothing to gather)
        P_u = P if every else P[first]
        self._cols = [np.ascontiguousarray(P_u[:, c]) for c in range(P.shape[1])]  # np.interp copies a strided one
        self._so_u = s if every else s[first]
        self._samples: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def at(self, q: np.ndarray) -> np.ndarray:
        """Points at smoothed-arc positions ``q`` (k,); returns (k, d)."""
        if self._au.shape[0] < 2:
            return np.repeat(self.P[:1], len(q), axis=0)
        return interp_columns(q, self._au, self._cols)

    def sample(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """``m`` points at equal smoothed-arc steps and their original arc positions.

        Kept per ``m`` (the rounds of a fit mostly ask for the same count);
        callers must not modify the arrays returned.
        """
        hit = self._samples.get(m)
        if hit is None:
            q = np.linspace(0.0, self.length, m)
            if self._au.shape[0] < 2:
                pts, so = np.repeat(self.P[:1], m, axis=0), np.linspace(0, self.s_orig[-1], m)
            else:
                pts, so = self.at(q), np.interp(q, self._au, self._so_u)
            hit = self._samples[m] = (pts, so, _unit_tangents(pts))
        return hit[0], hit[1]

    def tangents(self, m: int) -> np.ndarray:
        """Unit tangents (m, d) of :meth:`sample` ``(m)``'s points (kept with them; do not modify)."""
        self.sample(m)
        return self._samples[m][2]


def _interp_cols(q: np.ndarray, xp: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``np.interp`` of every column of ``P`` (k, d) at ``q``; returns (len(q), d)."""
    return interp_columns(q, xp, [P[:, c] for c in range(P.shape[1])])


def _similarity_fit(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None) -> Similarity | SimilarityND:
    """Procrustes without reflection: :func:`procrustes` in 2-D (as always), :func:`procrustes_nd` otherwise."""
    if np.shape(src)[1] == 2:
        return procrustes(src, dst, weights)
    return procrustes_nd(src, dst, weights)


def _identity(d: int) -> Similarity | SimilarityND:
    return Similarity(1.0, 0.0, np.zeros(2)) if d == 2 else SimilarityND.identity(d)


def _rotation_change(a: Similarity | SimilarityND, b: Similarity | SimilarityND) -> float:
    """Angle between two similarities' rotations, radians."""
    if isinstance(a, Similarity) and isinstance(b, Similarity):
        return abs(np.angle(np.exp(1j * (b.angle - a.angle))))
    d = b.R.shape[0]
    c = (float(np.trace(b.R @ a.R.T)) - (d - 2)) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def robust_match(
    motion_screen: np.ndarray,
    motion_arc: np.ndarray,
    sketch: np.ndarray,
    sketch_arc: np.ndarray,
    *,
    n: int = 320,
    max_cut: float = 0.25,
    open_start: bool = True,
    open_end: bool = True,
    transform: Similarity | None = None,
    iterations: int = 4,
    tangent_weight: float = 0.02,
    smooth_rel: float = 0.004,
    max_slope: int = 3,
    refit: str = "span",
    trim: float = 0.05,
    cut_tolerance: float = 0.002,
    in_place_rel: float = 0.02,
    end_radius: tuple[float, float] | None = None,
) -> DenseMatch:
    """Match a sketch to a motion path, robust to similarity, wobble and overshoot.

    Parameters
    ----------
    motion_screen : ndarray, shape (k, d)
        Motion path on screen, pixels (``d = 2``); or any other dimension,
        e.g. the world path, scene units, against a 3-D take
        (:mod:`retime.take3d`).
    motion_arc : ndarray, shape (k,)
        Its arc length, pixels.
    sketch : ndarray, shape (l, d)
        The timing path (smoothed positions), pixels (or the 3-D take, any
        units: the similarity absorbs the scale).
    sketch_arc : ndarray, shape (l,)
        Its arc length, pixels.
    n : int
        Motion-path samples of the alignment.
    max_cut : float
        Largest fraction of the sketch's arc that an open end may cut off.
    open_start, open_end : bool
        Whether the sketch's start / end is open.
    transform : Similarity or SimilarityND, optional
        Use this normalisation as is (no refit), e.g. when matching a piece
        between two pinned correspondences (a :class:`SimilarityND` when
        ``d != 2``).
    iterations : int
        Rounds of (align, refit the similarity to the match).
    tangent_weight : float
        Weight of ``1 − cos`` of the tangent angle against squared distance
        relative to the path's size.
    smooth_rel : float
        Gaussian smoothing of the sketch, fraction of its size.
    max_slope : int
        Slope limit of the alignment.
    refit : {"span", "match"}
        How the similarity is refitted each round: ``span`` pairs the
        motion path with the matched span of the sketch by proportional arc
        length, ``match`` pairs each motion point with its aligned sketch
        point (ICP).
    trim : float
        With ``refit="match"``, the fraction of the motion path's arc at each
        end left out of the refit (a sketch that stops short or runs on must
        not bend the fit).
    cut_tolerance : float
        An open end is cut only if the match holding that end to the take's
        end fits worse by more than this fraction of the path's size (95th
        percentile and worst residual; see :func:`_prefer_uncut`).
    in_place_rel : float
        A match fitted from the identity (the sketch drawn over the path)
        whose similarity moves no sketch point further than this fraction of
        the path's size is preferred when it fits as well (within
        ``cut_tolerance``) as the best one: it settles which of the equally
        good matches of a path whose ends run straight on is meant.
    end_radius : (float, float), optional
        Radii about the path's first and last point, pixels (motion path
        units).  An open start may only be cut within the take's first
        visit to the first radius (its run of samples inside it), an open
        end only within its last visit to the second: the order along the
        take decides where a path that comes back to its ends, or repeats
        itself, begins and ends.  None: anywhere within ``max_cut``.

    Returns
    -------
    DenseMatch
    """
    prep = _Prepared(motion_screen, motion_arc, sketch, sketch_arc, n, smooth_rel)
    return _robust_match(prep, max_cut=max_cut, open_start=open_start, open_end=open_end, transform=transform,
                         iterations=iterations, tangent_weight=tangent_weight, max_slope=max_slope, refit=refit,
                         trim=trim, cut_tolerance=cut_tolerance, in_place_rel=in_place_rel, end_radius=end_radius)


def _transform_key(tr: Similarity | SimilarityND) -> tuple:
    """A hashable key of a similarity's parameters, bit for bit."""
    if isinstance(tr, Similarity):
        return ("s", float(tr.scale), float(tr.angle), np.asarray(tr.shift, dtype=np.float64).tobytes())
    return ("nd", float(tr.scale), np.asarray(tr.R, dtype=np.float64).tobytes(),
            np.asarray(tr.shift, dtype=np.float64).tobytes())


class _Prepared:
    """A motion path resampled at ``n`` samples and a smoothed sketch, for several alignments of the pair.

    :func:`robust_match` tries a dozen similarities on one pair and
    :func:`refine_match` a few more at its own ``n``: the resampling, the
    smoothing and the sketch's samples per count are made once, and an
    alignment asked for again with the same similarity, ends and options
    (the in-place fit's first round and the identity check, say) is
    returned from :attr:`runs` rather than computed again.
    """

    def __init__(self, motion_screen: np.ndarray, motion_arc: np.ndarray, sketch: np.ndarray, sketch_arc: np.ndarray,
                 n: int, smooth_rel: float, shared: dict | None = None):
        self.Lm = float(motion_arc[-1])
        Ls_raw = float(sketch_arc[-1])
        if not self.Lm > 0 or not Ls_raw > 0:
            raise CorrespondenceError("both paths must have length on screen to be matched")
        self.n = n
        # `shared`: the tables of both paths and the sketch's size, for several preparations of one pair
        shared = {} if shared is None else shared
        if "motion" not in shared:
            shared["motion"] = ArcTable(motion_screen, motion_arc)
        self.M, self.sM = shared["motion"].resample(n)
        self.size = float(np.linalg.norm(extent(self.M))) or self.Lm
        self.tM = _unit_tangents(self.M)
        sketch = np.asarray(sketch, dtype=np.float64)
        sketch_arc = np.asarray(sketch_arc, dtype=np.float64)
        if "sketch" not in shared:
            shared["sketch"] = ArcTable(sketch, sketch_arc)
            shared["sketch_size"] = float(np.linalg.norm(extent(sketch))) or 1.0
        self.sk = _Sketch(sketch, sketch_arc, max(4 * n, 64), smooth_rel, shared["sketch"], shared["sketch_size"])
        self.runs: dict[tuple, tuple[DenseMatch, np.ndarray, np.ndarray]] = {}


def _robust_match(prep: _Prepared, *, max_cut: float = 0.25, open_start: bool = True, open_end: bool = True,
                  transform: Similarity | None = None, iterations: int = 4, tangent_weight: float = 0.02,
                  max_slope: int = 3, refit: str = "span", trim: float = 0.05, cut_tolerance: float = 0.002,
                  in_place_rel: float = 0.02, end_radius: tuple[float, float] | None = None) -> DenseMatch:
    """:func:`robust_match` on a prepared pair (its parameters but the pair's and ``n``, ``smooth_rel``)."""
    M, sM, size, tM, sk, n, Lm = prep.M, prep.sM, prep.size, prep.tM, prep.sk, prep.n, prep.Lm
    options = (max_cut, None if end_radius is None else tuple(float(r) for r in end_radius), tangent_weight,
               max_slope, refit)

    def run(tr: Similarity, o_start: bool = open_start, o_end: bool = open_end
            ) -> tuple[DenseMatch, np.ndarray, np.ndarray]:
        key = (_transform_key(tr), bool(o_start), bool(o_end), options)
        hit = prep.runs.get(key)
        if hit is None:
            hit = prep.runs[key] = _run(tr, o_start, o_end)
        return hit

    def _run(tr: Similarity, o_start: bool, o_end: bool) -> tuple[DenseMatch, np.ndarray, np.ndarray]:
        m = int(min(max(round(n * tr.scale * sk.length / Lm), max(8, n // max_slope + 2)), max_slope * n - 2))
        S, so = sk.sample(m)
        X = tr(S)
        tX = tr.rotate(sk.tangents(m))
        frac = so / max(so[-1], 1e-300)
        start_ok = (frac <= max_cut) if o_start else (np.arange(m) == 0)
        end_ok = (frac >= 1.0 - max_cut) if o_end else (np.arange(m) == m - 1)
        if end_radius is not None:
            if o_start:
                start_ok &= first_visit(X, M[0], end_radius[0])
            if o_end:
                end_ok &= first_visit(X[::-1], M[-1], end_radius[1])[::-1]
        path, cost = slope_dp_points(M, X, tM, tX, 1.0 / (size * size), tangent_weight, start_ok, end_ok, max_slope)
        i, j = path[:, 0], path[:, 1]
        cnt = np.bincount(i, minlength=n)
        jm = np.bincount(i, weights=j.astype(float), minlength=n) / cnt
        # the ends: where the path's first / last cell lies (a closed end is the sketch's own end, not the
        # mean of the row's cells), or, open, where the sketch crosses the path's normal there
        jm[0] = (refine_end(X, M[0], M[min(n - 1, 4)] - M[0], float(j[0]), m // 10, size, allowed=start_ok)
                 if o_start else j[0])
        jm[-1] = (refine_end(X, M[-1], M[-1] - M[max(0, n - 5)], float(j[-1]), m // 10, size, allowed=end_ok)
                  if o_end else j[-1])
        jm[1:-1] = project_local(M[1:-1], X, jm[1:-1])
        jm = np.maximum.accumulate(np.clip(jm, jm[0], jm[-1]))
        s_t = np.interp(jm, np.arange(m), so)
        # residual at the (fractional) matched point
        Xm = _interp_cols(jm, np.arange(m), X)
        res = row_norms(Xm - M) / size
        if refit == "match":
            Sm = _interp_cols(jm, np.arange(m), S)
        else:  # proportional arc over the matched span of the sketch: ends held, no sliding along the path
            q = np.linspace(jm[0], jm[-1], n) / (m - 1) * sk.length
            Sm = sk.at(q)
        return DenseMatch(sM, s_t, res, tr, cost / path.shape[0]), Sm, res

    if transform is not None:
        return run(transform)[0]

    # fits that converged, by their ends: (the similarity aligned with, its match)
    fixed: dict[tuple[bool, bool], list[tuple[Similarity, DenseMatch]]] = {}

    def near_fixed(tr: Similarity, ends: tuple[bool, bool]) -> DenseMatch | None:
        # a fit that comes within a few times the convergence tolerance of one that converged goes there
        for tf, dmf in fixed.get(ends, ()):
            if (abs(np.log(tr.scale / tf.scale)) + _rotation_change(tf, tr) < _JOIN
                    and float(np.linalg.norm(tr.shift - tf.shift)) < 10 * _JOIN * size):
                return dmf
        return None

    def fit(tr: Similarity, o_start: bool, o_end: bool) -> DenseMatch | None:
        dm = None
        ends = (bool(o_start), bool(o_end))
        for _ in range(max(1, iterations)):
            try:
                dm, Sm, res = run(tr, o_start, o_end)
            except CorrespondenceError:
                break
            w = 1.0 / (1.0 + (res / 0.05) ** 2)
            # the ends are where the sketch runs long or stops short: they do not steer the fit
            if refit == "match":
                w[(sM < trim * Lm) | (sM > (1 - trim) * Lm)] = 0.0
            tr_new = _similarity_fit(Sm, M, w)
            if not (np.isfinite(tr_new.scale) and tr_new.scale > 0):
                break
            moved = abs(np.log(tr_new.scale / tr.scale)) + _rotation_change(tr, tr_new)
            if moved < 1e-4 and float(np.linalg.norm(tr_new.shift - dm.transform.shift)) < 1e-3 * size:
                # converged: the refitted similarity is within the tolerance of the one just aligned with,
                # so that alignment is the fit (aligning once more would move nothing that matters)
                fixed.setdefault(ends, []).append((dm.transform, dm))
                return dm
            tr = tr_new
            hit = near_fixed(tr, ends)
            if hit is not None:
                return hit
        if dm is not None:
            try:
                dm = run(tr, o_start, o_end)[0]
            except CorrespondenceError:
                pass
        return dm

    # starting guesses: proportional arc over the whole sketch, and over its middle (overshoot trimmed)
    starts = _starts(prep)
    best: DenseMatch | None = None
    for tr in starts:
        dm = fit(tr, open_start, open_end)
        if dm is not None and (best is None or dm.cost < best.cost):
            best = dm
    if best is None:
        raise CorrespondenceError(
            "the sketch could not be aligned with the motion path; trace the whole path once, start to end"
        )
    # the performer usually draws over the path in its own view: where the fit is ambiguous (ends that run
    # straight on), the match that leaves the take where it is wins if it fits as well; it must stay in
    # place (a spiral also fits itself turned and scaled, and a wobble hides the difference)
    in_place = fit(_identity(M.shape[1]), open_start, open_end)
    if (in_place is not None and _fits_as_well(in_place, best, cut_tolerance)
            and float(np.max(np.linalg.norm(in_place.transform(sk.P) - sk.P, axis=1))) <= in_place_rel * size):
        return in_place
    # the take exactly as drawn, its ends kept: a loose hand's wobble, landing and settling put it a few
    # times its typical residual off the path, which a trimmed, rescaled copy of it hides; a real
    # distortion misses by far more
    if open_start or open_end:
        try:
            as_drawn = run(_identity(M.shape[1]), False, False)[0]
        except CorrespondenceError:
            as_drawn = None
        if as_drawn is not None and _fits_as_well(
                as_drawn, best, max(cut_tolerance, percentile(best.residual, 95)),
                max(cut_tolerance, 2.5 * float(best.residual.max()))):
            return as_drawn
    return _prefer_uncut(best, fit, starts[0], sk.s_orig[-1], open_start, open_end, cut_tolerance)


def similarity_fit_to_lines(src: np.ndarray, dst: np.ndarray, normals: np.ndarray, weights: np.ndarray,
                            along: float = 0.05) -> Similarity:
    """The 2-D similarity taking points ``src`` onto the lines through ``dst`` with ``normals``.

    Minimises ``sum w [((T(src) − dst) · n)² + along² ‖T(src) − dst‖²]``:
    the distance to the path's tangent line at the matched point (so where
    along the path a point was matched, which a dwell or a hook shifts,
    does not pull the fit), plus a little of the plain distance so a
    straight path is still held in place along itself.  In the
    parametrisation ``T(x) = [[a, −b], [b, a]] x + t`` this is linear least
    squares.

    Parameters
    ----------
    src, dst : ndarray, shape (k, 2)
        Matched sketch and path points, pixels.
    normals : ndarray, shape (k, 2)
        Unit normals of the path at ``dst``.
    weights : ndarray, shape (k,)
    along : float
        Relative weight of the plain distance.

    Returns
    -------
    Similarity
    """
    x, y = src[:, 0], src[:, 1]
    nx, ny = normals[:, 0], normals[:, 1]
    # rows: the normal component, and (weighted by `along`) the x and y components
    A_n = np.column_stack([nx * x + ny * y, -nx * y + ny * x, nx, ny])
    b_n = nx * dst[:, 0] + ny * dst[:, 1]
    one, zero = np.ones_like(x), np.zeros_like(x)
    A_x = np.column_stack([x, -y, one, zero]) * along
    A_y = np.column_stack([y, x, zero, one]) * along
    sw = np.sqrt(np.asarray(weights, dtype=np.float64))
    A = np.vstack([A_n * sw[:, None], A_x * sw[:, None], A_y * sw[:, None]])
    b = np.concatenate([b_n * sw, dst[:, 0] * along * sw, dst[:, 1] * along * sw])
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    a, bb, tx, ty = (float(v) for v in sol)
    scale = float(np.hypot(a, bb))
    return Similarity(scale, float(np.arctan2(bb, a)), np.array([tx, ty]))


def refine_match(dm: DenseMatch, motion_screen: np.ndarray, motion_arc: np.ndarray, sketch: np.ndarray,
                 sketch_arc: np.ndarray, *, n: int, open_start: bool = True, open_end: bool = True,
                 end_radius: tuple[float, float] | None = None, rounds: int = 3, trim: float = 0.02,
                 raw: np.ndarray | None = None, in_place_tol: float = 0.002, improve: float = 0.5,
                 end_tol: float = 0.01, min_chord: float = 0.25, _prep: _Prepared | None = None) -> DenseMatch:
    """A match refitted point to point: the similarity from matched pairs, then aligned again at ``n`` samples.

    The fit rounds of :func:`robust_match` pair the path with the sketch by
    proportional arc length, which a sketch that dwells, hooks or cuts
    corners stretches unevenly; fitted to the matched points themselves
    (iterated closest points along the alignment), a take drawn over the
    path comes out in place to a fraction of a pixel.  A round is kept only
    while it clearly lowers the residual (``improve``).

    Parameters
    ----------
    dm : DenseMatch
        The match to start from.
    motion_screen, motion_arc, sketch, sketch_arc
        As for :func:`robust_match`.
    n : int
        Motion-path samples of each alignment.
    open_start, open_end, end_radius
        As for :func:`robust_match`.
    rounds : int
        Most refits.
    trim : float
        Fraction of the path's arc at each end left out of the fit.
    raw : ndarray, shape like ``sketch``, optional
        The sketch's positions before smoothing (same samples): the fit
        uses them, since smoothing cuts corners and would pull it inwards.
    improve : float
        A refit is kept only if it brings the median residual below this
        fraction of the match's (and the 95th percentile no higher).
    in_place_tol : float
        The take as drawn (no normalisation) is kept when its residual's
        median and 95th percentile are within this fraction of the path's
        size of the refitted match's.
    end_tol, min_chord : float
        The take as drawn is also kept when its first and last samples lie
        within ``end_tol`` of the path's first and last points, the path's
        ends at least ``min_chord`` apart (fractions of the path's size),
        the refitted match moves one of them further than ``end_tol`` from
        the path's, and the take's residual's median and 95th percentile
        are within ``end_tol`` of the refitted match's
        (:func:`ends_as_drawn`).

    Returns
    -------
    DenseMatch
    """
    sk = np.asarray(sketch if raw is None else raw, dtype=np.float64)
    sa = np.asarray(sketch_arc, dtype=np.float64)
    au, first = unique_sorted(sa)
    sk_cols = [np.ascontiguousarray(sk[first, c]) for c in range(sk.shape[1])]
    prep = _prep if _prep is not None and _prep.n == n else _Prepared(motion_screen, motion_arc, sketch, sketch_arc,
                                                                       n, 0.004)
    M, sM = prep.M, prep.sM

    def align(tr: Similarity | SimilarityND) -> DenseMatch:
        return _robust_match(prep, open_start=open_start, open_end=open_end, transform=tr, end_radius=end_radius)

    best = dm
    if dm.s_motion.shape[0] != n:  # the same normalisation aligned again at the finer resolution
        try:
            best = align(dm.transform)
        except CorrespondenceError:
            best = dm
    Lm = float(motion_arc[-1])

    score = _score

    for _ in range(max(0, rounds)):
        Mi = _interp_cols(best.s_motion, sM, M) if best.s_motion.shape[0] != n else M
        src = interp_columns(best.s_timing, au, sk_cols)
        w = 1.0 / (1.0 + (best.residual / 0.05) ** 2)
        w[(best.s_motion < trim * Lm) | (best.s_motion > (1 - trim) * Lm)] = 0.0
        if not np.any(w > 0):
            break
        if Mi.shape[1] == 2:
            nrm = _unit_tangents(Mi)[:, ::-1] * np.array([-1.0, 1.0])
            tr = similarity_fit_to_lines(src, Mi, nrm, w)
        else:
            tr = _similarity_fit(src, Mi, w)
        if not (np.isfinite(tr.scale) and tr.scale > 0):
            break
        try:
            cand = align(tr)
        except CorrespondenceError:
            break
        a, b = score(cand), score(best)
        # only a clearly better fit: a coarse normalisation that is plainly off (a dense path aliased at
        # the coarse resolution), not a polish that follows the noise of a wobbly sketch
        if not (a[0] < improve * b[0] and a[1] <= b[1] * (1 + 1e-6)):
            break
        best = cand
    # a take drawn over the path stays where it was drawn when that fits as well: along a straight or
    # gently curved path a shift along it costs the fit nothing, but it moves every key in time
    if isinstance(dm.transform, Similarity):
        try:
            ident = align(Similarity.identity())
        except CorrespondenceError:
            ident = None
        if ident is not None:
            a, b = score(ident), score(best)
            tol = in_place_tol
            # (a take resting on both of the path's ends, which the refit moves off one of them: the wobble)
            if (best is not ident and ends_as_drawn(sk, M, prep.size, end_tol, min_chord)
                    and not ends_as_drawn(best.transform(sk[[0, -1]]), M, prep.size, end_tol, min_chord)):
                tol = max(tol, end_tol)
            if a[0] <= b[0] + tol and a[1] <= b[1] + tol:
                best = ident
    return best


def ends_as_drawn(sketch: np.ndarray, path: np.ndarray, size: float, end_tol: float = 0.01,
                  min_chord: float = 0.25) -> bool:
    """Whether a take, as drawn, starts and ends where the path does, and so fixes its own normalisation.

    A similarity is fixed by two points.  A hand that rests on the path's
    start and end puts the take's first and last samples there to within
    its landing and settling (a few pixels), while it may wobble sideways by
    as much in between; a rotation, scale and shift that fits that wobble a
    little better must move an end off the point the pen rested on, and
    along a straight or gently curved path it slides every key in time.  So
    when both ends lie on the path's ends and a refit moves one of them off
    (this test on the refit's ends fails), the take as drawn is its own
    normalisation, unless the refit fits far better (the caller's test,
    :func:`refine_match`).  The path's ends must lie apart (``min_chord``):
    two ends at one point (a closed path) fix no rotation or scale.

    Parameters
    ----------
    sketch : ndarray, shape (l, 2)
        The take's positions (as drawn, or normalised), pixels, in order;
        only the first and the last are used.
    path : ndarray, shape (k, 2)
        The motion path on screen, pixels, from its start to its end.
    size : float
        The path's size (diagonal of its extent), pixels.
    end_tol : float
        Largest distance of each of the take's ends from the path's, fraction of ``size``.
    min_chord : float
        Smallest distance between the path's two ends, fraction of ``size``.

    Returns
    -------
    bool
    """
    size = max(float(size), 1e-300)
    if np.shape(sketch)[0] < 2 or np.shape(path)[0] < 2:
        return False
    if float(np.linalg.norm(path[-1] - path[0])) < min_chord * size:
        return False
    return (float(np.linalg.norm(sketch[0] - path[0])) <= end_tol * size
            and float(np.linalg.norm(sketch[-1] - path[-1])) <= end_tol * size)


def _score(d: DenseMatch) -> tuple[float, float]:
    """Median and 95th percentile of a match's residual (how :func:`refine_match` compares matches)."""
    return median(d.residual), percentile(d.residual, 95)


def match_and_refine(motion_screen: np.ndarray, motion_arc: np.ndarray, sketch: np.ndarray, sketch_arc: np.ndarray,
                     *, n: int, n_detail: int, open_start: bool = True, open_end: bool = True,
                     end_radius: tuple[float, float] | None = None, raw: np.ndarray | None = None,
                     in_place_tol: float = 0.002, as_drawn_p95: float = 0.004) -> DenseMatch:
    """:func:`robust_match` at ``n`` samples, then :func:`refine_match` at ``n_detail``; sooner for a take drawn over the path.

    :func:`refine_match` ends by taking the take as drawn (the identity,
    aligned at ``n_detail``) whenever its residual's median and 95th
    percentile are within ``in_place_tol`` of the refined match's; a
    residual within ``in_place_tol`` of zero is within it of any match's.
    So that alignment comes first, and when it lies on the path (median
    within ``in_place_tol``, 95th percentile within ``as_drawn_p95``, both
    fractions of the path's size) it is the result, and the search for a
    normalisation is skipped: with ``as_drawn_p95 <= in_place_tol`` the
    search could not change the result, except fail where neither of its
    starting guesses can be aligned within the slope limit (and a take that
    lies on the path as drawn is better matched as drawn than by the
    contour method :func:`retime.correspondence.auto_correspondence` falls
    back to then); above it, a normalisation that beats
    the take as drawn by more than ``in_place_tol`` at the 95th percentile
    of a residual that small is given up (the 105 distortion cases, the
    fidelity takes and the other inputs of ``check_auto_identical`` come
    out the same at 0.004).  Otherwise both run as before, sharing the
    alignments at ``n_detail``.

    Parameters
    ----------
    motion_screen, motion_arc, sketch, sketch_arc, open_start, open_end, end_radius
        As for :func:`robust_match` (2-D points: the screen).
    n, n_detail : int
        Motion-path samples of the search and of the refined match.
    raw, in_place_tol
        As for :func:`refine_match`.
    as_drawn_p95 : float
        Largest 95th percentile of the take-as-drawn residual that ends the
        search, fraction of the path's size.

    Returns
    -------
    DenseMatch

    Raises
    ------
    CorrespondenceError
        As :func:`robust_match`.
    """
    kw = dict(open_start=open_start, open_end=open_end, end_radius=end_radius)
    shared: dict = {}
    detail = _Prepared(motion_screen, motion_arc, sketch, sketch_arc, n_detail, 0.004, shared)
    if np.shape(motion_screen)[1] == 2:
        try:
            ident = _robust_match(detail, transform=Similarity.identity(), **kw)
        except CorrespondenceError:
            ident = None
        if ident is not None:
            a = _score(ident)
            if a[0] <= in_place_tol and a[1] <= as_drawn_p95:
                return ident
    coarse = detail if n_detail == n else _Prepared(motion_screen, motion_arc, sketch, sketch_arc, n, 0.004, shared)
    dm = _robust_match(coarse, **kw)
    return refine_match(dm, motion_screen, motion_arc, sketch, sketch_arc, n=n_detail, raw=raw,
                        in_place_tol=in_place_tol, _prep=detail, **kw)


def _starts(prep: _Prepared) -> list[Similarity | SimilarityND]:
    """:func:`robust_match`'s starting guesses: proportional arc over the whole sketch, and over its middle."""
    sk, n, M = prep.sk, prep.n, prep.M
    return [_similarity_fit(sk.at(np.linspace(lo, hi, n) * sk.length), M) for lo, hi in ((0.0, 1.0), (0.07, 0.93))]


def _fits_as_well(dm: DenseMatch, ref: DenseMatch, tolerance: float, tolerance_max: float | None = None) -> bool:
    """Whether ``dm``'s residual is within ``tolerance`` of ``ref``'s at its 95th percentile and at its worst.

    ``tolerance_max``, when given, is the margin at the worst residual instead.
    """
    tol_max = tolerance if tolerance_max is None else tolerance_max
    return (percentile(dm.residual, 95) <= percentile(ref.residual, 95) + tolerance
            and float(dm.residual.max()) <= float(ref.residual.max()) + tol_max)


def _prefer_uncut(best: DenseMatch, fit: Callable[[Similarity, bool, bool], DenseMatch | None], whole: Similarity,
                  length: float, open_start: bool, open_end: bool, tolerance: float) -> DenseMatch:
    """Keep the take's ends unless cutting them makes the fit visibly better.

    Open ends are ambiguous where the path ends straight: a copy of the path
    scaled up about a corner and trimmed at both ends lies on the path as
    well as the take itself does, at a lower alignment cost, since the
    tangent term at a sharp corner or reversal depends on where the samples
    fall.  So for every end the best open match cuts, the match with that
    end (and with both, when both are cut) held to the take's end is fitted
    from the whole-sketch guess, and the one holding most ends is taken if
    its residual is, at its 95th percentile and at its worst, within
    ``tolerance`` (fraction of the path's size) of the cut match's: real
    overshoot left on has to be squeezed into the path's ends and misses
    them by several times that.  Each end is tried on its own first; both
    are held only when each may be.

    Parameters
    ----------
    best : DenseMatch
        The best match with the requested open ends.
    fit : callable
        ``fit(transform, open_start, open_end) -> DenseMatch or None``, the
        iterated alignment of :func:`robust_match`.
    whole : Similarity
        The proportional-arc guess over the whole sketch.
    length : float
        The sketch's arc length (``s_timing`` units).
    open_start, open_end : bool
        The ends the caller allowed to be cut.
    tolerance : float
        Residual margin, fraction of the path's size.

    Returns
    -------
    DenseMatch
    """
    cut_start = open_start and best.s_timing[0] > 1e-9 * length
    cut_end = open_end and best.s_timing[-1] < (1.0 - 1e-9) * length

    def held(o_s: bool, o_e: bool) -> DenseMatch | None:
        dm = fit(whole, o_s, o_e)
        return dm if dm is not None and _fits_as_well(dm, best, tolerance) else None

    # one end held at a time; both only when each may be held on its own
    kept = [dm for dm in (held(False, open_end) if cut_start else None,
                          held(open_start, False) if cut_end else None) if dm is not None]
    if len(kept) == 2:
        both = held(False, False)
        if both is not None:
            return both
    if kept:
        return min(kept, key=lambda dm: percentile(dm.residual, 95))
    return best

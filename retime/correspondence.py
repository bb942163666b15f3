"""Correspondence between a motion path and a timing path.

A correspondence is an ordered list of :class:`Pair` (a motion-path sample
matched to a timing-path sample), the two ends always included, strictly
increasing on both paths.  Its first and last pairs are the ends of the
match on the take: a method may put them inside the take, cutting off
overshoot.

Methods (:data:`METHODS`):

``minmax``
    the paper's default (§3.3.1): x/y turning points paired in sequence;
``curvature``
    bend-angle features (§3.3.2) paired in sequence;
``contour``
    the paper's contour matching (§3.3.3): ends aligned by a similarity,
    both paths resampled by arc length, the dynamic program of
    :mod:`retime.contour`;
``hybrid``
    min-max and curvature features of both paths paired through the
    contour match instead of one to one;
``auto``
    :mod:`retime.robust`: Procrustes normalisation refined with the match,
    slope-constrained alignment, open ends on the sketch, a confidence for
    every pair.  The default.

Every method can be run around *pinned* pairs (``pins``): the paths are
cut at the pins and each piece is matched on its own (:mod:`retime.editing`).
"""

from __future__ import annotations

import math

from dataclasses import dataclass
from typing import Callable

import numpy as np

from retime.contour import (Similarity, align_endpoints, contour_dp, index_at_arc, mean_match, resample_by_arc,
                            row_norms)
from retime.errors import CorrespondenceError
from retime.features import FeatureKind, Features, curvature_features, merge_features, minmax_features
from retime.pairs import Correspondence, Pair, assemble_pairs, dense_pairs, pair_features, residual_confidence
from retime.paths import MotionPath, TimingPath
from retime.quantiles import median

DEFAULT_METHOD = "auto"


def feature_gap(motion: MotionPath, fraction: float = 0.03, minimum_px: float = 4.0) -> float:
    """Default minimum feature separation ``u`` in pixels: a fraction of the path's size on screen.

    Scaling with the projected path keeps results the same under zoom.
    """
    return max(minimum_px, fraction * motion.size)


def _feature_correspondence(
    motion: MotionPath, timing: TimingPath, fm: Features, fp: Features, method: str, max_shift: float = 0.25
) -> Correspondence:
    rel_m = motion.arc[fm.index] / motion.arc[-1] if len(fm) else np.zeros(0)
    rel_p = timing.arc[fp.index] / timing.arc[-1] if len(fp) else np.zeros(0)
    matches = pair_features(fm, fp, rel_m, rel_p, max_shift)
    inner = [Pair(int(fm.index[i]), int(fp.index[j]), int(fm.kind[i]), conf) for i, j, conf in matches]
    pairs = assemble_pairs(
        motion, timing, inner, Pair(0, 0, FeatureKind.START), Pair(len(motion.t) - 1, len(timing.t) - 1, FeatureKind.END)
    )
    notes = []
    if len(fm) != len(fp):
        notes.append(
            f"{method}: {len(fm)} features on the motion path and {len(fp)} on the performance; "
            f"{len(matches)} paired by kind and position — check the picture"
        )
    conf = float(np.mean([p.confidence for p in pairs[1:-1]])) if len(pairs) > 2 else (1.0 if len(fm) == len(fp) else 0.5)
    corr = Correspondence(pairs, method, fm, fp, notes, confidence=conf)
    corr.validate(len(motion.t), len(timing.t))
    return corr


def _resample_count(motion: MotionPath, limit: int = 600) -> int:
    return min(max(len(motion.t) // 4, 64), limit)


# --------------------------------------------------------------------------- methods
def minmax_correspondence(motion: MotionPath, timing: TimingPath, u: float | None = None, **_: object) -> Correspondence:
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
    return _feature_correspondence(motion, timing, fm, fp, "minmax")


def curvature_correspondence(
    motion: MotionPath, timing: TimingPath, u: float | None = None, *, d_rel: float = 0.04,
    theta_h: float = np.deg2rad(135.0), **_: object,
) -> Correspondence:
    """Curvature features (§3.3.2) on both paths, paired in sequence.

    Parameters
    ----------
    d_rel : float
        Neighbour arc distance ``theta_d`` as a fraction of each path's own
        size (so a sketch drawn at another scale finds the same corners).
    theta_h : float
        Bend angle threshold, radians.
    """
    fm = curvature_features(motion.screen, motion.arc, d_rel=d_rel, theta_h=theta_h)
    fp = curvature_features(timing.smooth, timing.arc, d_rel=d_rel, theta_h=theta_h)
    return _feature_correspondence(motion, timing, fm, fp, "curvature")


def _contour_dense(motion: MotionPath, timing: TimingPath, n: int | None = None):
    """The paper's contour match: (s_motion, s_timing, residual fraction, transform)."""
    n = n or _resample_count(motion)
    M, sM = resample_by_arc(motion.screen, motion.arc, n)
    tr = align_endpoints(timing.smooth, motion.screen)
    m = int(np.clip(round(n * tr.scale * timing.arc[-1] / motion.arc[-1]), 16, 4 * n))
    S, sS = resample_by_arc(timing.smooth, timing.arc, m)
    X = tr(S)
    path, _ = contour_dp(M, X)
    jm = mean_match(path, n)
    s_t = np.interp(jm, np.arange(m), sS)
    Xm = np.column_stack([np.interp(jm, np.arange(m), X[:, 0]), np.interp(jm, np.arange(m), X[:, 1])])
    res = np.linalg.norm(Xm - M, axis=1) / max(motion.size, 1e-300)
    return sM, s_t, res, tr


def contour_correspondence(motion: MotionPath, timing: TimingPath, u: float | None = None, *,
                           n_pairs: int = 48, **_: object) -> Correspondence:
    """The paper's contour matching (§3.3.3): endpoints aligned, arc-length resampled, dynamic program."""
    sM, s_t, res, tr = _contour_dense(motion, timing)
    conf = residual_confidence(res)
    inner, _, _ = dense_pairs(motion, timing, sM, s_t, conf, n_pairs)
    start = Pair(0, 0, FeatureKind.START, float(conf[0]))
    end = Pair(len(motion.t) - 1, len(timing.t) - 1, FeatureKind.END, float(conf[-1]))
    pairs = assemble_pairs(motion, timing, inner, start, end)
    corr = Correspondence(pairs, "contour", transform=tr, confidence=median(conf))
    corr.validate(len(motion.t), len(timing.t))
    return corr


def hybrid_correspondence(motion: MotionPath, timing: TimingPath, u: float | None = None, *,
                          window: float = 0.06, **_: object) -> Correspondence:
    """Min-max and curvature features of both paths, paired through the contour match.

    The sketch is put onto the path by the contour method's endpoint
    alignment, so its min-max features are found in the path's orientation;
    each motion feature is predicted on the sketch by the contour match and
    paired, in order, with the nearest sketch feature of its kind within
    ``window`` (relative arc); a feature left without a partner is placed
    by the contour match alone, at lower confidence.
    """
    if u is None:
        u = feature_gap(motion)
    sM, s_t, res, tr = _contour_dense(motion, timing)
    aligned = tr(timing.smooth)
    fm = merge_features(minmax_features(motion.screen, motion.arc, u), curvature_features(motion.screen, motion.arc))
    fp = merge_features(minmax_features(aligned, timing.arc, u), curvature_features(timing.smooth, timing.arc))
    Lt = float(timing.arc[-1])
    pred = np.interp(motion.arc[fm.index], sM, s_t) / Lt if len(fm) else np.zeros(0)
    rel_p = timing.arc[fp.index] / Lt if len(fp) else np.zeros(0)
    matches = pair_features(fm, fp, pred, rel_p, window)
    conf_dp = residual_confidence(res)
    paired = {i for i, _, _ in matches}
    inner = [Pair(int(fm.index[i]), int(fp.index[j]), int(fm.kind[i]), float(c)) for i, j, c in matches]
    hold = motion.hold_mask()
    for i in range(len(fm)):
        if i in paired or hold[fm.index[i]]:
            continue
        tj = int(index_at_arc(timing.arc, np.array([pred[i] * Lt]))[0])
        c = 0.5 * float(np.interp(motion.arc[fm.index[i]], sM, conf_dp))
        inner.append(Pair(int(fm.index[i]), tj, int(fm.kind[i]), c))
    if not inner:  # no features at all (a straight stroke): the contour match places a few points
        inner, _, _ = dense_pairs(motion, timing, sM, s_t, conf_dp, 8)
    start = Pair(0, 0, FeatureKind.START)
    end = Pair(len(motion.t) - 1, len(timing.t) - 1, FeatureKind.END)
    pairs = assemble_pairs(motion, timing, inner, start, end)
    notes = []
    if len(matches) < len(fm):
        notes.append(f"hybrid: {len(fm) - len(matches)} of {len(fm)} motion features had no partner on the "
                     "performance and were placed by the contour match")
    corr = Correspondence(pairs, "hybrid", fm, fp, notes, transform=tr,
                          confidence=float(np.mean([p.confidence for p in pairs])))
    corr.validate(len(motion.t), len(timing.t))
    return corr


def auto_correspondence(
    motion: MotionPath,
    timing: TimingPath,
    u: float | None = None,
    *,
    open_start: bool = True,
    open_end: bool = True,
    transform: Similarity | None = None,
    n_pairs: int | None = None,
    max_gap: float = 0.08,
    snap_window: float = 0.03,
    samples_per_feature: int = 8,
    detail_limit: int = 4000,
    **_: object,
) -> Correspondence:
    """The robust default (:mod:`retime.robust`): similarity-normalised, slope-constrained, open-ended.

    Parameters
    ----------
    open_start, open_end : bool
        Let the match begin / end inside the take, cutting overshoot off.
    transform : Similarity, optional
        A fixed sketch normalisation (used when matching between pins).
    n_pairs : int, optional
        Interior pairs spread evenly along the motion path, besides its
        features (min-max and curvature: where keys usually are).
    max_gap : float
        Pairs are added wherever two successive ones lie further apart than
        this fraction of the path's arc length.
    snap_window : float
        A sharp turning point of the motion path (a min-max feature at a
        corner, a bounce or a reversal) is moved onto the aligned sketch's
        own turning point of the same kind when the alignment puts it within
        this fraction of the sketch's arc of one: there the pen is slow, so
        its turning point is more precise than the nearest point.  Gentle
        extremes are left to the alignment (on a wobbly sketch they move).
        0 turns snapping off.
    samples_per_feature : int
        Motion-path samples of the final alignment per feature of the path
        (min-max and curvature), when that is more than the coarse
        alignment's; at most ``detail_limit``.
    detail_limit : int
        Most samples of the final alignment.

    Notes
    -----
    Falls back to the contour method, with a note, if the sketch cannot be
    aligned within the slope limit.  Without ``transform``, the search and
    the refined match run through :func:`retime.robust.match_and_refine`,
    which takes a take that lies on the path as drawn without searching.
    """
    from retime.robust import match_and_refine, robust_match

    notes: list[str] = []
    n = _resample_count(motion, 400)
    if u is None:
        u = feature_gap(motion)
    # the path's own features, once per path (the studio matches every take against one path)
    u = float(u)
    mm = motion.derived(("minmax", u), lambda: minmax_features(motion.screen, motion.arc, u))
    cv = motion.derived(("curvature",), lambda: curvature_features(motion.screen, motion.arc,
                                                                    0.04 * max(motion.size, 1e-12)))  # (its default)
    feats = merge_features(mm, cv)
    radii = motion.derived(("end_radii", u), lambda: end_radii(motion, feats))
    # resolution that scales with the path's detail: a dense path (hundreds of bounces or keys) is
    # aligned once more at several samples per feature, with the normalisation found at the coarse one
    n_detail = int(max(n, min(detail_limit, samples_per_feature * (len(feats) + 1))))
    try:
        if transform is None:
            dm = match_and_refine(motion.screen, motion.arc, timing.smooth, timing.arc, n=n, n_detail=n_detail,
                                  open_start=open_start, open_end=open_end, end_radius=radii, raw=timing.screen)
        else:
            dm = robust_match(motion.screen, motion.arc, timing.smooth, timing.arc, n=n, open_start=open_start,
                              open_end=open_end, transform=transform, end_radius=radii)
    except CorrespondenceError as exc:
        corr = contour_correspondence(motion, timing, u)
        corr.method = "auto"
        corr.notes.append(f"auto: {exc}; fell back to contour matching")
        corr.confidence = min(corr.confidence, 0.3)
        return corr
    conf = residual_confidence(dm.residual)
    inner, start, end = dense_pairs(motion, timing, dm.s_motion, dm.s_timing, conf, n_pairs, feats.index,
                                     max_gap)
    if snap_window > 0:
        inner = _snap_to_features(motion, timing, dm, feats, inner, u, snap_window, mm=mm, cv=cv)
    n_t = len(timing.t)
    # a match must keep most of the take: otherwise use the whole take
    if not (timing.t[end.timing] - timing.t[start.timing] >= 0.5 * timing.duration) or end.timing <= start.timing:
        notes.append("auto: the match covered too little of the performance; used the whole take")
        start, end = Pair(0, 0, FeatureKind.START, start.confidence), Pair(len(motion.t) - 1, n_t - 1, FeatureKind.END, end.confidence)
    cut0, cut1 = timing.t[start.timing], timing.duration - timing.t[end.timing]
    if cut0 > 0 or cut1 > 0:
        notes.append(f"auto: {cut0:.3f} s cut off the start of the take and {cut1:.3f} s off its end (overshoot)")
    pairs = assemble_pairs(motion, timing, inner, start, end)
    tr = dm.transform
    rot = np.degrees(tr.angle)
    c = median(conf)
    if c < 0.5:
        notes.append(f"auto: the performance lies far from the path after alignment (confidence {c:.2f}); check the picture")
    notes.append(f"auto: sketch normalised by rotation {rot:+.1f} deg, scale {tr.scale:.3f}")
    corr = Correspondence(pairs, "auto", notes=notes, transform=tr, confidence=c, dense=(dm.s_motion, dm.s_timing))
    corr.validate(len(motion.t), n_t)
    return corr


def end_radii(motion: MotionPath, feats: Features, lo: float = 0.01, hi: float = 0.1,
              min_features: int = 16) -> tuple[float, float] | None:
    """Radii about the path's ends within which the take's ends are looked for, pixels.

    Half the distance from each end to the nearest point of the path past
    its first (before its last) feature, between ``lo`` and ``hi`` of the
    path's size: a path whose shape repeats (a long run of bounces) gets a
    small radius, so the take's first visit there is one repetition, not
    ten.
    None (no restriction) for a path of fewer than ``min_features``
    features, whose open ends the alignment settles well on its own.
    """
    size = max(motion.size, 1e-300)
    P = motion.screen
    idx = feats.index[(feats.index > 0) & (feats.index < len(P) - 1)] if len(feats) else np.zeros(0, dtype=int)
    if idx.size < min_features:
        return None  # a path of few features: the alignment's own open ends (see robust_match)
    out = []
    for end, pick in ((0, 0), (len(P) - 1, -1)):
        # half the way to the nearest part of the path beyond its first (last) feature: the neighbouring
        # repetition, not the feature itself (a bounce's top is far above its floor, the next bounce near)
        f = int(idx[pick])
        rest = P[f:] if pick == 0 else P[: f + 1]
        if P.shape[1] == 2:  # the nearest squared distance, then its root: the same value, one root
            dx, dy = rest[:, 0] - P[end, 0], rest[:, 1] - P[end, 1]
            d = 0.5 * math.sqrt(float(np.min(dx * dx + dy * dy)))
        else:
            d = 0.5 * float(np.min(row_norms(rest - P[end])))
        out.append(min(max(d, lo * size), hi * size))  # (np.clip of a non-negative distance, without its overhead)
    return out[0], out[1]


def _snap_to_features(motion, timing, dm, feats: Features, inner: list[Pair], u: float, window: float, *,
                      mm: Features | None = None, cv: Features | None = None) -> list[Pair]:
    """Move pairs at motion features onto the matching features of the aligned sketch (hybrid-style).

    ``mm`` and ``cv`` are the motion path's min-max features (gap ``u``) and
    curvature features when the caller has them already; computed here
    otherwise.
    """
    if not len(feats) or window <= 0:
        return inner
    # only sharp turning points (a min-max feature at a corner or a reversal): there the pen is slow and the
    # sketch's own turning point is precise; a gentle extreme of a wobbly sketch is not
    if mm is None:
        mm = minmax_features(motion.screen, motion.arc, u)
    if cv is None:
        cv = curvature_features(motion.screen, motion.arc)
    if not len(mm) or not len(cv):
        return inner
    L = float(motion.arc[-1])
    near = np.min(np.abs(motion.arc[mm.index][:, None] - motion.arc[cv.index][None, :]), axis=1) <= 0.01 * L
    feats = Features(mm.index[near], mm.kind[near])
    if not len(feats):
        return inner
    aligned = dm.transform(timing.smooth)
    fp = minmax_features(aligned, timing.arc, u)  # aligned sketch is in motion-path pixels
    if not len(fp):
        return inner
    Lt = float(timing.arc[-1])
    pred = np.interp(motion.arc[feats.index], dm.s_motion, dm.s_timing) / Lt
    rel_p = timing.arc[fp.index] / Lt
    matches = pair_features(feats, fp, pred, rel_p, window)
    by_motion = {p.motion: k for k, p in enumerate(inner)}
    out = list(inner)
    f_index, f_kind, p_index = feats.index.tolist(), feats.kind.tolist(), fp.index.tolist()  # (Python ints)
    for i, j, c in matches:
        mi, tj = f_index[i], p_index[j]
        k = by_motion.get(mi)
        if k is None:
            continue
        out[k] = Pair(mi, tj, f_kind[i], out[k].confidence)
    return out


def _auto_piece_options(motion: MotionPath, piece: MotionPath, whole: Correspondence) -> dict:
    """How ``auto`` matches a piece between pins: ends closed, the whole take's normalisation, gaps as on the whole."""
    return dict(open_start=False, open_end=False, transform=whole.transform,
                max_gap=min(1.0, 0.08 * motion.arc[-1] / max(piece.arc[-1], 1e-300)))


@dataclass(frozen=True)
class Method:
    """One correspondence method: everything the CLI, the studio and the docs say about it.

    Adding a method is one entry of :data:`METHOD_TABLE`; ``perftime retime
    --method``, ``perftime studio --method``, the studio's method cycle and
    the help texts are made from it.

    Attributes
    ----------
    name : str
        What ``--method`` takes.
    match : callable
        ``(motion, timing, u, **options) -> Correspondence``; ``u`` is the
        minimum feature separation in pixels (None: :func:`feature_gap`).
    help : str
        One line for help texts (what it matches, where in the paper).
    piece_options : callable or None
        When set, the method normalises the sketch onto the path: around
        pins the whole take is matched first and each piece between pins is
        matched with ``piece_options(motion, piece, whole)`` as options
        (the whole take's transform).  None: each piece is matched on its own.
    follows_keys : bool
        The keys' times are read where the pen passed each key's point
        (:func:`retime.anchors.follow_anchors`) and the ends where the pen
        leaves and comes to rest, under the method's normalisation; False:
        the arc-length mapping between features times them (the paper's way).
    """

    name: str
    match: Callable[..., Correspondence]
    help: str
    piece_options: Callable[[MotionPath, MotionPath, Correspondence], dict] | None = None
    follows_keys: bool = False


#: every correspondence method, in the order they are offered
METHOD_TABLE: dict[str, Method] = {m.name: m for m in (
    Method("minmax", minmax_correspondence, "x/y turning points, Terra & Metoyer §3.3.1"),
    Method("curvature", curvature_correspondence, "sharp bends, §3.3.2"),
    Method("contour", contour_correspondence, "sample-to-sample dynamic program with the ends aligned, §3.3.3"),
    Method("hybrid", hybrid_correspondence, "min-max and curvature features paired through the contour match"),
    Method("auto", auto_correspondence, "robust to a rotated, scaled, wobbly sketch that starts early or runs long; "
           "cuts the overshoot off", piece_options=_auto_piece_options, follows_keys=True),
)}
#: the method names, as ``--method`` takes them
METHODS: tuple[str, ...] = tuple(METHOD_TABLE)


def method_info(name: str) -> Method:
    """The registry entry of method ``name``.

    Raises
    ------
    CorrespondenceError
        ``name`` is not a method of :data:`METHOD_TABLE`.
    """
    try:
        return METHOD_TABLE[name]
    except KeyError:
        raise CorrespondenceError(
            f"unknown correspondence method {name!r}; expected one of {', '.join(METHODS)}"
        ) from None


def follows_keys(name: str) -> bool:
    """:attr:`Method.follows_keys` of method ``name`` (False for a name outside the table, e.g. ``match3d``)."""
    m = METHOD_TABLE.get(name)
    return m is not None and m.follows_keys


def method_names() -> tuple[str, ...]:
    """The method names as help texts list them: the default first, then the table's order."""
    return (DEFAULT_METHOD,) + tuple(n for n in METHODS if n != DEFAULT_METHOD)


def methods_help() -> str:
    """``name (help line)`` of every method, the default first, comma separated (for ``--method`` help texts)."""
    return ", ".join(f"{n} ({METHOD_TABLE[n].help})" for n in method_names())


# --------------------------------------------------------------------------- pieces between pins
def sub_motion(motion: MotionPath, i0: int, i1: int) -> MotionPath:
    """Samples ``i0..i1`` (inclusive) of a motion path, arc from 0."""
    sl = slice(i0, i1 + 1)
    return MotionPath(motion.t[sl], motion.world[sl], motion.screen[sl], motion.arc[sl] - motion.arc[i0], motion.view)


def sub_timing(timing: TimingPath, j0: int, j1: int) -> TimingPath:
    """Samples ``j0..j1`` (inclusive) of a timing path, arc from 0 (times kept)."""
    sl = slice(j0, j1 + 1)
    return TimingPath(timing.t[sl], timing.screen[sl], timing.smooth[sl], timing.arc[sl] - timing.arc[j0], timing.t_offset)


def _check_pins(pins: list[tuple[int, int]], n_m: int, n_t: int) -> list[tuple[int, int]]:
    out = sorted((int(a), int(b)) for a, b in pins)
    for a, b in out:
        if not (0 <= a < n_m and 0 <= b < n_t):
            raise CorrespondenceError(
                f"pin (motion sample {a}, performance sample {b}) lies outside the paths "
                f"({n_m} and {n_t} samples)"
            )
    for (a0, b0), (a1, b1) in zip(out[:-1], out[1:]):
        if not (a1 > a0 and b1 > b0):
            raise CorrespondenceError(
                f"pins (motion {a0}, performance {b0}) and (motion {a1}, performance {b1}) cross or coincide; "
                "pinned correspondences must follow both paths in the same order"
            )
    return out


def correspond_pinned(
    method: str,
    motion: MotionPath,
    timing: TimingPath,
    pins: list[tuple[int, int]],
    u: float | None = None,
) -> Correspondence:
    """A correspondence that passes through ``pins``; the rest is matched piece by piece between them.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    pins : list of (int, int)
        (motion sample, timing sample) pairs, in the same order on both
        paths.  A pin on the motion path's first or last sample fixes that
        end of the match on the take.
    u : float, optional
        Minimum feature separation, pixels.

    Returns
    -------
    Correspondence
        Pinned pairs flagged ``pinned``; pairs between them recomputed.
    """
    info = method_info(method)
    fn = info.match
    n_m, n_t = len(motion.t), len(timing.t)
    pins = _check_pins(pins, n_m, n_t)
    for i0, i1 in motion.holds():
        for a, _b in pins:
            if i0 <= a <= i1 and 0 < a < n_m - 1:
                raise CorrespondenceError(
                    f"a pin at animation time {motion.t[a]:.4g} s falls in a hold (the target stands still from "
                    f"{motion.t[i0]:.4g} to {motion.t[i1]:.4g} s), which is matched to the performer's pause by "
                    "itself; pin a time just before or after it"
                )
    if not pins:
        return fn(motion, timing, u)
    if u is None:
        u = feature_gap(motion)
    whole = fn(motion, timing, u) if info.piece_options is not None else None
    tr = whole.transform if whole is not None else None
    start_pin = pins[0] if pins[0][0] == 0 else None
    end_pin = pins[-1] if pins[-1][0] == n_m - 1 else None
    inner_pins = [p for p in pins if 0 < p[0] < n_m - 1]
    if start_pin is None and whole is not None:
        s0 = whole.pairs[0].timing
        start_pin_t = s0 if not inner_pins or s0 < inner_pins[0][1] else 0
    else:
        start_pin_t = start_pin[1] if start_pin else 0
    if end_pin is None and whole is not None:
        e0 = whole.pairs[-1].timing
        end_pin_t = e0 if not inner_pins or e0 > inner_pins[-1][1] else n_t - 1
    else:
        end_pin_t = end_pin[1] if end_pin else n_t - 1
    knots = [(0, start_pin_t, start_pin is not None)] + [(a, b, True) for a, b in inner_pins] + [
        (n_m - 1, end_pin_t, end_pin is not None)
    ]
    if any(k1[1] <= k0[1] for k0, k1 in zip(knots[:-1], knots[1:])):
        raise CorrespondenceError("the pins leave no room for the ends of the match on the performance")
    pairs: list[Pair] = []
    notes: list[str] = []
    for si, ((a0, b0, p0), (a1, b1, p1)) in enumerate(zip(knots[:-1], knots[1:])):
        pairs.append(Pair(a0, b0, FeatureKind.USER if p0 else FeatureKind.START, 1.0, p0))
        if a1 - a0 < 3 or b1 - b0 < 3:
            continue
        sm, stp = sub_motion(motion, a0, a1), sub_timing(timing, b0, b1)
        if not (sm.arc[-1] > 1e-9 * max(motion.size, 1e-300) and stp.arc[-1] > 0):
            continue
        kw: dict = info.piece_options(motion, sm, whole) if whole is not None else {}
        try:
            seg = fn(sm, stp, u, **kw)
        except CorrespondenceError as exc:
            notes.append(f"piece {si} between pins: {exc}")
            continue
        for p in seg.pairs[1:-1]:
            pairs.append(Pair(p.motion + a0, p.timing + b0, p.kind, p.confidence, False))
    a1, b1, p1 = knots[-1]
    pairs.append(Pair(a1, b1, FeatureKind.USER if p1 else FeatureKind.END, 1.0, p1))
    # enforce strict order (a piece's own ends coincide with the knots)
    clean = [pairs[0]]
    for p in pairs[1:]:
        if p.motion > clean[-1].motion and p.timing > clean[-1].timing:
            clean.append(p)
        elif p.pinned or p is pairs[-1]:
            while clean and not (p.motion > clean[-1].motion and p.timing > clean[-1].timing):
                if clean[-1].pinned or len(clean) == 1:
                    raise CorrespondenceError("pinned correspondences conflict with the ends of the match")
                clean.pop()
            clean.append(p)
    corr = Correspondence(clean, method, notes=notes + (whole.notes if whole else []), transform=tr,
                          confidence=whole.confidence if whole else 1.0)
    corr.validate(n_m, n_t)
    return corr


def correspond(
    method: str,
    motion: MotionPath,
    timing: TimingPath,
    u: float | None = None,
    pins: list[tuple[int, int]] | None = None,
) -> Correspondence:
    """Match ``timing`` to ``motion`` with ``method`` (see :data:`METHODS`).

    Parameters
    ----------
    method : str
    motion : MotionPath
    timing : TimingPath
    u : float, optional
        Minimum feature separation, pixels (default :func:`feature_gap`).
    pins : list of (int, int), optional
        (motion sample, timing sample) pairs the result must pass through.

    Returns
    -------
    Correspondence

    Raises
    ------
    CorrespondenceError
        Unknown method, or pins out of order.
    """
    fn = method_info(method).match
    if pins:
        return correspond_pinned(method, motion, timing, list(pins), u)
    return fn(motion, timing, u)

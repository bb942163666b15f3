"""3-D performances: a take with depth, either flattened into a sketch or matched against the world path.

A 3-D take comes from a device that tracks a point in space, such as the
webcam wand in ``mode=3d``: positions ``(x, y, z)`` in metres in the
camera's frame, OpenCV convention (x to the right of the image, y down,
z forward, away from the camera, so the performer stands at z > 0).  Its
frame has nothing to do with the scene: the performer stands somewhere in
front of the camera, waving the wand at whatever scale they like.  Two ways
of using it (:data:`TAKE3D_MODES`):

``project``
    Flatten the take into a 2-D sketch and retime it like one
    (:func:`plane_projection`): orthographic projection onto the take's
    best-fitting plane (principal components), placed over the motion path
    in viewport pixels.  The correspondence method's similarity
    normalisation (``auto``) takes care of the rotation in the plane and of
    any remaining scale.
``match3d``
    Match the take to the target's *world* path directly
    (:func:`match3d_correspondence`): a 3-D similarity (rotation in SO(3),
    uniform scale, translation; never a reflection), both paths resampled
    by 3-D arc length and aligned by the slope-constrained dynamic program
    of :mod:`retime.robust`, which works in any dimension.  The anchors
    between matched points then follow 3-D arc length on both paths, so a
    path that folds in depth (invisible in the view) is timed right.
``ignore``
    Use x, y only, as a 2-D performance in viewport pixels (what perftime
    did before it knew about depth).
``auto``
    ``match3d`` when (nearly) every sample has a finite z, else ``ignore``.

Mirroring
---------
The camera that watches the performer faces them, so its image is the
mirror image of what the performer sees: when the performer moves the wand
to *their* right, it moves to the image's left (−x).  A sketch is "not
mirrored" when it is the path as the performer drew it, looking at the
screen, which stands behind or beside the camera and faces them as the
camera does.  The performer's frame is therefore (right, down, forward) =
(−x, +y, −z) of the camera: a proper rotation of it (180° about the
camera's y axis), not a reflection, so the sketch keeps the take's
handedness.  :func:`plane_projection` looks at the take's plane from the
performer's side (the normal is turned to point along −z, away from the
performer towards the camera and screen) and takes the in-plane axes
closest to the performer's right and down: a take drawn in a plane facing
the camera becomes ``(u, v) = (−x, y)`` up to scale and shift.  ``match3d``
needs no such choice (a rotation in SO(3) is free), but it also excludes
reflections, so a mirrored take of a path that is not mirror-symmetric does
not fit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from retime.contour import SimilarityND
from retime.errors import CorrespondenceError, PerformanceError
from retime.paths import MotionPath, TimingPath, arc_length

TAKE3D_MODES = ("auto", "project", "match3d", "ignore")

#: the fraction of samples that must carry a finite z for ``auto`` to treat a take as 3-D
DEPTH_FRACTION = 0.98

# the performer's axes in the camera frame (OpenCV: x right, y down, z forward)
_PERFORMER_RIGHT = np.array([-1.0, 0.0, 0.0])
_PERFORMER_DOWN = np.array([0.0, 1.0, 0.0])
_PERFORMER_FORWARD = np.array([0.0, 0.0, -1.0])


def depth_fraction(z: np.ndarray | None) -> float:
    """Fraction of samples with a finite z (0 for None or an empty array)."""
    if z is None:
        return 0.0
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    return float(np.mean(np.isfinite(z))) if z.size else 0.0


def resolve_mode(mode: str, z: np.ndarray | None) -> str:
    """The mode a take is used in.

    Parameters
    ----------
    mode : {"auto", "project", "match3d", "ignore"}
    z : ndarray, shape (n,), or None
        The take's depth (NaN where a sample has none).

    Returns
    -------
    str
        ``project``, ``match3d`` or ``ignore``.

    Raises
    ------
    PerformanceError
        Unknown mode, or ``project`` / ``match3d`` asked of a take without
        (nearly) all z finite.
    """
    if mode not in TAKE3D_MODES:
        raise PerformanceError(f"take3d {mode!r}: expected one of {', '.join(TAKE3D_MODES)}")
    frac = depth_fraction(z)
    if mode == "auto":
        return "match3d" if frac >= DEPTH_FRACTION else "ignore"
    if mode in ("project", "match3d") and frac < DEPTH_FRACTION:
        have = "no z column" if z is None else f"a finite z on {100 * frac:.1f}% of its samples"
        raise PerformanceError(
            f"take3d={mode} needs a 3-D take (x, y, z on at least {100 * DEPTH_FRACTION:.0f}% of the samples), "
            f"but the performance has {have}; record with the wand in mode=3d or use --take3d ignore"
        )
    return mode


@dataclass(frozen=True)
class PlaneProjection:
    """Orthographic projection of 3-D points onto a plane, into viewport pixels.

    ``uv = offset + scale * [(p − origin) · e1, (p − origin) · e2]``.

    Attributes
    ----------
    origin : ndarray, shape (3,)
        The take's centroid, device units (metres).
    axes : ndarray, shape (2, 3)
        Unit in-plane axes ``e1`` (screen right) and ``e2`` (screen down),
        device frame.
    normal : ndarray, shape (3,)
        Unit plane normal ``e1 × e2``, the direction the performer looks
        through the plane (towards the camera: ``normal · z <= 0``).
    scale : float
        Pixels per device unit (px/m).
    offset : ndarray, shape (2,)
        Pixel the origin lands on.
    flatness : float
        ``sqrt(λ3 / λ2)`` of the take's principal variances: 0 for a planar
        take, near 1 for one that fills space as much out of its plane as
        across it.
    facing : float
        ``|normal · z|``: 1 when the plane faces the camera, 0 when the
        camera sees it edge on (then which side is the performer's is a
        guess).
    """

    origin: np.ndarray
    axes: np.ndarray
    normal: np.ndarray
    scale: float
    offset: np.ndarray
    flatness: float
    facing: float

    def __call__(self, xyz: np.ndarray) -> np.ndarray:
        """Project points (n, 3), device units, to viewport pixels (n, 2)."""
        return self.offset + self.scale * ((np.asarray(xyz, dtype=np.float64) - self.origin) @ self.axes.T)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def plane_projection(xyz: np.ndarray, size_px: float, centre_px: np.ndarray) -> PlaneProjection:
    """The take's best-fitting plane, seen from the performer's side, scaled and placed in pixels.

    Parameters
    ----------
    xyz : ndarray, shape (n, 3)
        The take, camera frame (OpenCV: x right, y down, z forward), metres.
    size_px : float
        Diagonal of the sketch's bounding box wanted on screen, pixels
        (e.g. the motion path's :attr:`MotionPath.size`).
    centre_px : ndarray, shape (2,)
        Where the centre of the sketch's bounding box goes, pixels.

    Returns
    -------
    PlaneProjection

    Notes
    -----
    The normal is the principal axis of least variance, turned to point
    along −z (from the performer towards the camera); ``e1`` is the
    performer's right (−x) projected into the plane and ``e2 = normal × e1``
    (towards the performer's down, +y).  ``(e1, e2, normal)`` is then a
    right-handed frame, a rotation of the performer's (right, down,
    forward), so the sketch is not mirrored (see the module notes).  A take
    along a straight line has no plane: the one through the line that
    faces the performer most is used.
    """
    p = np.asarray(xyz, dtype=np.float64)
    origin = p.mean(axis=0)
    q = p - origin
    w, V = np.linalg.eigh(q.T @ q / max(p.shape[0], 1))  # ascending variances
    w = np.maximum(w, 0.0)
    if not w[2] > 0:
        raise PerformanceError("the 3-D take never moves; trace the path")
    if w[1] <= 1e-9 * w[2]:  # a line: the plane through it facing the performer
        a = V[:, 2]
        n = _PERFORMER_FORWARD - (_PERFORMER_FORWARD @ a) * a
        n = _unit(n) if np.linalg.norm(n) > 1e-9 else V[:, 0]
        flat = 0.0
    else:
        n = V[:, 0]
        flat = float(np.sqrt(w[0] / w[1]))
    if n @ _PERFORMER_FORWARD < 0:
        n = -n
    e1 = _PERFORMER_RIGHT - (_PERFORMER_RIGHT @ n) * n
    if np.linalg.norm(e1) < 1e-6:  # the plane is edge on to the performer's right: fix down instead
        e2 = _unit(_PERFORMER_DOWN - (_PERFORMER_DOWN @ n) * n)
        e1 = np.cross(e2, n)
    else:
        e1 = _unit(e1)
        e2 = np.cross(n, e1)
    axes = np.vstack([e1, e2])
    uv = q @ axes.T
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    diag = float(np.linalg.norm(hi - lo))
    scale = float(size_px) / diag if diag > 0 else 1.0
    offset = np.asarray(centre_px, dtype=np.float64) - scale * (lo + hi) / 2
    return PlaneProjection(origin, axes, n, scale, offset, flat, float(abs(n @ _PERFORMER_FORWARD)))


def _clean_take(t: np.ndarray, xyz: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray, int]:
    """Drop samples without a finite position and repeated timestamps (keeping the last), as 2-D takes do."""
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.shape != (t.shape[0], 3):
        raise PerformanceError(f"{name}: expected n times and n x, y, z positions, got {t.shape} and {xyz.shape}")
    ok = np.all(np.isfinite(xyz), axis=1) & np.isfinite(t)
    dropped = int(np.sum(~ok))
    t, xyz = t[ok], xyz[ok]
    if t.shape[0] < 2:
        raise PerformanceError(f"{name}: fewer than two samples with a finite x, y, z")
    if np.any(np.diff(t) < 0):
        k = int(np.argmax(np.diff(t) < 0))
        raise PerformanceError(f"{name}: time goes backwards at sample {k + 1} ({t[k]} s then {t[k + 1]} s)")
    keep = np.concatenate([np.diff(t) > 0, [True]])
    return t[keep], xyz[keep], dropped


def timing_path_3d(
    t: np.ndarray,
    xyz: np.ndarray,
    motion: MotionPath,
    mode: str,
    smoothing: float = 1.5,
    name: str = "performance",
) -> tuple[TimingPath, PlaneProjection, list[str]]:
    """A timing path from a 3-D take.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, seconds, any origin.
    xyz : ndarray, shape (n, 3)
        Positions, camera frame (x right, y down, z forward), metres.
        Samples with a non-finite coordinate are left out.
    motion : MotionPath
        The motion path the take will be matched to (the sketch is placed
        over it on screen).
    mode : {"project", "match3d"}
    smoothing : float
        Gaussian width, samples, as for a 2-D take.
    name : str
        For messages.

    Returns
    -------
    timing : TimingPath
        ``screen``/``smooth``: the take projected onto its plane, viewport
        pixels (:func:`plane_projection`, sized and centred like the motion
        path on screen); ``world``: the smoothed take, metres.  ``arc`` is
        the sketch's arc length for ``project``, and for ``match3d`` the
        take's 3-D arc length converted to the sketch's pixels (the same
        px/m as the projection), so anchors follow the path in space.
    projection : PlaneProjection
    notes : list of str
    """
    if mode not in ("project", "match3d"):
        raise PerformanceError(f"timing_path_3d: mode must be project or match3d, got {mode!r}")
    t, xyz, dropped = _clean_take(t, xyz, name)
    notes = []
    if dropped:
        notes.append(f"take3d: {dropped} sample(s) without a finite x, y, z left out")
    lo, hi = motion.screen.min(axis=0), motion.screen.max(axis=0)
    proj = plane_projection(xyz, motion.size if motion.size > 0 else 100.0, (lo + hi) / 2)
    timing = TimingPath.from_arrays(t, proj(xyz), smoothing, name)
    world = gaussian_filter1d(xyz, smoothing, axis=0, mode="nearest") if smoothing > 0 else xyz.copy()
    world[0], world[-1] = xyz[0], xyz[-1]
    timing = replace(timing, world=world)
    if mode == "match3d":
        arc3 = arc_length(world) * proj.scale
        if not arc3[-1] > 0:
            raise PerformanceError(f"{name}: the wand never moves; trace the path")
        timing = replace(timing, arc=arc3)
        notes.append("take3d: match3d — the 3-D take matched against the target's world path "
                     "(rotation, scale and shift in 3-D, no reflection)")
    else:
        notes.append(
            f"take3d: project — the 3-D take flattened onto its best-fitting plane (out-of-plane spread "
            f"{proj.flatness:.2f} of the in-plane one), seen from the performer's side, and retimed as a sketch"
        )
        if proj.flatness > 0.5:
            notes.append("take3d: the take is far from flat; --take3d match3d matches it in 3-D")
    if proj.facing < 0.25 and mode == "project":
        notes.append("take3d: the camera sees the take's plane nearly edge on; whether the sketch is mirrored "
                     "is a guess there — check the picture")
    return timing, proj, notes


def with_world_arc(motion: MotionPath) -> MotionPath:
    """The motion path with ``arc`` measured in 3-D: world arc length times the path's pixels per scene unit.

    ``motion.size / motion.world_size`` converts scene units to pixels so
    thresholds relative to the path's size on screen keep their meaning;
    what matters to the retiming is the relative arc between anchors, which
    is then the world path's.
    """
    warc = arc_length(motion.world)
    k = motion.size / motion.world_size if motion.world_size > 0 else 1.0
    return replace(motion, arc=warc * k)


def match3d_correspondence(
    motion: MotionPath,
    timing: TimingPath,
    *,
    open_start: bool = True,
    open_end: bool = True,
    n_pairs: int | None = 48,
    max_gap: float = 0.03,
):
    """Match a 3-D take to the target's world path (the robust matcher in 3-D).

    Parameters
    ----------
    motion : MotionPath
        The target's path; its ``world`` (n, 3), scene units, is matched.
        Its ``arc`` is used to place pairs and should be the 3-D one
        (:func:`with_world_arc`).
    timing : TimingPath
        From :func:`timing_path_3d` with ``mode="match3d"``: ``world``
        (m, 3), metres, and ``arc`` its 3-D arc length (any units).
    open_start, open_end : bool
        Let the match begin / end inside the take (overshoot cut off).
    n_pairs : int or None
        Interior pairs spread evenly along the path.
    max_gap : float
        Pairs are added wherever two successive ones lie further apart than
        this fraction of the path's arc.

    Returns
    -------
    Correspondence
        Method ``match3d``; pairs of sample indices, the first and last the
        ends of the match on the take; ``transform`` the take-to-world
        :class:`~retime.contour.SimilarityND` (metres to scene units).

    Raises
    ------
    CorrespondenceError
        The take cannot be aligned with the path.
    """
    from retime.pairs import Correspondence, Pair, assemble_pairs, dense_pairs, residual_confidence
    from retime.features import FeatureKind
    from retime.robust import robust_match

    if timing.world is None:
        raise CorrespondenceError("match3d needs a 3-D take (the timing path has no world positions)")
    W = np.asarray(motion.world, dtype=np.float64)
    warc = arc_length(W)
    P = np.asarray(timing.world, dtype=np.float64)
    parc = arc_length(P)
    if not warc[-1] > 0:
        raise CorrespondenceError("the target does not move in the scene; nothing to match")
    n = int(np.clip(len(motion.t) // 4, 64, 400))
    dm = robust_match(W, warc, P, parc, n=n, open_start=open_start, open_end=open_end)
    # the matcher's arcs (world units, take metres) into the paths' own arc units, which are proportional
    sm = dm.s_motion * (motion.arc[-1] / warc[-1])
    st = dm.s_timing * (timing.arc[-1] / parc[-1]) if parc[-1] > 0 else dm.s_timing
    conf = residual_confidence(dm.residual)
    inner, start, end = dense_pairs(motion, timing, sm, st, conf, n_pairs, None, max_gap)
    notes: list[str] = []
    n_t = len(timing.t)
    if not (timing.t[end.timing] - timing.t[start.timing] >= 0.5 * timing.duration) or end.timing <= start.timing:
        notes.append("match3d: the match covered too little of the performance; used the whole take")
        start = Pair(0, 0, FeatureKind.START, start.confidence)
        end = Pair(len(motion.t) - 1, n_t - 1, FeatureKind.END, end.confidence)
    cut0, cut1 = timing.t[start.timing], timing.duration - timing.t[end.timing]
    if cut0 > 0 or cut1 > 0:
        notes.append(f"match3d: {cut0:.3f} s cut off the start of the take and {cut1:.3f} s off its end (overshoot)")
    pairs = assemble_pairs(motion, timing, inner, start, end)
    tr: SimilarityND = dm.transform
    c = float(np.median(conf))
    if c < 0.5:
        notes.append(f"match3d: the take lies far from the path after alignment (confidence {c:.2f}); "
                     "check that it follows the path (a mirrored take does not fit)")
    notes.append(f"match3d: take normalised by a rotation of {np.degrees(tr.angle):.1f} deg, "
                 f"scale {tr.scale:.4g} scene units per metre")
    corr = Correspondence(pairs, "match3d", notes=notes, transform=tr, confidence=c)
    corr.validate(len(motion.t), n_t)
    return corr

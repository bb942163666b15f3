"""Pure trackers: ``frame -> Observation``.

Two trackers share one interface (:meth:`track`, :meth:`reset`):

* :class:`ArucoTracker` finds one ArUco marker with
  :class:`cv2.aruco.ArucoDetector` (sub-pixel corners) and, given the
  intrinsics and the marker's side, its pose with :func:`cv2.solvePnP` and
  ``SOLVEPNP_IPPE_SQUARE``.
* :class:`BlobTracker` finds the largest blob of a colour range (or of
  bright pixels), measures its area and centroid to sub-pixel precision
  from a coverage estimate along its rim, and, given the intrinsics and the
  ball's diameter, its centre in 3D from its apparent size
  (:func:`ball_from_blob`).

Both search a window around the last position first and fall back to the
whole frame; both apply quality gates (a sudden change of size, a shape
that is not a marker / not round) and say why a frame was rejected.  They
keep only that little state (last position and size); they never read a
camera or a clock, so tests feed them rendered frames.

Units: pixel coordinates with pixel centres at integers; 3D positions in
metres in the camera frame (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from capture.wand.camera import CameraModel
from capture.wand.errors import WandError

#: named colour ranges for the blob tracker: OpenCV HSV (hue 0..179) lo/hi, min saturation, min value
COLOR_PRESETS: dict[str, tuple[int, int, int, int]] = {
    "red": (170, 8, 110, 60),
    "orange": (8, 22, 120, 70),
    "yellow": (22, 35, 110, 80),
    "green": (40, 80, 90, 50),
    "blue": (95, 125, 110, 50),
    "pink": (150, 170, 90, 80),
}

NAN2 = np.array([np.nan, np.nan])
NAN3 = np.array([np.nan, np.nan, np.nan])


@dataclass
class Observation:
    """What a tracker saw in one frame.

    Attributes
    ----------
    found : bool
        The marker was found and passed the quality gates.
    px : numpy.ndarray, shape (2,)
        Marker centre in pixels (NaN when not found).  With intrinsics it is
        the projection of the marker's (ball's) 3D centre; without, the
        quad's diagonal intersection (blob centroid).
    xyz : numpy.ndarray, shape (3,)
        Marker centre in metres, camera frame (NaN in 2D or when not found).
    size_px : float
        Apparent size: mean side of the quad, or the blob's equivalent
        diameter ``2 sqrt(area / pi)`` (pixels; NaN when not found).
    corners : numpy.ndarray or None
        ArUco: shape (4, 2) corner pixels, clockwise from the top-left.
    rvec : numpy.ndarray or None
        ArUco 3D: marker-to-camera rotation (Rodrigues), shape (3,).
    searched : str
        ``"window"`` (found near the last position), ``"full"`` (full frame).
    reason : str
        Why not found: ``"not seen"``, ``"size jump"``, ``"shape"``, ``"at edge"``
        (a blob cut by the frame's border); empty when found.
    """

    found: bool
    px: np.ndarray = field(default_factory=lambda: NAN2.copy())
    xyz: np.ndarray = field(default_factory=lambda: NAN3.copy())
    size_px: float = math.nan
    corners: np.ndarray | None = None
    rvec: np.ndarray | None = None
    searched: str = "full"
    reason: str = ""


class _Gate:
    """Size-jump gate with a give-up: after ``patience`` rejections in a row the new size is accepted."""

    def __init__(self, max_ratio: float, patience: int = 3) -> None:
        self.max_ratio = max_ratio
        self.patience = patience
        self.last_size = math.nan
        self.rejects = 0

    def check(self, size: float) -> bool:
        if math.isnan(self.last_size) or self.rejects >= self.patience:
            return True
        r = size / self.last_size
        return 1.0 / self.max_ratio <= r <= self.max_ratio

    def accept(self, size: float) -> None:
        self.last_size = size
        self.rejects = 0

    def reject(self) -> None:
        self.rejects += 1

    def lost(self) -> None:
        """The marker was not seen: after a loss the next size is judged against the last one for ``patience`` frames."""
        self.rejects += 1


def _window(bbox: tuple[float, float, float, float] | None, margin: float, shape: tuple[int, int]) -> tuple[int, int, int, int] | None:
    """Integer crop ``(x0, y0, x1, y1)`` of ``bbox`` grown by ``margin`` px, clipped to the image, or None."""
    if bbox is None:
        return None
    h, w = shape
    x0 = max(int(math.floor(bbox[0] - margin)), 0)
    y0 = max(int(math.floor(bbox[1] - margin)), 0)
    x1 = min(int(math.ceil(bbox[2] + margin)) + 1, w)
    y1 = min(int(math.ceil(bbox[3] + margin)) + 1, h)
    if x1 - x0 < 8 or y1 - y0 < 8:
        return None
    if (x1 - x0) * (y1 - y0) > 0.6 * w * h:
        return None  # not worth it: search the whole frame
    return x0, y0, x1, y1


def _windowed_search(find, image: np.ndarray, bbox, window: float):
    """Run ``find(crop, (x0, y0))`` in a window around ``bbox``, then on the whole image if that fails.

    Parameters
    ----------
    find : callable
        ``(image crop, crop origin (x, y) in pixels) -> result or None``.
    image : ndarray, shape (h, w) or (h, w, 3)
    bbox : (x0, y0, x1, y1) or None
        Where the marker was last seen, pixels.
    window : float
        Search margin as a multiple of the bbox's larger side (plus 6 px).

    Returns
    -------
    (result or None, "window" | "full")
    """
    side = 0.0 if bbox is None else max(bbox[2] - bbox[0], bbox[3] - bbox[1])
    win = _window(bbox, window * side + 6, image.shape[:2])
    if win is not None:
        x0, y0, x1, y1 = win
        found = find(image[y0:y1, x0:x1], (x0, y0))
        if found is not None:
            return found, "window"
    return find(image, (0, 0)), "full"


def _gray(frame: np.ndarray) -> np.ndarray:
    if frame.ndim == 2:
        return frame
    if frame.ndim == 3 and frame.shape[2] == 3:
        return cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[:, :, 0]
    raise WandError(f"tracker: expected a grey (h, w) or BGR (h, w, 3) frame, got shape {frame.shape}")


def aruco_dictionary(name: str) -> "cv2.aruco.Dictionary":
    """The predefined dictionary ``name`` (``"4X4_50"`` or ``"DICT_4X4_50"``...).

    Raises
    ------
    WandError
        Unknown name; the message lists the known ones.
    """
    key = name.upper()
    if not key.startswith("DICT_"):
        key = "DICT_" + key
    if not hasattr(cv2.aruco, key):
        known = sorted(k[5:] for k in dir(cv2.aruco) if k.startswith("DICT_"))
        raise WandError(f"unknown ArUco dictionary {name!r}; expected one of {', '.join(known)}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, key))


def refine_quad_edges(gray: np.ndarray, corners: np.ndarray, camera: CameraModel | None = None, samples: int = 12) -> np.ndarray | None:
    """Refine a dark square's corners by fitting straight lines to its four edges.

    Along each edge (its middle 70 %), the grey profile across the edge is
    sampled (bilinear) and the crossing of the level half-way between the
    inside and the outside is taken as a sub-pixel edge point; a line is
    fitted to each edge's points (in undistorted coordinates when the
    camera is known, so edges are straight) and the corners are the
    intersections of neighbouring lines.

    Parameters
    ----------
    gray : numpy.ndarray, shape (h, w), uint8
        Frame.
    corners : array_like, shape (4, 2)
        Corners (pixels) in order around the quad, about 1 px accurate.
    camera : CameraModel, optional
        For undistortion of the edge points.
    samples : int
        Profiles per edge.

    Returns
    -------
    numpy.ndarray or None
        Shape (4, 2) refined corners, or None when an edge has too little
        contrast (then keep the unrefined corners).
    """
    c = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    side = float(np.mean(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)))
    cell = side / 6.0
    half = float(np.clip(0.55 * cell, 1.2, 3.0))
    offs = np.linspace(-half, half, 2 * int(math.ceil(half * 4)) + 1)
    centre = c.mean(axis=0)
    fr = np.linspace(0.15, 0.85, samples)
    pts_all, seg = [], []
    for k in range(4):
        a, b = c[k], c[(k + 1) % 4]
        d = b - a
        L = float(np.hypot(*d))
        if L < 4:
            return None
        d /= L
        nrm = np.array([d[1], -d[0]])
        if np.dot((a + b) / 2 - centre, nrm) < 0:
            nrm = -nrm  # outward
        base = a[None, :] + fr[:, None] * (b - a)[None, :]
        P = base[:, None, :] + offs[None, :, None] * nrm[None, None, :]
        mx = P[:, :, 0].astype(np.float32)
        my = P[:, :, 1].astype(np.float32)
        prof = cv2.remap(gray, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
        q = max(2, len(offs) // 4)
        lo = prof[:, :q].mean(axis=1)
        hi = prof[:, -q:].mean(axis=1)
        ok = hi - lo > 20.0
        level = 0.5 * (lo + hi)
        above = prof >= level[:, None]
        # first crossing from the dark inside to the light outside
        idx = np.argmax(above, axis=1)
        ok &= idx > 0
        i1 = np.clip(idx, 1, len(offs) - 1)
        rows = np.arange(prof.shape[0])
        p0, p1 = prof[rows, i1 - 1], prof[rows, i1]
        frac = np.where(p1 > p0, (level - p0) / np.maximum(p1 - p0, 1e-9), 0.5)
        t = offs[i1 - 1] + frac * (offs[1] - offs[0])
        if ok.sum() < 4:
            return None
        pts = base[ok] + t[ok, None] * nrm[None, :]
        pts_all.append(pts)
        seg.append(ok.sum())
    lines = []
    for pts in pts_all:
        q = camera.normalize(pts) if camera is not None and camera.has_distortion else pts
        m = q.mean(axis=0)
        _, _, vt = np.linalg.svd(q - m)
        n = vt[1]
        lines.append(np.array([n[0], n[1], -float(n @ m)]))
    out = np.empty((4, 2))
    for k in range(4):
        p = np.cross(lines[k - 1], lines[k])  # corner k joins edge k-1 and edge k
        if abs(p[2]) < 1e-12:
            return None
        out[k] = p[:2] / p[2]
    if camera is not None and camera.has_distortion:
        out = camera.pixel_of_ray(out)
    if np.max(np.abs(out - c)) > 2.0:
        return None
    return out


def square_centre(corners: np.ndarray, camera: CameraModel | None = None) -> np.ndarray:
    """Image of the centre of a square seen as a quad: the intersection of its diagonals.

    Parameters
    ----------
    corners : array_like, shape (4, 2)
        Corner pixels in order around the quad.
    camera : CameraModel, optional
        With intrinsics the diagonals are intersected in undistorted
        coordinates and the point distorted back (exact under the model).

    Returns
    -------
    numpy.ndarray
        Shape (2,), pixels.
    """
    c = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    q = camera.normalize(c) if camera is not None and camera.has_distortion else c
    h = np.column_stack([q, np.ones(4)])
    l1 = np.cross(h[0], h[2])
    l2 = np.cross(h[1], h[3])
    p = np.cross(l1, l2)
    if abs(p[2]) < 1e-12:
        out = q.mean(axis=0)
    else:
        out = p[:2] / p[2]
    if camera is not None and camera.has_distortion:
        return camera.pixel_of_ray(out)[0]
    return out


class _Tracker:
    """What both trackers share: the last position (searched around next) and the quality gate.

    Subclasses set ``camera``, ``size`` and ``_gate`` before calling :meth:`reset`.
    """

    @property
    def is_3d(self) -> bool:
        """True when the tracker returns 3D positions (camera and size known)."""
        return self.camera is not None and self.size is not None

    def reset(self) -> None:
        """Forget the last position (the next frame is searched whole)."""
        self._bbox: tuple[float, float, float, float] | None = None
        self._gate.last_size = math.nan
        self._gate.rejects = 0


class ArucoTracker(_Tracker):
    """One ArUco marker, 2D or 3D.

    Parameters
    ----------
    dictionary : str
        Predefined dictionary name, e.g. ``"4X4_50"``.
    marker_id : int
        The marker to follow; -1 follows the first one seen (and then only it).
    camera : CameraModel, optional
        Intrinsics; needed for 3D and for distortion-corrected centres.
    size : float, optional
        Side of the black square in metres; with ``camera`` the tracker
        returns 3D positions.
    window : float
        Search margin around the last quad, in units of its side.
    max_size_ratio : float
        Quality gate: a side more than this factor off the last one is rejected.
    refine : {"edges", "subpix", "contour", "apriltag", "none"}
        Corner refinement: ``edges`` (default) fits lines to the marker's
        four outer edges (:func:`refine_quad_edges`; the most accurate on
        small markers, unbiased in scale); the others are OpenCV's.
    """

    kind = "aruco"

    def __init__(
        self,
        dictionary: str = "4X4_50",
        marker_id: int = -1,
        *,
        camera: CameraModel | None = None,
        size: float | None = None,
        window: float = 1.0,
        max_size_ratio: float = 1.6,
        refine: str = "edges",
    ) -> None:
        self.dictionary_name = dictionary
        self.dictionary = aruco_dictionary(dictionary)
        self.marker_id = int(marker_id)
        self.camera = camera
        self.size = size
        self.window = float(window)
        params = cv2.aruco.DetectorParameters()
        methods = {
            "edges": cv2.aruco.CORNER_REFINE_NONE,
            "subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
            "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
            "apriltag": cv2.aruco.CORNER_REFINE_APRILTAG,
            "none": cv2.aruco.CORNER_REFINE_NONE,
        }
        if refine not in methods:
            raise WandError(f"ArucoTracker: refine={refine!r}; expected one of {', '.join(methods)}")
        params.cornerRefinementMethod = methods[refine]
        params.cornerRefinementWinSize = 4
        params.cornerRefinementMaxIterations = 50
        params.cornerRefinementMinAccuracy = 0.01
        self._apriltag_shift = refine == "apriltag"
        self._edges = refine == "edges"
        self._detector = cv2.aruco.ArucoDetector(self.dictionary, params)
        self._gate = _Gate(max_size_ratio)
        self._follow = self.marker_id
        self.reset()
        L = 0.0 if size is None else float(size) / 2.0
        # SOLVEPNP_IPPE_SQUARE's point order, matching ArUco's clockwise-from-top-left corners
        self._obj = np.array([[-L, L, 0], [L, L, 0], [L, -L, 0], [-L, -L, 0]], dtype=np.float64)

    def reset(self) -> None:
        """Forget the last position (the next frame is searched whole) and the marker followed."""
        super().reset()
        self._follow = self.marker_id

    def _detect(self, gray: np.ndarray, off: tuple[int, int]) -> np.ndarray | None:
        corners, ids, _ = self._detector.detectMarkers(gray)
        if ids is None or len(ids) == 0:
            return None
        ids = ids.ravel()
        best = None
        for c, i in zip(corners, ids):
            if self._follow >= 0 and i != self._follow:
                continue
            c = c.reshape(4, 2).astype(np.float64)
            per = float(np.sum(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)))
            if best is None or per > best[0]:
                best = (per, c, int(i))
        if best is None:
            return None
        if self._follow < 0:
            self._follow = best[2]
        out = best[1]
        if self._apriltag_shift:
            out -= 0.5  # the AprilTag refinement reports corners on the pixel-corner grid
        out[:, 0] += off[0]
        out[:, 1] += off[1]
        return out

    def track(self, frame: np.ndarray) -> Observation:
        """Find the marker in one frame.

        Parameters
        ----------
        frame : numpy.ndarray
            ``(h, w, 3)`` BGR or ``(h, w)`` grey, uint8.

        Returns
        -------
        Observation
        """
        gray = _gray(frame)
        corners, searched = _windowed_search(self._detect, gray, self._bbox, self.window)
        if corners is None:
            self._gate.lost()
            return Observation(False, reason="not seen", searched=searched)
        if self._edges:
            refined = refine_quad_edges(gray, corners, self.camera)
            if refined is not None:
                corners = refined
        sides = np.linalg.norm(corners - np.roll(corners, 1, axis=0), axis=1)
        mean_side = float(sides.mean())
        if sides.min() < 0.2 * sides.max() or not cv2.isContourConvex(corners.astype(np.float32).reshape(-1, 1, 2)):
            self._gate.reject()
            return Observation(False, reason="shape", searched=searched)
        if not self._gate.check(mean_side):
            self._gate.reject()
            return Observation(False, reason="size jump", searched=searched)
        self._gate.accept(mean_side)
        self._bbox = (corners[:, 0].min(), corners[:, 1].min(), corners[:, 0].max(), corners[:, 1].max())
        obs = Observation(True, corners=corners, size_px=mean_side, searched=searched)
        if self.is_3d:
            assert self.camera is not None
            ok, rvec, tvec = cv2.solvePnP(self._obj, corners.reshape(4, 1, 2), self.camera.K, self.camera.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
            if not ok:
                return Observation(False, reason="shape", searched=searched)
            obs.rvec = rvec.reshape(3)
            obs.xyz = tvec.reshape(3).astype(np.float64)
            obs.px = self.camera.project(obs.xyz.reshape(1, 3))[0]
        else:
            obs.px = square_centre(corners, self.camera)
        return obs


def parse_color(spec: str) -> tuple[int, int, int, int] | None:
    """Parse a blob colour: ``"bright"`` (None), a :data:`COLOR_PRESETS` name, or ``"HLO:HHI:SMIN:VMIN"``.

    Hues are OpenCV's 0..179; ``HLO > HHI`` wraps through red.

    Raises
    ------
    WandError
        Unparseable text; the message gives the grammar and the presets.
    """
    s = spec.strip().lower()
    if s == "bright":
        return None
    if s in COLOR_PRESETS:
        return COLOR_PRESETS[s]
    parts = s.replace(",", ":").split(":")
    try:
        vals = [int(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 4 or not (0 <= vals[0] <= 179 and 0 <= vals[1] <= 179 and 0 <= vals[2] <= 255 and 0 <= vals[3] <= 255):
        raise WandError(
            f"blob colour {spec!r}: expected 'bright', one of {', '.join(COLOR_PRESETS)}, or HLO:HHI:SMIN:VMIN "
            "(OpenCV hue 0..179, saturation and value 0..255), e.g. 8:22:120:70"
        )
    return vals[0], vals[1], vals[2], vals[3]


def ball_from_blob(camera: CameraModel, centroid_px: np.ndarray, area_px: float, diameter: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Centre of a ball from its image: the direction of the cone it subtends and, with its size, its distance.

    A sphere of radius ``R`` at distance ``D`` subtends a circular cone of
    half-angle ``alpha`` (``sin alpha = R / D``) around the direction of its
    centre, at angle ``theta`` from the optical axis.  On the undistorted
    image plane ``z = 1`` that cone cuts an ellipse of centre
    ``rho = sin theta cos theta / (cos^2 alpha - sin^2 theta)`` (radially)
    and area ``pi cos alpha sin^2 alpha / (cos^2 alpha - sin^2 theta)^1.5``.
    Both are solved for ``theta`` and ``alpha`` from the blob's centroid and
    area (moved onto the plane with the local Jacobian of the distortion),
    so the off-axis stretching of the ball's image does not bias the result.

    Parameters
    ----------
    camera : CameraModel
        Intrinsics.
    centroid_px : array_like, shape (2,)
        Blob centroid, pixels.
    area_px : float
        Blob area, square pixels.
    diameter : float or None
        Ball diameter in metres; None gives only the direction.

    Returns
    -------
    xyz : numpy.ndarray, shape (3,)
        Ball centre in metres, camera frame (NaN without ``diameter``).
    px : numpy.ndarray, shape (2,)
        Pixel of the ball centre's projection.
    """
    c = np.asarray(centroid_px, dtype=np.float64).reshape(2)
    pts = camera.normalize(np.array([c, c + (1.0, 0.0), c + (0.0, 1.0)]))
    n0 = pts[0]
    J = np.column_stack([pts[1] - n0, pts[2] - n0])
    a_n = float(area_px) * abs(float(np.linalg.det(J)))
    rho = float(np.hypot(n0[0], n0[1]))
    phi = math.atan2(n0[1], n0[0])

    def resid(th: float, al: float) -> np.ndarray:
        ca, sa, st, ct = math.cos(al), math.sin(al), math.sin(th), math.cos(th)
        A = ca * ca - st * st
        if A <= 1e-9:
            return np.array([1e3, 1e3])
        return np.array([st * ct / A - rho, (math.pi * ca * sa * sa / A**1.5) / a_n - 1.0])

    th = math.atan(rho)
    al = math.atan(math.sqrt(a_n / math.pi))
    for _ in range(12):
        r = resid(th, al)
        if np.max(np.abs(r)) < 1e-12:
            break
        h = 1e-7
        Jr = np.column_stack([(resid(th + h, al) - r) / h, (resid(th, al + h) - r) / h])
        try:
            step = np.linalg.solve(Jr, r)
        except np.linalg.LinAlgError:
            break
        th = th - float(step[0])
        al = min(max(al - float(step[1]), 1e-6), 1.4)
    d = np.array([math.sin(th) * math.cos(phi), math.sin(th) * math.sin(phi), math.cos(th)])
    px = camera.project(d.reshape(1, 3))[0]
    if diameter is None:
        return NAN3.copy(), px
    dist = (diameter / 2.0) / math.sin(al)
    return dist * d, px


class BlobTracker(_Tracker):
    """The largest blob of a colour range (or of bright pixels), 2D or 3D.

    Parameters
    ----------
    color : str
        ``"bright"``, a :data:`COLOR_PRESETS` name or ``"HLO:HHI:SMIN:VMIN"``.
    threshold : int
        Grey level (0..255) above which a pixel is bright (``color="bright"``).
    camera : CameraModel, optional
        Intrinsics: centres corrected for perspective and distortion.
    size : float, optional
        Ball diameter in metres; with ``camera`` the tracker returns 3D.
    min_area : float
        Smallest blob accepted, square pixels.
    window : float
        Search margin around the last blob, in units of its diameter.
    max_size_ratio : float
        Quality gate on the change of diameter between accepted frames.
    min_fill : float
        Quality gate on shape: blob area over the area of the ellipse
        inscribed in its bounding box (1 for a disc, 1.27 for a square);
        accepted between ``min_fill`` and 1.12.
    """

    kind = "blob"

    def __init__(
        self,
        color: str = "bright",
        threshold: int = 200,
        *,
        camera: CameraModel | None = None,
        size: float | None = None,
        min_area: float = 12.0,
        window: float = 1.5,
        max_size_ratio: float = 1.5,
        min_fill: float = 0.7,
    ) -> None:
        self.color_spec = color
        self.hsv = parse_color(color)
        if not 0 <= threshold <= 255:
            raise WandError(f"BlobTracker: threshold={threshold!r}; expected a grey level 0..255")
        self.threshold = int(threshold)
        self.camera = camera
        self.size = size
        self.min_area = float(min_area)
        self.window = float(window)
        self.min_fill = float(min_fill)
        self._gate = _Gate(max_size_ratio)
        self._k3 = np.ones((3, 3), np.uint8)
        self.reset()

    def _mask(self, img: np.ndarray) -> np.ndarray:
        if self.hsv is None:
            return cv2.threshold(_gray(img), self.threshold, 255, cv2.THRESH_BINARY)[1]
        if img.ndim != 3:
            raise WandError("BlobTracker: a colour blob needs BGR frames; got grey frames (use color=bright)")
        hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
        hlo, hhi, smin, vmin = self.hsv
        if hlo <= hhi:
            return cv2.inRange(hsv, (hlo, smin, vmin), (hhi, 255, 255))
        return cv2.inRange(hsv, (hlo, smin, vmin), (179, 255, 255)) | cv2.inRange(hsv, (0, smin, vmin), (hhi, 255, 255))

    def _find(self, img: np.ndarray, off: tuple[int, int]) -> tuple[np.ndarray, tuple[int, int, int, int]] | None:
        mask = self._mask(img)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if n <= 1:
            return None
        k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        if stats[k, cv2.CC_STAT_AREA] < self.min_area:
            return None
        x, y, w, h = (int(v) for v in stats[k, :4])
        comp = (labels[y : y + h, x : x + w] == k).astype(np.uint8)
        return comp, (x + off[0], y + off[1], w, h)

    def _subpixel(self, frame: np.ndarray, comp: np.ndarray, box: tuple[int, int, int, int]) -> tuple[float, float, float]:
        """Area (px^2) and centroid (px) from a linear coverage estimate on the blob's rim."""
        x, y, w, h = box
        H, W = frame.shape[:2]
        pad = 3
        x0, y0 = max(x - pad, 0), max(y - pad, 0)
        x1, y1 = min(x + w + pad, W), min(y + h + pad, H)
        m = np.zeros((y1 - y0, x1 - x0), np.uint8)
        m[y - y0 : y - y0 + h, x - x0 : x - x0 + w] = comp
        roi = frame[y0:y1, x0:x1]
        if self.hsv is None and roi.ndim == 3:
            roi = _gray(roi)
        P = roi.astype(np.float32).reshape(m.shape[0], m.shape[1], -1)
        in1 = cv2.erode(m, self._k3)
        in3 = cv2.erode(in1, self._k3, iterations=2)
        out1 = cv2.dilate(m, self._k3)
        out3 = cv2.dilate(out1, self._k3, iterations=2)
        inner_ring = (in1 > 0) & (in3 == 0)
        outer_ring = (out3 > 0) & (out1 == 0)
        band = (out1 > 0) & (in1 == 0)
        cov = in1.astype(np.float32)
        if inner_ring.any() and outer_ring.any():
            F = P[inner_ring].mean(axis=0)
            B = P[outer_ring].mean(axis=0)
            d = F - B
            dd = float(d @ d)
            if dd > 25.0:  # a clear contrast; otherwise keep the binary mask
                c = ((P[band] - B) @ d) / dd
                cov[band] = np.clip(c, 0.0, 1.0)
            else:
                cov = m.astype(np.float32)
        else:
            cov = m.astype(np.float32)
        mom = cv2.moments(cov, binaryImage=False)
        area = mom["m00"]
        if area <= 0:
            return 0.0, math.nan, math.nan
        return area, x0 + mom["m10"] / area, y0 + mom["m01"] / area

    def track(self, frame: np.ndarray) -> Observation:
        """Find the blob in one frame.

        Parameters
        ----------
        frame : numpy.ndarray
            ``(h, w, 3)`` BGR (or ``(h, w)`` grey for ``bright``), uint8.

        Returns
        -------
        Observation
        """
        found, searched = _windowed_search(self._find, frame, self._bbox, self.window)
        if found is None:
            self._gate.lost()
            return Observation(False, reason="not seen", searched=searched)
        comp, (x, y, w, h) = found
        H, W = frame.shape[:2]
        if x <= 0 or y <= 0 or x + w >= W or y + h >= H:
            self._gate.reject()  # cut by the frame edge: its centre and size would be wrong
            return Observation(False, reason="at edge", searched=searched)
        binary_area = float(comp.sum())
        fill = binary_area / (math.pi / 4.0 * w * h)
        if not self.min_fill <= fill <= 1.12 or not 0.5 <= w / h <= 2.0:
            self._gate.reject()
            return Observation(False, reason="shape", searched=searched)
        area, cx, cy = self._subpixel(frame, comp, (x, y, w, h))
        if not area > 0:
            self._gate.lost()
            return Observation(False, reason="not seen", searched=searched)
        dia_px = 2.0 * math.sqrt(area / math.pi)
        if not self._gate.check(dia_px):
            self._gate.reject()
            return Observation(False, reason="size jump", searched=searched)
        self._gate.accept(dia_px)
        self._bbox = (float(x), float(y), float(x + w - 1), float(y + h - 1))
        obs = Observation(True, px=np.array([cx, cy]), size_px=dia_px, searched=searched)
        if self.camera is not None:
            xyz, px = ball_from_blob(self.camera, obs.px, area, self.size)
            obs.px = px
            if self.size is not None:
                obs.xyz = xyz
        return obs


class WindowSmoother:
    """Moving average over the last ``window`` consecutive valid observations, stamped at their mean time.

    For motion that is locally linear in time, the mean of the positions is
    the position at the mean of the times, so stamping the output with the
    window's mean time adds no timing bias; what it costs is delivery
    latency, :attr:`lag_frames` = ``(window - 1) / 2`` frame intervals
    (reported in the device info).  A lost frame restarts the window, so a
    sample never averages across a gap.

    Parameters
    ----------
    window : int
        Observations averaged; 1 turns smoothing off.
    """

    def __init__(self, window: int = 1) -> None:
        if window < 1:
            raise WandError(f"smoothing window must be at least 1 frame, got {window}")
        self.window = int(window)
        self.reset()

    @property
    def lag_frames(self) -> float:
        """Delivery latency the smoothing adds, in frame intervals."""
        return (self.window - 1) / 2.0

    def reset(self) -> None:
        """Forget the window."""
        self._t: list[float] = []
        self._p: list[np.ndarray] = []

    def push(self, t: float, pos: np.ndarray, valid: bool) -> tuple[float, np.ndarray]:
        """Add one observation at time ``t`` (s); return the smoothed ``(t, pos)``.

        Invalid observations return ``(t, pos)`` unchanged and restart the window.
        """
        if not valid:
            self.reset()
            return t, pos
        if self.window == 1:
            return t, pos
        self._t.append(t)
        self._p.append(np.asarray(pos, dtype=np.float64))
        if len(self._t) > self.window:
            self._t.pop(0)
            self._p.pop(0)
        return float(np.mean(self._t)), np.mean(self._p, axis=0)

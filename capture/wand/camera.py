"""Camera intrinsics and calibration files.

A :class:`CameraModel` is the pinhole-plus-distortion model OpenCV uses
(camera matrix ``K`` and distortion coefficients ``(k1, k2, p1, p2[, k3...])``)
for images of a given size.  Calibration files are OpenCV YAML written and
read with :class:`cv2.FileStorage`, with the key names of OpenCV's own
calibration sample (``camera_matrix``, ``distortion_coefficients``,
``image_width``, ``image_height``), so files from other OpenCV tools load.

Coordinates: pixel centres are at integer coordinates (OpenCV's
convention); the camera frame has x right, y down, z forward, in metres.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from capture.wand.errors import CalibrationFileError
from capture.wand.videoio import quiet_opencv

#: accepted key names per quantity, first one is what we write
MATRIX_KEYS = ("camera_matrix", "cameraMatrix", "K")
DIST_KEYS = ("distortion_coefficients", "dist_coeffs", "distCoeffs", "D")


@dataclass
class CameraModel:
    """Pinhole camera with OpenCV lens distortion.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    dist : array_like, shape (k,)
        Distortion coefficients, k in {0, 4, 5, 8, 12, 14}; zeros = none.
    size : (int, int)
        Image ``(width, height)`` in pixels the model is for.
    rms : float
        Reprojection error of the calibration in pixels (NaN if unknown).
    meta : dict
        Extra facts (board, number of views...), written to the file.
    """

    K: np.ndarray
    dist: np.ndarray
    size: tuple[int, int]
    rms: float = math.nan
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.K = np.asarray(self.K, dtype=np.float64).reshape(3, 3)
        d = np.asarray(self.dist, dtype=np.float64).ravel()
        if d.shape[0] not in (0, 4, 5, 8, 12, 14):
            raise CalibrationFileError(f"distortion coefficients: expected 4, 5, 8, 12 or 14 numbers, got {d.shape[0]}")
        self.dist = d if d.shape[0] else np.zeros(5)
        self.size = (int(self.size[0]), int(self.size[1]))
        if not (self.K[0, 0] > 0 and self.K[1, 1] > 0) or not np.all(np.isfinite(self.K)):
            raise CalibrationFileError(f"camera matrix: focal lengths must be positive and finite, got fx={self.K[0, 0]}, fy={self.K[1, 1]}")

    # -- construction -----------------------------------------------------------
    @classmethod
    def from_fov(cls, size: tuple[int, int], hfov_deg: float = 60.0, dist: np.ndarray | None = None) -> "CameraModel":
        """A camera with square pixels, centred principal point and horizontal field of view ``hfov_deg``."""
        w, h = size
        f = (w / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        K = np.array([[f, 0, (w - 1) / 2.0], [0, f, (h - 1) / 2.0], [0, 0, 1]])
        return cls(K, np.zeros(5) if dist is None else dist, (w, h))

    @property
    def fx(self) -> float:
        """Horizontal focal length (px)."""
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        """Vertical focal length (px)."""
        return float(self.K[1, 1])

    @property
    def has_distortion(self) -> bool:
        """True when any distortion coefficient is non-zero."""
        return bool(np.any(self.dist != 0))

    def scaled_to(self, size: tuple[int, int]) -> "CameraModel":
        """The same camera at another resolution of the same aspect ratio.

        Raises
        ------
        CalibrationFileError
            The aspect ratio differs (the calibration does not apply).
        """
        w, h = size
        if (w, h) == self.size:
            return self
        sx, sy = w / self.size[0], h / self.size[1]
        if abs(sx - sy) > 1e-3 * max(sx, sy):
            raise CalibrationFileError(
                f"calibration is for {self.size[0]}x{self.size[1]} images but frames are {w}x{h} (another aspect "
                "ratio); calibrate at this resolution (perftime calibrate) or set the camera's res= option"
            )
        K = self.K.copy()
        K[0, 0] *= sx
        K[1, 1] *= sy
        K[0, 2] = (K[0, 2] + 0.5) * sx - 0.5
        K[1, 2] = (K[1, 2] + 0.5) * sy - 0.5
        return CameraModel(K, self.dist.copy(), (w, h), self.rms, dict(self.meta, scaled_from=list(self.size)))

    # -- geometry -------------------------------------------------------------------
    def project(self, points: np.ndarray, rvec: np.ndarray | None = None, tvec: np.ndarray | None = None) -> np.ndarray:
        """Project 3D points to distorted pixel coordinates.

        Parameters
        ----------
        points : array_like, shape (n, 3)
            Points in metres (object frame, or camera frame when no pose).
        rvec, tvec : array_like, shape (3,), optional
            Object-to-camera rotation (Rodrigues) and translation (m).

        Returns
        -------
        numpy.ndarray
            Shape ``(n, 2)``, pixels.
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 1, 3)
        r = np.zeros(3) if rvec is None else np.asarray(rvec, dtype=np.float64).reshape(3)
        t = np.zeros(3) if tvec is None else np.asarray(tvec, dtype=np.float64).reshape(3)
        px, _ = cv2.projectPoints(p, r, t, self.K, self.dist)
        return px.reshape(-1, 2)

    def normalize(self, pixels: np.ndarray) -> np.ndarray:
        """Undistorted normalised image coordinates ``(x/z, y/z)`` of pixels.

        Parameters
        ----------
        pixels : array_like, shape (n, 2)
            Distorted pixel coordinates.

        Returns
        -------
        numpy.ndarray
            Shape ``(n, 2)``, dimensionless.
        """
        p = np.asarray(pixels, dtype=np.float64).reshape(-1, 1, 2)
        if not self.has_distortion:
            out = np.empty((p.shape[0], 2))
            out[:, 1] = (p[:, 0, 1] - self.K[1, 2]) / self.K[1, 1]
            out[:, 0] = (p[:, 0, 0] - self.K[0, 2] - self.K[0, 1] * out[:, 1]) / self.K[0, 0]
            return out
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
        return cv2.undistortPointsIter(p, self.K, self.dist, None, None, crit).reshape(-1, 2)

    def pixel_of_ray(self, xy: np.ndarray) -> np.ndarray:
        """Distorted pixels of normalised coordinates ``(x/z, y/z)``, shape (n, 2) -> (n, 2)."""
        q = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        return self.project(np.column_stack([q, np.ones(q.shape[0])]))

    # -- files --------------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> None:
        """Write an OpenCV YAML calibration file (see :func:`save_calibration`)."""
        save_calibration(path, self)


def save_calibration(path: str | os.PathLike, cam: CameraModel) -> None:
    """Write ``cam`` as OpenCV YAML.

    Keys: ``image_width``, ``image_height`` (int), ``camera_matrix`` (3x3),
    ``distortion_coefficients`` (1xk), ``avg_reprojection_error`` (px) and
    each ``meta`` entry that is a number or a string.
    """
    p = Path(path)
    if p.parent and not p.parent.exists():
        raise CalibrationFileError(f"{p}: folder {p.parent} does not exist")
    fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_FORMAT_YAML)
    if not fs.isOpened():
        raise CalibrationFileError(f"{p}: cannot open for writing")
    try:
        fs.write("image_width", int(cam.size[0]))
        fs.write("image_height", int(cam.size[1]))
        fs.write("camera_matrix", cam.K)
        fs.write("distortion_coefficients", cam.dist.reshape(1, -1))
        if math.isfinite(cam.rms):
            fs.write("avg_reprojection_error", float(cam.rms))
        for k, v in cam.meta.items():
            if isinstance(v, bool):
                fs.write(k, int(v))
            elif isinstance(v, (int, float, str)):
                fs.write(k, v)
    finally:
        fs.release()


def _mat(fs: cv2.FileStorage, keys: tuple[str, ...]) -> tuple[str | None, np.ndarray | None]:
    for k in keys:
        node = fs.getNode(k)
        if not node.empty():
            m = node.mat()
            if m is None and node.isSeq():
                m = np.array([node.at(i).real() for i in range(node.size())])
            return k, m
    return None, None


def load_calibration(path: str | os.PathLike) -> CameraModel:
    """Read an OpenCV YAML (or XML/JSON) calibration file.

    Parameters
    ----------
    path : path-like
        File with a 3x3 ``camera_matrix`` (also ``cameraMatrix`` or ``K``),
        ``distortion_coefficients`` (also ``dist_coeffs``, ``distCoeffs``,
        ``D``) and ``image_width``/``image_height``.

    Returns
    -------
    CameraModel

    Raises
    ------
    CalibrationFileError
        The file is missing or unreadable, or a key is missing or malformed;
        the message names the key and what was expected.
    """
    p = Path(path)
    if not p.is_file():
        raise CalibrationFileError(f"calibration file {p} does not exist; make one with 'perftime calibrate'")
    try:
        with quiet_opencv():
            fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError):
        raise CalibrationFileError(
            f"calibration file {p}: cannot be parsed as OpenCV YAML, XML or JSON; make one with 'perftime calibrate'"
        ) from None
    if not fs.isOpened():
        raise CalibrationFileError(f"calibration file {p}: cannot be read as OpenCV YAML")
    try:
        kname, K = _mat(fs, MATRIX_KEYS)
        if K is None:
            raise CalibrationFileError(
                f"calibration file {p}: no camera matrix; expected key {MATRIX_KEYS[0]!r} (or {', '.join(MATRIX_KEYS[1:])}) "
                "holding a 3x3 matrix"
            )
        if K.size != 9:
            raise CalibrationFileError(f"calibration file {p}: {kname} has {K.size} numbers; expected a 3x3 matrix")
        dname, D = _mat(fs, DIST_KEYS)
        if D is None:
            raise CalibrationFileError(
                f"calibration file {p}: no distortion coefficients; expected key {DIST_KEYS[0]!r} (or "
                f"{', '.join(DIST_KEYS[1:])}) holding 4, 5, 8, 12 or 14 numbers"
            )
        size = []
        for k in ("image_width", "image_height"):
            node = fs.getNode(k)
            if node.empty() or not node.isReal() and not node.isInt():
                raise CalibrationFileError(f"calibration file {p}: no {k!r}; expected the image size in pixels the calibration is for")
            size.append(int(node.real()))
        rms_node = fs.getNode("avg_reprojection_error")
        rms = float(rms_node.real()) if not rms_node.empty() else math.nan
    finally:
        fs.release()
    try:
        return CameraModel(K.reshape(3, 3), D.ravel(), (size[0], size[1]), rms, {"file": str(p)})
    except CalibrationFileError as exc:
        raise CalibrationFileError(f"calibration file {p}: {exc}") from None

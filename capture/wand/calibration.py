"""Camera calibration from chessboard or ChArUco board views.

Boards are described by :class:`Board` in *squares* (a 10 x 7 chessboard
has 9 x 6 inner corners); :func:`detect_board` finds a board's corners in
one grey image (chessboard: :func:`cv2.findChessboardCorners` then
:func:`cv2.cornerSubPix`; ChArUco: :class:`cv2.aruco.CharucoDetector`
and ``matchImagePoints``), and :func:`calibrate` runs
:func:`cv2.calibrateCamera` over the views found.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import cv2
import numpy as np

from capture.wand.camera import CameraModel
from capture.wand.errors import CalibrationFailedError, WandError
from capture.wand.tracking import aruco_dictionary

MIN_VIEWS = 5


@dataclass(frozen=True)
class Board:
    """A calibration board.

    Parameters
    ----------
    kind : {"chessboard", "charuco"}
    cols, rows : int
        Squares across and down (at least 3 each).
    square : float
        Side of a square in metres.
    marker : float
        ChArUco: side of the markers in metres (default 0.7 of a square).
    dictionary : str
        ChArUco: ArUco dictionary of the markers.
    """

    kind: str = "chessboard"
    cols: int = 10
    rows: int = 7
    square: float = 0.025
    marker: float = 0.0
    dictionary: str = "4X4_50"

    def __post_init__(self) -> None:
        if self.kind not in ("chessboard", "charuco"):
            raise WandError(f"board: kind {self.kind!r}; expected chessboard or charuco")
        if self.cols < 3 or self.rows < 3:
            raise WandError(f"board: {self.cols}x{self.rows} squares; expected at least 3x3")
        if not self.square > 0:
            raise WandError(f"board: square side must be positive metres, got {self.square}")
        if self.kind == "charuco" and not 0 <= self.marker < self.square:
            raise WandError(f"board: ChArUco marker side {self.marker} m must be smaller than the square {self.square} m")

    @property
    def marker_side(self) -> float:
        """ChArUco marker side in metres."""
        return self.marker or 0.7 * self.square

    def charuco(self) -> "cv2.aruco.CharucoBoard":
        """The OpenCV ChArUco board object."""
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square, self.marker_side, aruco_dictionary(self.dictionary))

    def image(self, px_per_square: int = 100, margin: int = 50) -> np.ndarray:
        """A printable image of the board (uint8 grey)."""
        w, h = self.cols * px_per_square, self.rows * px_per_square
        if self.kind == "charuco":
            img = self.charuco().generateImage((w, h), marginSize=0, borderBits=1)
        else:
            yy, xx = np.mgrid[0 : self.rows, 0 : self.cols]
            cells = ((xx + yy) % 2 == 1).astype(np.uint8) * 255
            img = cv2.resize(cells, (w, h), interpolation=cv2.INTER_NEAREST)
        out = np.full((h + 2 * margin, w + 2 * margin), 255, np.uint8)
        out[margin : margin + h, margin : margin + w] = img
        return out


class BoardDetector:
    """Finds a :class:`Board` in grey images.

    Parameters
    ----------
    board : Board
    """

    def __init__(self, board: Board) -> None:
        self.board = board
        if board.kind == "charuco":
            self._cb = board.charuco()
            self._det = cv2.aruco.CharucoDetector(self._cb)
        else:
            pattern = (board.cols - 1, board.rows - 1)
            self.pattern = pattern
            grid = np.zeros((pattern[0] * pattern[1], 3), np.float64)
            grid[:, :2] = np.mgrid[0 : pattern[0], 0 : pattern[1]].T.reshape(-1, 2) * board.square
            self._grid = grid

    def detect(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Board corners in one image.

        Parameters
        ----------
        image : numpy.ndarray
            Grey ``(h, w)`` or BGR ``(h, w, 3)``, uint8.

        Returns
        -------
        (object_points, image_points) or None
            Shapes ``(n, 3)`` metres on the board and ``(n, 2)`` pixels; None
            when the board is not found (ChArUco: fewer than 6 corners).
        """
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        if self.board.kind == "chessboard":
            flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
            ok, corners = cv2.findChessboardCorners(gray, self.pattern, flags=flags)
            if not ok:
                return None
            crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 60, 1e-4)
            corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), crit)
            return self._grid.copy(), corners.reshape(-1, 2).astype(np.float64)
        cc, ids, _, _ = self._det.detectBoard(gray)
        if ids is None or len(ids) < 6:
            return None
        obj, img = self._cb.matchImagePoints(cc, ids)
        return obj.reshape(-1, 3).astype(np.float64), img.reshape(-1, 2).astype(np.float64)


def calibrate(views: Iterable[tuple[np.ndarray, np.ndarray]], size: tuple[int, int], *, meta: dict | None = None) -> CameraModel:
    """Calibrate a camera from board detections.

    Parameters
    ----------
    views : iterable of (object_points, image_points)
        From :meth:`BoardDetector.detect`; shapes ``(n, 3)`` m and ``(n, 2)`` px.
    size : (int, int)
        Image ``(width, height)`` in pixels.
    meta : dict, optional
        Stored in the model (and the file).

    Returns
    -------
    CameraModel
        With :attr:`~CameraModel.rms` the RMS reprojection error in pixels.

    Raises
    ------
    CalibrationFailedError
        Fewer than :data:`MIN_VIEWS` views.
    """
    obj, img = [], []
    for o, i in views:
        obj.append(np.asarray(o, np.float32).reshape(-1, 1, 3))
        img.append(np.asarray(i, np.float32).reshape(-1, 1, 2))
    if len(obj) < MIN_VIEWS:
        raise CalibrationFailedError(
            f"calibration needs the board in at least {MIN_VIEWS} views, found it in {len(obj)}; check the board "
            "size (--cols/--rows count squares), lighting and focus, and show the board at several angles"
        )
    try:
        rms, K, dist, _, _ = cv2.calibrateCamera(obj, img, tuple(int(v) for v in size), None, None)
    except cv2.error as exc:
        raise CalibrationFailedError(f"cv2.calibrateCamera failed: {str(exc).strip().splitlines()[-1]}") from None
    m = dict(meta or {})
    m["views"] = len(obj)
    return CameraModel(K, dist.ravel(), size, float(rms), m)

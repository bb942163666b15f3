"""``wand:`` — the webcam wand: the device, trackers, camera models, calibration and a rendering simulator.

* :mod:`capture.wand.device` — the ``wand:`` device (video source, capture thread, stamping).
* :mod:`capture.wand.tracking` — pure ``frame -> Observation`` trackers
  (ArUco, colour/bright blob), smoothing.
* :mod:`capture.wand.camera` — intrinsics and OpenCV YAML calibration files.
* :mod:`capture.wand.calibration` — chessboard / ChArUco calibration.
* :mod:`capture.wand.sim` — the simulator: a virtual camera that renders the wand.
"""

from capture.wand.camera import CameraModel, load_calibration, save_calibration
from capture.wand.errors import CalibrationFailedError, CalibrationFileError, MarkerNeverSeenError, VideoSourceError, WandError
from capture.wand.tracking import ArucoTracker, BlobTracker, Observation, WindowSmoother

__all__ = [
    "ArucoTracker",
    "BlobTracker",
    "CameraModel",
    "CalibrationFailedError",
    "CalibrationFileError",
    "MarkerNeverSeenError",
    "Observation",
    "VideoSourceError",
    "WandError",
    "WindowSmoother",
    "load_calibration",
    "save_calibration",
]

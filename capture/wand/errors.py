"""Errors of the webcam wand, all in the :class:`~capture.errors.CaptureError` family."""

from __future__ import annotations

from capture.errors import CaptureError, DeviceNotFoundError


class WandError(CaptureError):
    """Something about the wand (tracker, camera, video, calibration) is wrong."""


class CalibrationFileError(WandError):
    """A calibration file is missing, unreadable, or lacks the expected keys."""


class VideoSourceError(WandError, DeviceNotFoundError):
    """A camera cannot be opened or a video file cannot be decoded."""


class MarkerNeverSeenError(WandError):
    """The whole stream ended without one frame in which the marker was found."""


class CalibrationFailedError(WandError):
    """Board calibration could not run (too few views with the board found)."""

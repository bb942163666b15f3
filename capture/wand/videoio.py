"""Opening cameras and video files quietly.

OpenCV and FFmpeg print their own warnings to stderr when a camera or a
file cannot be opened ("can't open camera by index", "moov atom not
found"); perftime reports such failures as one line of its own, so these
are silenced while opening.  Set ``OPENCV_FFMPEG_LOGLEVEL`` yourself (e.g.
``24`` for warnings) to see FFmpeg's messages when debugging.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator

import cv2

# must be set before FFmpeg is first used in the process; a user's own setting wins
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")


@contextmanager
def quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's log while the block runs (restored afterwards)."""
    log = getattr(getattr(cv2, "utils", None), "logging", None)
    if log is None:
        yield
        return
    old = log.getLogLevel()
    log.setLogLevel(log.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        log.setLogLevel(old)


def open_video_capture(source: int | str) -> "cv2.VideoCapture":
    """``cv2.VideoCapture(source)`` without OpenCV's or FFmpeg's console noise (check ``isOpened()``)."""
    with quiet_opencv():
        return cv2.VideoCapture(source)

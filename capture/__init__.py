"""Capture: one timestamped sample stream from any input device.

``capture`` knows nothing about animation.  Every device driver turns its raw
input (bytes, events, frames) into batches of :data:`SAMPLE_DTYPE` records.
"""

from capture.samples import (
    SAMPLE_DTYPE,
    FLAG_IN_RANGE,
    FLAG_CONTACT,
    FLAG_ERASER,
    FLAG_VALID,
    empty_samples,
    make_samples,
)

__all__ = [
    "SAMPLE_DTYPE",
    "FLAG_IN_RANGE",
    "FLAG_CONTACT",
    "FLAG_ERASER",
    "FLAG_VALID",
    "empty_samples",
    "make_samples",
]

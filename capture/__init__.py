"""Capture: one timestamped sample stream from any input device.

``capture`` knows nothing about animation.  Every device driver turns its raw
input (bytes, events, frames) into batches of :data:`SAMPLE_DTYPE` records;
:func:`open_device` opens any of them by URL.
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
from capture.errors import CaptureError, DeviceURLError, DeviceNotFoundError, DeviceDisconnectedError, DeviceStateError
from capture.info import Capabilities, DeviceInfo, UNITS
from capture.clock import HostClock, ClockMapping, ClockFit, StreamMonitor, StreamStats, fit_lower_envelope
from capture.device import Device, Option, URL_GRAMMAR, split_url
from capture.registry import open_device, register_scheme, unregister_scheme, known_schemes, scheme_class

__all__ = [
    "SAMPLE_DTYPE",
    "FLAG_IN_RANGE",
    "FLAG_CONTACT",
    "FLAG_ERASER",
    "FLAG_VALID",
    "empty_samples",
    "make_samples",
    "CaptureError",
    "DeviceURLError",
    "DeviceNotFoundError",
    "DeviceDisconnectedError",
    "DeviceStateError",
    "Capabilities",
    "DeviceInfo",
    "UNITS",
    "HostClock",
    "ClockMapping",
    "ClockFit",
    "StreamMonitor",
    "StreamStats",
    "fit_lower_envelope",
    "Device",
    "Option",
    "URL_GRAMMAR",
    "split_url",
    "open_device",
    "register_scheme",
    "unregister_scheme",
    "known_schemes",
    "scheme_class",
]

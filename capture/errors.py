"""The exception family of :mod:`capture`.

Every error raised on purpose by :mod:`capture` is a :class:`CaptureError`;
the command line prints its message as the reason and exits with status 2.
Messages say what was wrong, what was expected and, where it helps, what to
try.
"""

from __future__ import annotations


class CaptureError(Exception):
    """A device could not be opened, configured or read."""


class DeviceURLError(CaptureError, ValueError):
    """A device URL is malformed, names an unknown scheme or has a bad option."""


class DeviceNotFoundError(CaptureError):
    """The URL is well formed but the device it names is not there."""


class DeviceDisconnectedError(CaptureError):
    """The device went away while it was open (unplugged, window closed)."""


class DeviceStateError(CaptureError):
    """An operation needs the device open (or closed) and it is not."""

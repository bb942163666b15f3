"""The exception family of :mod:`capture.hid`.

Everything :mod:`capture.hid` raises on purpose derives from
:class:`HidError`, itself a :class:`capture.errors.CaptureError`, so the
command line reports it like any other capture error.  Parser and decoder
errors carry the byte offset where the input went wrong.
"""

from __future__ import annotations

from capture.errors import CaptureError


class HidError(CaptureError):
    """A HID tablet, descriptor, report, profile or capture file could not be used."""


class DescriptorError(HidError, ValueError):
    """A HID report descriptor is malformed or truncated.

    Attributes
    ----------
    offset : int or None
        Byte offset in the descriptor where the problem was found.
    """

    def __init__(self, message: str, offset: int | None = None) -> None:
        self.offset = offset
        super().__init__(message if offset is None else f"report descriptor byte {offset}: {message}")


class ReportError(HidError, ValueError):
    """An input report has the wrong length or report id for its layout.

    Attributes
    ----------
    offset : int or None
        Byte offset in the report (0 = the report-id byte) where it went wrong.
    """

    def __init__(self, message: str, offset: int | None = None) -> None:
        self.offset = offset
        super().__init__(message if offset is None else f"report byte {offset}: {message}")


class ProfileError(HidError):
    """The tablet profile data file (``profiles.json``) is malformed."""


class CaptureFileError(HidError):
    """A hid-recorder capture file cannot be read at all (no descriptor, unreadable)."""


class HidAccessError(HidError):
    """The operating system refuses access to a HID device, or the wrong ``hid`` package is installed."""

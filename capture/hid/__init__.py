"""``hid:`` — pen tablets over HID: the transport, pure parsing and decoding, profiles, captures, the simulator.

- :mod:`capture.hid.device` — the ``hid:`` device (hidapi I/O, threads, reconnects);
- :mod:`capture.hid.access` — loading the right ``hid`` module, udev rules and advice when a tablet cannot be opened;
- :mod:`capture.hid.descriptor` — HID report descriptor parser (bytes → fields);
- :mod:`capture.hid.layout` — pen layouts: where each value sits in a report, from a descriptor or a profile;
- :mod:`capture.hid.pen` — the report decoder (bytes → samples in mm), pen states and strokes;
- :mod:`capture.hid.vendor` — vendor-mode report layouts (Huion v2, XP-Pen) the descriptor does not describe;
- :mod:`capture.hid.profiles` — known tablets as data (``profiles.json``);
- :mod:`capture.hid.quirks` — ways real tablets depart from their descriptors, as data (``quirks.json``);
- :mod:`capture.hid.uclogic` — the UC-Logic / Huion protocol: pen parameters from USB string descriptors;
- :mod:`capture.hid.recording` — hid-recorder captures (read, write, decode);
- :mod:`capture.hid.sim` — the simulator: a fake hidapi device from a real descriptor;
- :mod:`capture.hid.errors` — the exception family (all :class:`~capture.errors.CaptureError`).

Only :mod:`capture.hid.device` opens a device; every other module is pure.
"""

from capture.hid.descriptor import Field, Report, ReportDescriptor, parse_descriptor
from capture.hid.errors import CaptureFileError, DescriptorError, HidAccessError, HidError, ProfileError, ReportError
from capture.hid.layout import PenLayout, layouts_from_descriptor
from capture.hid.pen import PenDecoder, pen_states, strokes, transitions
from capture.hid.profiles import Profile, find_profile, load_profiles
from capture.hid.recording import HidCapture, decode_capture, read_capture, write_capture

__all__ = [
    "Field",
    "Report",
    "ReportDescriptor",
    "parse_descriptor",
    "HidError",
    "DescriptorError",
    "ReportError",
    "ProfileError",
    "CaptureFileError",
    "HidAccessError",
    "PenDecoder",
    "PenLayout",
    "layouts_from_descriptor",
    "pen_states",
    "strokes",
    "transitions",
    "Profile",
    "find_profile",
    "load_profiles",
    "HidCapture",
    "decode_capture",
    "read_capture",
    "write_capture",
]

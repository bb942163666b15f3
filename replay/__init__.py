"""Recording and replaying performances.

- :mod:`replay.csvfile`: CSV performances (read, write; written by :func:`atomicio.write_atomic`)
- :mod:`replay.native`: the native, versioned, append-only recording format
- :mod:`replay.recorder`: :class:`Recorder`, which appends a stream as it arrives
- :mod:`replay.convert`: native <-> CSV
- :mod:`replay.device`: the ``replay:`` device scheme
- :mod:`replay.load`: :func:`load_performance` for the retiming step
"""

from replay.csvfile import read_performance_csv, write_performance_csv
from replay.errors import ReplayError
from replay.native import Recording, read_recording, write_recording, make_header, is_native
from replay.recorder import Recorder
from replay.convert import convert, read_any
from replay.load import load_performance

__all__ = [
    "read_performance_csv",
    "write_performance_csv",
    "ReplayError",
    "Recording",
    "read_recording",
    "write_recording",
    "make_header",
    "is_native",
    "Recorder",
    "convert",
    "read_any",
    "load_performance",
]

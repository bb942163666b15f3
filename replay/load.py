"""Load any performance file the retiming step accepts."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from replay.csvfile import read_csv_header, read_performance_csv
from replay.errors import ReplayError
from replay.native import is_native, read_recording


def load_performance(path: str | os.PathLike) -> tuple[np.ndarray, dict[str, Any]]:
    """Read a performance from a CSV file or a native recording.

    Parameters
    ----------
    path : path-like
        A ``.csv`` performance, or a native recording (recognised by its
        first bytes, whatever its name; ``.perf`` by convention).

    Returns
    -------
    samples : numpy.ndarray
        Shape ``(n,)``, ``n >= 2``, dtype ``SAMPLE_DTYPE``.  Times are in
        seconds of animation time: a recording made at a slowed-down
        playback speed has had its times multiplied by that speed.  Samples
        without a position (``x`` or ``y`` NaN: pen out of range) are left
        out; ``meta["dropped_invalid"]`` counts them.
    meta : dict
        ``format`` (``"csv"`` or ``"perftime-recording"``), ``path``,
        ``playback_speed`` (1.0 when unknown: times were multiplied by it),
        and for recordings ``header``, ``device``, ``complete``,
        ``truncated`` and ``problem`` (why the file was cut, or None).

    Raises
    ------
    ReplayError
        Unknown format, unreadable or corrupt file, fewer than two samples.
    """
    p = Path(path)
    if p.is_dir():
        raise ReplayError(f"{p}: is a folder; expected a performance file (.csv or a .perf recording)")
    if p.suffix.lower() == ".csv" and not is_native(p):
        s = read_performance_csv(p)
        header = read_csv_header(p)
        speed = float((header or {}).get("playback_speed", 1.0))
        if not speed > 0:
            raise ReplayError(f"{p}: header playback_speed {speed!r} is not a positive number")
        meta: dict[str, Any] = {"format": "csv", "path": str(p)}
        if header is not None:
            meta["header"] = header
            meta["device"] = header.get("device", {})
    else:
        rec = read_recording(p)  # names what is wrong: missing, empty, not a recording, future version
        speed = rec.playback_speed
        if not (isinstance(speed, (int, float)) and speed > 0):
            raise ReplayError(f"{p}: header playback_speed {speed!r} is not a positive number")
        s = rec.samples
        meta = {
            "format": "perftime-recording",
            "path": str(p),
            "header": rec.header,
            "device": rec.header.get("device", {}),
            "complete": rec.complete,
            "truncated": rec.truncated,
            "problem": rec.problem,
        }
    ok = np.isfinite(s["x"]) & np.isfinite(s["y"])
    meta["dropped_invalid"] = int((~ok).sum())
    s = s[ok]
    if s.shape[0] < 2:
        raise ReplayError(f"{p}: {s.shape[0]} sample(s) with a position; a performance needs at least 2")
    meta["playback_speed"] = float(speed)
    if speed != 1.0:
        s = s.copy()
        s["t"] = s["t"] * speed
    return s, meta

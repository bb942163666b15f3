"""Load any performance file the retiming step accepts."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from replay.csvfile import read_performance_csv
from replay.errors import ReplayError


def load_performance(path: str | os.PathLike) -> tuple[np.ndarray, dict[str, Any]]:
    """Read a performance from a CSV file (or a native recording, when supported).

    Parameters
    ----------
    path : path-like
        ``.csv`` performance.

    Returns
    -------
    samples : numpy.ndarray
        Shape ``(n,)``, dtype ``SAMPLE_DTYPE``.  Times are in seconds of
        animation time: a recording made at a slowed-down playback speed
        has had its times multiplied by that speed.
    meta : dict
        What is known of the source (``format``, and for recordings the
        header's fields).
    """
    p = Path(path)
    if p.suffix.lower() == ".csv":
        return read_performance_csv(p), {"format": "csv", "path": str(p)}
    raise ReplayError(f"{p}: unknown performance format {p.suffix!r}; expected a .csv file with columns t,x,y")

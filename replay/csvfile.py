"""Performances as CSV files.

A performance CSV has a header line naming its columns, then one sample per
line.  Required columns: ``t`` (seconds, any origin), ``x`` and ``y``
(viewport pixels, origin top-left, y down).  Optional: ``z`` and
``pressure`` (0..1), and the other sample fields ``device_t``, ``tilt_x``,
``tilt_y`` (numbers) and ``buttons``, ``flags`` (non-negative integers),
which a full export (``columns="all"``) writes.  An empty cell in an
optional column means "unknown" (NaN); ``x`` and ``y`` may be empty only
in rows whose ``flags`` lack ``FLAG_VALID``.  Other columns are ignored.
Lines starting with ``#`` are comments; a first comment line
``# perftime-recording {JSON}`` carries a native recording's header (see
:func:`read_csv_header`).
"""

from __future__ import annotations

import csv
import io
import math
import os
from pathlib import Path

import numpy as np

from atomicio import write_atomic
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE, empty_samples
from replay.errors import ReplayError

REQUIRED = ("t", "x", "y")
OPTIONAL = ("z", "pressure")
EXTRA = ("device_t", "tilt_x", "tilt_y", "buttons", "flags")
INTEGER = ("buttons", "flags")
ALL_COLUMNS = ("t", "device_t", "x", "y", "z", "pressure", "tilt_x", "tilt_y", "buttons", "flags")
HEADER_PREFIX = "# perftime-recording "


def read_csv_header(path: str | os.PathLike) -> dict | None:
    """The recording header carried in a CSV's first ``# perftime-recording {JSON}`` line, or None.

    Raises
    ------
    ReplayError
        The line is there but its JSON is broken.
    """
    import json

    p = Path(path)
    try:
        with open(p, encoding="utf-8-sig") as fh:
            first = fh.readline()
    except FileNotFoundError:
        raise ReplayError(f"{p}: no such performance file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReplayError(f"{p}: cannot read performance CSV ({exc})") from None
    if not first.startswith(HEADER_PREFIX):
        return None
    try:
        header = json.loads(first[len(HEADER_PREFIX):])
    except json.JSONDecodeError as exc:
        raise ReplayError(f"{p}: line 1: broken perftime-recording header ({exc})") from None
    if not isinstance(header, dict):
        raise ReplayError(f"{p}: line 1: perftime-recording header is not a JSON object")
    return header


def read_performance_csv(path: str | os.PathLike, *, min_samples: int = 2) -> np.ndarray:
    """Read a performance CSV into samples.

    Parameters
    ----------
    path : path-like
        The CSV file.
    min_samples : int
        Fewest samples accepted.

    Returns
    -------
    numpy.ndarray
        Shape ``(n,)``, dtype :data:`capture.samples.SAMPLE_DTYPE`; ``t`` in
        seconds, ``x``/``y`` in pixels, ``z``/``pressure`` NaN when absent.

    Raises
    ------
    ReplayError
        Missing file or columns, text in a numeric field, NaN or infinite
        values, timestamps that go backwards, too few samples.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ReplayError(f"{p}: no such performance file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ReplayError(f"{p}: cannot read performance CSV ({exc})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ReplayError(f"{p}: empty performance CSV; expected a header 't,x,y[,z][,pressure]' and samples")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = [h.strip().lower() for h in next(reader)]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ReplayError(
            f"{p}: header {','.join(header)!r} lacks column(s) {', '.join(missing)}; "
            "expected a header 't,x,y' with optional 'z', 'pressure'"
        )
    cols = {name: header.index(name) for name in REQUIRED + OPTIONAL + EXTRA if name in header}
    has_flags = "flags" in cols
    rows: list[list[float]] = []
    for lineno, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        vals = []
        for name, idx in cols.items():
            if idx >= len(row):
                raise ReplayError(f"{p}: data line {lineno}: missing value for column {name!r}")
            cell = row[idx].strip()
            if cell == "" and (name not in ("t",) + INTEGER) and (name not in REQUIRED or has_flags):
                vals.append(math.nan)
                continue
            try:
                v = float(int(cell)) if name in INTEGER else float(cell)
            except ValueError:
                kind = "a non-negative integer" if name in INTEGER else "a number"
                raise ReplayError(
                    f"{p}: data line {lineno}: column {name!r} holds {cell!r}, expected {kind}"
                ) from None
            if not math.isfinite(v):
                raise ReplayError(f"{p}: data line {lineno}: column {name!r} is {cell}, expected a finite number")
            if name in INTEGER and not 0 <= v < 2**32:
                raise ReplayError(f"{p}: data line {lineno}: column {name!r} is {cell}, expected a non-negative integer")
            vals.append(v)
        rows.append(vals)
    if len(rows) < min_samples:
        raise ReplayError(f"{p}: {len(rows)} sample(s); a performance needs at least {min_samples}")
    arr = np.asarray(rows, dtype=np.float64).reshape(len(rows), len(cols))
    names = list(cols)
    out = empty_samples(arr.shape[0])
    for j, name in enumerate(names):
        out[name] = arr[:, j]
    if has_flags:
        bad = ~np.isfinite(out["x"]) | ~np.isfinite(out["y"])
        bad &= (out["flags"] & FLAG_VALID) != 0
        if bad.any():
            k = int(np.argmax(bad))
            raise ReplayError(f"{p}: sample {k + 1} has flags marking it valid but no x/y; expected numbers in x and y")
    dt = np.diff(out["t"])
    if np.any(dt < 0):
        k = int(np.argmax(dt < 0))
        raise ReplayError(
            f"{p}: time goes backwards at sample {k + 2} ({out['t'][k]:.6f} s then {out['t'][k + 1]:.6f} s); "
            "expected non-decreasing t"
        )
    if not has_flags:
        flags = FLAG_VALID | FLAG_IN_RANGE
        out["flags"] = flags
        if "pressure" in cols:
            out["flags"] = np.where(out["pressure"] > 0, flags | FLAG_CONTACT, flags)
    return out


def write_performance_csv(
    path: str | os.PathLike,
    samples: np.ndarray,
    *,
    overwrite: bool = False,
    columns: str = "auto",
    header: dict | None = None,
) -> None:
    """Write samples as a performance CSV, atomically.

    Parameters
    ----------
    path : path-like
        Output file; refused if it exists unless ``overwrite``.
    samples : numpy.ndarray
        Shape ``(n,)``, dtype :data:`SAMPLE_DTYPE`.
    overwrite : bool
        Replace an existing file.
    columns : {"auto", "all"}
        ``auto``: ``t,x,y`` plus ``z`` and ``pressure`` when some value is
        not NaN.  ``all``: every sample field (a lossless export).
    header : dict, optional
        A recording header to carry as a first ``# perftime-recording`` line.

    Notes
    -----
    Floats are written with ``repr`` (shortest exact form), so reading the
    file back gives the same float64 values; NaN is written as an empty cell.
    """
    import json

    p = Path(path)
    if p.exists() and not overwrite:
        raise ReplayError(f"{p}: exists; refusing to overwrite (choose another name or pass --force)")
    s = np.asarray(samples)
    if s.dtype != SAMPLE_DTYPE:
        raise ReplayError(f"samples: expected dtype SAMPLE_DTYPE, got {s.dtype}")
    if columns == "all":
        names = list(ALL_COLUMNS)
    elif columns == "auto":
        names = ["t", "x", "y"] + [n for n in OPTIONAL if np.any(np.isfinite(s[n]))]
    else:
        raise ReplayError(f"columns: expected 'auto' or 'all', got {columns!r}")
    buf = io.StringIO()
    if header is not None:
        buf.write(HEADER_PREFIX + json.dumps(header, allow_nan=False, sort_keys=True, separators=(",", ":")) + "\n")
    buf.write(",".join(names) + "\n")
    cols = []
    for n in names:
        col = s[n]
        if n in INTEGER:
            cols.append([str(int(v)) for v in col])
        else:
            cols.append(["" if v != v else repr(v) for v in col.astype(np.float64).tolist()])
    for row in zip(*cols):
        buf.write(",".join(row) + "\n")
    try:
        write_atomic(p, buf.getvalue(), overwrite=overwrite)
    except FileExistsError:  # appeared while the rows were being formatted
        raise ReplayError(f"{p}: exists; refusing to overwrite (choose another name or pass --force)") from None

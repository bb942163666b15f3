"""Convert between native recordings and CSV performances."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from capture.info import DeviceInfo
from replay.csvfile import read_csv_header, read_performance_csv, write_performance_csv
from replay.errors import ReplayError
from replay.native import Recording, is_native, make_header, read_recording, write_recording


def output_format(path: str | os.PathLike) -> str:
    """``"csv"`` for a ``.csv`` name, ``"native"`` for ``.perf``; :class:`ReplayError` otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix == ".perf":
        return "native"
    raise ReplayError(f"{path}: cannot tell the output format from {suffix or 'no extension'!r}; name it .csv or .perf")


def is_hid_recording(path: str | os.PathLike) -> bool:
    """Whether a file looks like a hid-recorder text capture (``R:`` descriptor and ``E:`` event lines)."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(65536)
    except OSError:
        return False
    lines = [ln.strip() for ln in head.decode("latin-1").splitlines()]
    return any(ln.startswith("R:") for ln in lines) and any(ln.startswith("E:") for ln in lines)


def read_any(path: str | os.PathLike) -> Recording:
    """Read a native recording, a CSV performance or a hid-recorder capture as a :class:`Recording`.

    Times are as stored (a hid-recorder capture's from its first event).
    """
    p = Path(path)
    if not is_native(p) and is_hid_recording(p):
        from capture.hid.recording import decode_capture

        samples, about = decode_capture(p)
        info = DeviceInfo(scheme="hid", name=str(about.get("name") or p.name), url=str(p),
                          units=str(about.get("units") or "mm"), dims=2,
                          vendor_id=about.get("vendor_id"), product_id=about.get("product_id"),
                          has_pressure=bool(np.isfinite(samples["pressure"]).any()),
                          has_tilt=bool(np.isfinite(samples["tilt_x"]).any()),
                          timestamp_source="host")
        header = make_header(info.to_dict(), extra={"imported_from": str(p), "hid_capture": {
            k: about[k] for k in ("reports", "ignored", "rejected", "bad_lines", "layout", "profile", "field_units", "size_source",
                                  "layouts", "quirks", "ignored_ids", "warnings", "learned", "notes") if k in about}})
        return Recording(str(p), header, samples, complete=True, truncated=False)
    if is_native(p) or p.suffix.lower() != ".csv":
        return read_recording(p)  # names what is wrong: missing, empty, not a recording, version...
    samples = read_performance_csv(p, min_samples=0)
    header = read_csv_header(p)
    if header is None:
        dims = 3 if (samples.shape[0] and (samples["z"] == samples["z"]).any()) else 2
        info = DeviceInfo(scheme="csv", name=p.name, url=str(p), units="pixels", dims=dims)
        header = make_header(info.to_dict(), extra={"imported_from": str(p)})
        # a plain CSV says nothing of when or by what it was made: no invented creation time or writer
        for key in ("created", "writer"):
            header.pop(key, None)
        header["source_format"] = "csv"
    else:
        header = dict(header, source_format="csv")
    return Recording(str(p), header, samples, complete=True, truncated=False)


def convert(src: str | os.PathLike, dst: str | os.PathLike, *, overwrite: bool = False) -> dict[str, Any]:
    """Convert a recording or performance to the format ``dst``'s name says.

    Parameters
    ----------
    src : path-like
        Native recording or CSV performance.
    dst : path-like
        ``.csv`` (every sample field plus the header as a comment: lossless)
        or ``.perf``.  Written atomically; never the input.
    overwrite : bool
        Replace an existing ``dst``.

    Returns
    -------
    dict
        ``samples`` written, ``truncated`` (the input was cut off), ``problem``.
    """
    s, d = Path(src), Path(dst)
    if d.is_dir():
        raise ReplayError(f"{d}: is a folder; expected a file name ending in .csv or .perf")
    fmt = output_format(d)
    if not d.parent.is_dir():
        raise ReplayError(f"{d}: the folder {d.parent} does not exist")
    if d.exists():
        if s.exists() and os.path.samefile(s, d):
            raise ReplayError(f"{d}: is the input file; refusing to overwrite an input")
        if not overwrite:
            raise ReplayError(f"{d}: exists; refusing to overwrite (choose another name or pass --force)")
    rec = read_any(s)
    header = dict(rec.header)
    if rec.truncated:
        header.setdefault("extra", {})
        header["extra"] = dict(header["extra"], source_truncated=rec.problem)
    if fmt == "csv":
        write_performance_csv(d, rec.samples, overwrite=overwrite, columns="all", header=header)
    else:
        write_recording(d, rec.samples, header, overwrite=overwrite, end={"reason": f"converted from {s.name}"})
    return {"samples": int(rec.samples.shape[0]), "truncated": rec.truncated, "problem": rec.problem}

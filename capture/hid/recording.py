"""Read and write hid-recorder captures (the hid-tools text format).

A capture is text, one record per line::

    D: 0                                  device number (a new device section)
    R: 110 05 01 09 02 a1 01 ...          report descriptor: length then bytes (hex)
    N: WACOM FT-0203-UV1.4-2              device name
    P: usb-0000:00:1d.0-1.8/input0        physical path
    I: 3 056a 0061                        bus, vendor id, product id (hex)
    E: 0.007978 8 63 00 00 00 00 00 00 00 event: seconds.micros, length, report bytes

Lines starting with ``#`` are comments.  :func:`read_capture` skips and
counts lines it cannot read (a broken line never stops the read);
:func:`write_capture` writes the same format so a raw take can be decoded
again later or attached to a bug report.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any, Iterable

import numpy as np

from capture.hid.errors import CaptureFileError, ReportError


@dataclass
class HidCapture:
    """One device's section of a hid-recorder capture.

    Attributes
    ----------
    descriptor : bytes
        The report descriptor.
    name, phys : str
        Device name and physical path.
    bus, vendor_id, product_id : int
        From the ``I:`` line (0 when absent).
    times : numpy.ndarray, shape (n,)
        Event times in seconds (as recorded).
    reports : list of bytes
        Report bytes of each event.
    bad_lines : int
        Lines skipped because they could not be read.
    problems : list of str
        The first few skipped lines with the reason (line number first).
    strings : dict of int to bytes
        USB string descriptors perftime read from the device (the UC-Logic
        pen parameters), from ``# perftime string N: hex`` comment lines.
    """

    descriptor: bytes = b""
    name: str = ""
    phys: str = ""
    bus: int = 0
    vendor_id: int = 0
    product_id: int = 0
    times: np.ndarray = field(default_factory=lambda: np.empty(0))
    reports: list[bytes] = field(default_factory=list)
    bad_lines: int = 0
    problems: list[str] = field(default_factory=list)
    strings: dict[int, bytes] = field(default_factory=dict)


_STRING_LINE = re.compile(r"#\s*perftime string (\d+):\s*([0-9a-fA-F ]*)$")


def _hexbytes(tokens: list[str]) -> bytes:
    return bytes(int(t, 16) for t in tokens)


def parse_capture(text: str, *, device: int = 0) -> HidCapture:
    """Parse capture text; see :func:`read_capture`."""
    sections: dict[int, HidCapture] = {}
    cur: HidCapture | None = None
    times: dict[int, list[float]] = {}
    cur_no = 0
    bad: list[tuple[int, str]] = []

    def select(no: int) -> HidCapture:
        nonlocal cur_no
        cur_no = no
        if no not in sections:
            sections[no] = HidCapture()
            times[no] = []
        return sections[no]

    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            m = _STRING_LINE.match(s)
            if m:
                try:
                    sec = cur if cur is not None else select(0)
                    cur = sec
                    sec.strings[int(m.group(1))] = _hexbytes(m.group(2).split())
                except ValueError as exc:
                    bad.append((lineno, f"string line: {exc}"))
            continue
        tag, _, rest = s.partition(":")
        rest = rest.strip()
        try:
            if tag == "D":  # device number: later D: lines with the same number continue its section
                cur = select(int(rest.split()[0]))
            elif tag in ("R", "N", "P", "I", "E") and cur is None:
                cur = select(0)
            if tag == "R":
                tok = rest.split()
                n = int(tok[0])
                data = _hexbytes(tok[1:])
                if len(data) != n:
                    raise ValueError(f"descriptor length {n} but {len(data)} bytes")
                cur.descriptor = data  # type: ignore[union-attr]
            elif tag == "N":
                cur.name = rest  # type: ignore[union-attr]
            elif tag == "P":
                cur.phys = rest  # type: ignore[union-attr]
            elif tag == "I":
                b, v, p = rest.split()[:3]
                cur.bus, cur.vendor_id, cur.product_id = int(b, 16), int(v, 16), int(p, 16)  # type: ignore[union-attr]
            elif tag == "E":
                tok = rest.split()
                t = float(tok[0])
                n = int(tok[1])
                data = _hexbytes(tok[2:])
                if len(data) != n or n == 0:
                    raise ValueError(f"event length {n} but {len(data)} bytes")
                if not np.isfinite(t):
                    raise ValueError("time is not finite")
                cur.reports.append(data)  # type: ignore[union-attr]
                times[cur_no].append(t)
            elif tag not in ("D",):
                raise ValueError(f"unknown record type {tag!r}")
        except (ValueError, IndexError, AttributeError) as exc:
            bad.append((lineno, str(exc)))
    if not sections:
        raise CaptureFileError("no device in the capture: expected hid-recorder lines (D:, R:, N:, I:, E:)")
    if device not in sections:
        raise CaptureFileError(f"capture holds device(s) {sorted(sections)}; device {device} does not exist")
    cap = sections[device]
    cap.times = np.asarray(times[device], dtype=np.float64)
    cap.bad_lines = len(bad)
    cap.problems = [f"line {n}: {why}" for n, why in bad[:10]]
    if not cap.descriptor:
        raise CaptureFileError("capture device section has no readable R: (report descriptor) line")
    return cap


def read_capture(path: str | os.PathLike, *, device: int = 0) -> HidCapture:
    """Read a hid-recorder capture file.

    Parameters
    ----------
    path : path-like
        The capture.
    device : int
        Which device (the number on ``D:`` lines) to read.

    Returns
    -------
    HidCapture
        Bad lines are skipped and counted in ``bad_lines``.

    Raises
    ------
    CaptureFileError
        The file cannot be read or holds no device with a descriptor.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise CaptureFileError(f"{p}: cannot read the capture ({exc})") from None
    try:
        return parse_capture(text, device=device)
    except CaptureFileError as exc:
        raise CaptureFileError(f"{p}: {exc}") from None


def write_capture(
    out: IO[str],
    descriptor: bytes,
    events: Iterable[tuple[float, bytes]],
    *,
    name: str = "",
    phys: str = "",
    bus: int = 3,
    vendor_id: int = 0,
    product_id: int = 0,
    strings: dict[int, bytes] | None = None,
) -> int:
    """Write a capture in the hid-recorder format; returns the number of events.

    Parameters
    ----------
    out : text file
        Where to write.
    descriptor : bytes
        The report descriptor.
    events : iterable of (float, bytes)
        Time in seconds and report bytes.
    strings : dict of int to bytes, optional
        USB string descriptors read from the device (UC-Logic pen
        parameters), written as ``# perftime string N: hex`` comments that
        hid-tools ignores and :func:`read_capture` reads back.
    """
    out.write("D: 0\n")
    for idx, raw in sorted((strings or {}).items()):
        out.write(f"# perftime string {idx}: {bytes(raw).hex(' ')}\n")
    out.write(f"R: {len(descriptor)} {descriptor.hex(' ')}\n")
    out.write(f"N: {name}\n")
    out.write(f"P: {phys}\n")
    out.write(f"I: {bus:x} {vendor_id:04x} {product_id:04x}\n")
    n = 0
    for t, data in events:
        out.write(f"E: {t:.6f} {len(data)} {bytes(data).hex(' ')}\n")
        n += 1
    return n


__all__ = ["HidCapture", "read_capture", "parse_capture", "write_capture"]


def decode_capture(path: str | os.PathLike, *, device: int = 0) -> tuple[np.ndarray, dict]:
    """Decode a hid-recorder capture into samples, offline (for ``perftime convert``).

    The pen layout comes from the capture's own descriptor, or from a
    profile (:mod:`capture.hid.profiles`) matching its ``I:`` ids.

    Parameters
    ----------
    path : path-like
        The capture.
    device : int
        Device number (``D:``) in the capture.

    Returns
    -------
    samples : numpy.ndarray
        Shape ``(n,)``, dtype SAMPLE_DTYPE, one per pen report; ``t`` is the
        capture's time in seconds from its first event.
    about : dict
        ``name``, ``vendor_id``, ``product_id``, ``units`` (of X/Y),
        ``field_units`` (unit of each sample field), ``size_source`` (where
        the millimetres come from; "" in counts), ``width``, ``height``,
        ``layout`` (its source), ``layouts`` (per report id: units, source,
        quirks), ``quirks`` (entries of :mod:`capture.hid.quirks` applied),
        ``profile`` (id or None), ``reports``, ``ignored`` (other report
        ids), ``ignored_ids`` (per id), ``rejected`` (wrong length),
        ``warnings`` (values past a declared maximum), ``learned`` (the
        ranges learned from them), ``bad_lines``.

    Raises
    ------
    CaptureFileError
        Unreadable capture; neither its descriptor nor a profile describes a
        pen; or reports came but every one was ignored (the message names the
        report ids seen and the ones expected).
    """
    from capture.hid.descriptor import parse_descriptor
    from capture.hid.errors import DescriptorError
    from capture.hid.pen import PenDecoder
    from capture.hid.profiles import find_profile
    from capture.hid.quirks import resolve_layouts

    cap = read_capture(path, device=device)
    prof = find_profile(cap.vendor_id, cap.product_id) if cap.vendor_id else None
    layouts = []
    applied: list = []
    if prof is not None and prof.pen_layout() is not None:
        layouts = [prof.pen_layout()]
    else:
        try:
            desc = parse_descriptor(cap.descriptor)
        except DescriptorError as exc:
            raise CaptureFileError(f"{path}: the capture's report descriptor is malformed ({exc})") from None
        layouts, applied = resolve_layouts(desc, cap.vendor_id, cap.product_id, profile=prof)
    dec: Any = None
    if not layouts:
        dec = _uclogic_decoder(cap)
    if not layouts and dec is None:
        raise CaptureFileError(
            f"{path}: neither the capture's descriptor nor a profile for {cap.vendor_id:04x}:{cap.product_id:04x} describes a pen"
        )
    dec = dec or PenDecoder(layouts, allow_padding=True)
    t = cap.times - (cap.times[0] if cap.times.shape[0] else 0.0)
    samples = dec.decode(cap.reports, t, strict=False)
    problem = dec.empty_take_problem()
    if problem is not None:
        raise CaptureFileError(f"{path}: no pen sample: {problem}")
    lay = dec.primary if isinstance(dec, PenDecoder) else dec.summary()
    about = {
        "name": cap.name,
        "vendor_id": cap.vendor_id,
        "product_id": cap.product_id,
        "units": lay.units,
        "field_units": lay.field_units(),
        "size_source": lay.size_source,
        "width": lay.width,
        "height": lay.height,
        "layout": lay.source,
        "layouts": {str(rid): {"units": l.units, "source": l.source, "size_source": l.size_source, "quirks": list(l.quirks)}
                    for rid, l in (dec.layouts.items() if isinstance(dec, PenDecoder) else [(lay.report_id, lay)])},
        "quirks": [q.id for q in applied if isinstance(dec, PenDecoder) and any(q.id in l.quirks for l in dec.layouts.values())],
        "notes": list(dec.notes),
        "profile": prof.id if prof is not None else None,
        "reports": len(cap.reports),
        "ignored": dec.ignored,
        "ignored_ids": {str(k): v for k, v in sorted(dec.ignored_ids.items())},
        "rejected": dec.rejected,
        "warnings": list(dec.warnings),
        "learned": {f"{rid}:{name}": top for (rid, name), top in dec.learned.items()},
        "bad_lines": cap.bad_lines,
    }
    return samples, about


def _uclogic_decoder(cap: HidCapture) -> Any:
    """A decoder for the vendor reports of a UC-Logic tablet's capture, or None.

    With the pen parameters perftime saved in the capture (``strings``):
    millimetres.  Without them, a capture whose reports are the protocol 2
    pen report (id 8, 12 bytes, status 0x8_ in byte 1) decodes in counts,
    pressure normalised to its learned maximum.
    """
    from capture.hid.pen import PenDecoder
    from capture.hid.uclogic import UCLOGIC_VENDOR_IDS, STRING_V1, STRING_V2, parse_params_v1, parse_params_v2, v1_pen_layout
    from capture.hid.vendor import UCLogicV2, VendorPenDecoder, VendorScale

    if cap.vendor_id not in UCLOGIC_VENDOR_IDS:
        return None
    for idx, parse in ((STRING_V2, parse_params_v2), (STRING_V1, parse_params_v1)):
        if idx in cap.strings:
            try:
                p = parse(cap.strings[idx])
            except ReportError:
                continue
            if p.protocol == 2 and p.resolution:
                dec = VendorPenDecoder(UCLogicV2(), VendorScale(p.width_mm, p.height_mm, p.max_x, p.max_y, p.max_pressure),
                                       source="UC-Logic protocol 2 (parameters saved in the capture)", allow_padding=True)
                dec.size_source = p.source
                return dec
            if p.protocol == 1:
                return PenDecoder([v1_pen_layout(p)], allow_padding=True)
    v2 = [r for r in cap.reports if len(r) >= 12 and r[0] == 8 and r[1] & 0xF0 == 0x80]
    if cap.reports and len(v2) >= 0.5 * len(cap.reports):
        lay = UCLogicV2()
        arr = np.frombuffer(b"".join(r[:12] for r in v2), dtype=np.uint8).reshape(-1, 12)
        c = lay.counts(arr)
        mx, my, mp = (max(int(c[k][c["pen"]].max()) if c["pen"].any() else 1, 1) for k in ("x", "y", "pressure"))
        dec = VendorPenDecoder(lay, VendorScale(mx, my, mx, my, mp), source="UC-Logic protocol 2 reports (no parameters in the capture)",
                               allow_padding=True, units="counts")
        dec.warnings.append(
            f"the capture holds UC-Logic protocol 2 pen reports but not the tablet's parameters: positions are in counts, "
            f"pressure normalised to the largest value seen ({mp})"
        )
        return dec
    return None


__all__.append("decode_capture")

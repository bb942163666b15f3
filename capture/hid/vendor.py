"""Vendor-mode pen reports: byte layouts the HID descriptor does not describe (pure).

Many tablets start in a compatibility mode (an "absolute mouse" scaled to
0..32767, or a vendor-defined blob) and send their native pen reports only
after an *init report* (see :mod:`capture.hid.profiles`).  Those native
reports are not described by the interface's report descriptor, and some
split a value over non-adjacent bytes, so they get a small decoder each here
instead of a :class:`~capture.hid.layout.PenLayout`.

Each layout is named in ``profiles.json`` (``"layouts": {NAME: {"decoder":
NAME, ...}}``) and records how far it is verified against real report bytes
(``VERIFIED``).  Byte numbers below count the report-id byte as byte 0.

``uclogic-v2`` — Huion / Gaomon "v2" pen report (12 bytes, report id 8)
    byte 1: status; a pen report has bit 7 set and bits 4-6 clear
    (``0x80`` hovering, ``0x81`` tip down); bit 0 tip, bit 1 barrel,
    bit 2 secondary barrel (the kernel's "Tablet Pick").  Other status
    values (``0xE0`` pad buttons, ``0xF0`` strips/dials, ...) are not pen
    reports.  There is no in-range bit: the tablet sends pen reports while
    the pen is in range and goes silent when it leaves (Linux's hid-uclogic
    emulates proximity with a 100 ms timeout).
    X = byte 2 | byte 3 << 8 | byte 8 << 16; Y = byte 4 | byte 5 << 8 |
    byte 9 << 16; pressure = byte 6 | byte 7 << 8; tilt X = int8(byte 10),
    tilt Y = -int8(byte 11), in degrees.
    Verified against real reports of a Huion HS611, HS64 and Kamvas Pro 12
    (tests/fixtures/tablets/vendor/).

``xppen-v1`` — XP-Pen pen report after the output report ``02 b0 04``
(12 bytes, report id 2)
    byte 1: status; ``0xC0`` pen out of range; bit 4 set: pad/aux report
    (not pen); otherwise ``0xA0`` base with bit 0 tip, bit 1 barrel,
    bit 2 secondary barrel, bit 3 eraser.  X = LE16 at byte 2, Y = LE16 at
    byte 4, pressure = LE16 at byte 6, tilt X = int8(byte 8), tilt Y =
    int8(byte 9) in degrees.  Verified against real reports (an XP-Pen
    Artist 16 gen 2) only for hover: position, tilt, the eraser bit and the
    out-of-range report; the tip bit and the pressure bytes while touching
    are *not* verified against real bytes (they follow OpenTabletDriver's
    XP-Pen parser and Linux hid-uclogic).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import ClassVar, Iterable, Sequence

import numpy as np

from capture.hid.errors import ReportError
from capture.hid.layout import BitField, PenLayout
from capture.hid.pen import empty_take_message
from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE, empty_samples

#: what the decoders return per report (arrays of shape (n,))
COUNT_NAMES = ("pen", "in_range", "tip", "barrel", "secondary_barrel", "eraser", "x", "y", "pressure", "tilt_x", "tilt_y")


class VendorLayout:
    """A vendor pen-report byte layout (subclasses fill in the class attributes).

    Attributes
    ----------
    name : str
        Key in ``profiles.json`` ``layouts``.
    report_id, report_length : int
        Report id (byte 0) and bytes per report as read.
    has_tilt : bool
    in_range_bit : bool
        Whether the report says the pen left (otherwise the tablet goes silent).
    verified : str
        What has been checked against real report bytes.
    """

    name: ClassVar[str] = ""
    report_id: ClassVar[int] = 0
    report_length: ClassVar[int] = 0
    has_tilt: ClassVar[bool] = True
    in_range_bit: ClassVar[bool] = False
    verified: ClassVar[str] = ""
    max_counts: ClassVar[dict[str, int]] = {}

    def counts(self, data: np.ndarray) -> dict[str, np.ndarray]:
        """Raw values of reports.

        Parameters
        ----------
        data : numpy.ndarray of uint8, shape (n, >= report_length)

        Returns
        -------
        dict of str to numpy.ndarray, shape (n,)
            :data:`COUNT_NAMES`: ``pen`` (bool: a pen report, not a pad/aux
            one), ``in_range``, ``tip``, ``barrel``, ``secondary_barrel``,
            ``eraser`` (bool) and ``x``, ``y``, ``pressure`` (int64 counts),
            ``tilt_x``, ``tilt_y`` (int64, degrees).
        """
        raise NotImplementedError

    def encode(
        self,
        *,
        x: int,
        y: int,
        pressure: int = 0,
        tilt_x: int = 0,
        tilt_y: int = 0,
        in_range: bool = True,
        tip: bool = False,
        barrel: bool = False,
        secondary_barrel: bool = False,
        eraser: bool = False,
    ) -> bytes:
        """One report for these counts (inverse of :meth:`counts`; for simulated tablets).

        Values are clipped to the field's range.
        """
        raise NotImplementedError


def _u(data: np.ndarray, i: int) -> np.ndarray:
    return data[:, i].astype(np.int64)


def _s8(data: np.ndarray, i: int) -> np.ndarray:
    v = data[:, i].astype(np.int64)
    return np.where(v >= 128, v - 256, v)


def _clip(v: int, lo: int, hi: int) -> int:
    return int(min(max(int(v), lo), hi))


class UCLogicV2(VendorLayout):
    """Huion / Gaomon v2 pen report (see the module docstring)."""

    name = "uclogic-v2"
    report_id = 8
    report_length = 12
    has_tilt = True
    in_range_bit = False
    verified = "real bytes: position, pressure, tip bit and tilt of a Huion HS611, HS64 and Kamvas Pro 12 (GT-116)"
    max_counts = {"x": (1 << 24) - 1, "y": (1 << 24) - 1, "pressure": 0xFFFF}

    def counts(self, data: np.ndarray) -> dict[str, np.ndarray]:
        st = data[:, 1]
        pen = (st & 0xF0) == 0x80
        return {
            "pen": pen,
            "in_range": pen,
            "tip": (st & 0x01) != 0,
            "barrel": (st & 0x02) != 0,
            "secondary_barrel": (st & 0x04) != 0,
            "eraser": np.zeros(data.shape[0], dtype=bool),
            "x": _u(data, 2) | _u(data, 3) << 8 | _u(data, 8) << 16,
            "y": _u(data, 4) | _u(data, 5) << 8 | _u(data, 9) << 16,
            "pressure": _u(data, 6) | _u(data, 7) << 8,
            "tilt_x": _s8(data, 10),
            "tilt_y": -_s8(data, 11),
        }

    def encode(self, *, x, y, pressure=0, tilt_x=0, tilt_y=0, in_range=True, tip=False, barrel=False, secondary_barrel=False, eraser=False) -> bytes:
        b = bytearray(self.report_length)
        b[0] = self.report_id
        b[1] = 0x80 | (0x01 if tip else 0) | (0x02 if barrel else 0) | (0x04 if secondary_barrel else 0)
        x, y = _clip(x, 0, self.max_counts["x"]), _clip(y, 0, self.max_counts["y"])
        p = _clip(pressure, 0, 0xFFFF)
        b[2], b[3], b[8] = x & 0xFF, (x >> 8) & 0xFF, x >> 16
        b[4], b[5], b[9] = y & 0xFF, (y >> 8) & 0xFF, y >> 16
        b[6], b[7] = p & 0xFF, p >> 8
        b[10] = _clip(tilt_x, -127, 127) & 0xFF
        b[11] = _clip(-tilt_y, -127, 127) & 0xFF
        return bytes(b)


class XPPenV1(VendorLayout):
    """XP-Pen pen report after ``02 b0 04`` (see the module docstring)."""

    name = "xppen-v1"
    report_id = 2
    report_length = 12
    has_tilt = True
    in_range_bit = True
    verified = (
        "partial: real hover bytes of an XP-Pen Artist 16 gen 2 (position, tilt, eraser bit, out-of-range report); "
        "tip bit and pressure while touching NOT verified against real bytes"
    )
    max_counts = {"x": 0xFFFF, "y": 0xFFFF, "pressure": 0xFFFF}

    def counts(self, data: np.ndarray) -> dict[str, np.ndarray]:
        st = data[:, 1]
        out = st == 0xC0
        pen = ((st & 0x10) == 0) & (((st & 0xE0) == 0xA0) | out)
        inr = pen & ~out
        pressure = _u(data, 6) | _u(data, 7) << 8
        return {
            "pen": pen,
            "in_range": inr,
            "tip": ((st & 0x01) != 0) | (pressure > 0),
            "barrel": (st & 0x02) != 0,
            "secondary_barrel": (st & 0x04) != 0,
            "eraser": (st & 0x08) != 0,
            "x": _u(data, 2) | _u(data, 3) << 8,
            "y": _u(data, 4) | _u(data, 5) << 8,
            "pressure": pressure,
            "tilt_x": _s8(data, 8),
            "tilt_y": _s8(data, 9),
        }

    def encode(self, *, x, y, pressure=0, tilt_x=0, tilt_y=0, in_range=True, tip=False, barrel=False, secondary_barrel=False, eraser=False) -> bytes:
        b = bytearray(self.report_length)
        b[0] = self.report_id
        if not in_range:
            b[1] = 0xC0
            return bytes(b)
        b[1] = 0xA0 | (0x01 if tip else 0) | (0x02 if barrel else 0) | (0x04 if secondary_barrel else 0) | (0x08 if eraser else 0)
        x, y, p = _clip(x, 0, 0xFFFF), _clip(y, 0, 0xFFFF), _clip(pressure, 0, 0xFFFF)
        b[2:4] = x.to_bytes(2, "little")
        b[4:6] = y.to_bytes(2, "little")
        b[6:8] = p.to_bytes(2, "little")
        b[8] = _clip(tilt_x, -127, 127) & 0xFF
        b[9] = _clip(tilt_y, -127, 127) & 0xFF
        return bytes(b)


#: every vendor layout by name
VENDOR_LAYOUTS: dict[str, VendorLayout] = {lay.name: lay for lay in (UCLogicV2(), XPPenV1())}


@dataclass(frozen=True)
class VendorScale:
    """How a vendor layout's counts map to units (from a profile).

    Attributes
    ----------
    width_mm, height_mm : float
        Active area in millimetres.
    max_x, max_y : float
        Counts at the right / bottom edge.
    max_pressure : float
        Count of full pressure.
    """

    width_mm: float
    height_mm: float
    max_x: float
    max_y: float
    max_pressure: float

    def __post_init__(self) -> None:
        for k in ("width_mm", "height_mm", "max_x", "max_y", "max_pressure"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and v > 0 and np.isfinite(v)):
                raise ReportError(f"VendorScale: {k} must be a positive number, got {v!r}")


class VendorPenDecoder:
    """Decode vendor-mode pen reports into samples (same interface as :class:`~capture.hid.pen.PenDecoder`).

    Parameters
    ----------
    layout : VendorLayout or str
        The layout or its name (a key of :data:`VENDOR_LAYOUTS`).
    scale : VendorScale
        Millimetres and pressure scale (from the profile).
    source : str
        Recorded in :meth:`summary` (e.g. ``"profile 256c-0066"``).
    allow_padding : bool
        Accept reports longer than the layout (hidapi on Windows pads them).
    units : {"mm", "counts"}
        What ``scale`` maps X/Y to: ``"counts"`` when the tablet's size is
        unknown (give ``width_mm = max_x`` and ``height_mm = max_y``).

    Attributes
    ----------
    ignored : int
        Reports skipped: another report id, or a pad/aux report of the pen's id.
    rejected : int
        Pen-id reports of the wrong length (non-strict decoding only).
    """

    def __init__(
        self, layout: VendorLayout | str, scale: VendorScale, *, source: str = "vendor", allow_padding: bool = False, units: str = "mm"
    ) -> None:
        if isinstance(layout, str):
            if layout not in VENDOR_LAYOUTS:
                raise ReportError(f"unknown vendor layout {layout!r}; expected one of {', '.join(VENDOR_LAYOUTS)}")
            layout = VENDOR_LAYOUTS[layout]
        self.layout = layout
        self.scale = scale
        self.source = source
        self.allow_padding = allow_padding
        self.ignored = 0
        self.rejected = 0
        self.decoded = 0
        self.ignored_ids: Counter = Counter()
        self.warnings: list[str] = []
        self.learned: dict[tuple[int, str], int] = {}
        self.notes: list[str] = []
        self.size_source = source if units == "mm" else ""
        if units not in ("mm", "counts"):
            raise ReportError(f"VendorPenDecoder: units must be 'mm' or 'counts', got {units!r}")
        self.units = units

    @property
    def expected_ids(self) -> list[int]:
        """Report ids the decoder turns into samples."""
        return [self.layout.report_id]

    def empty_take_problem(self) -> str | None:
        """Why a take gave no sample although reports came, or None (see :meth:`PenDecoder.empty_take_problem <capture.hid.pen.PenDecoder.empty_take_problem>`)."""
        return empty_take_message(self.decoded, self.ignored_ids, self.rejected, self.expected_ids)

    def summary(self) -> PenLayout:
        """A :class:`PenLayout` describing the stream (units, extent, ranges) for device info.

        Only its descriptive attributes are meaningful; it does not decode
        this layout (values are split over non-adjacent bytes).
        """
        lay, sc = self.layout, self.scale
        tilt = BitField(0, 8, True, 1.0, 0.0, None, -127, 127) if lay.has_tilt else None
        return PenLayout(
            report_id=lay.report_id,
            report_length=lay.report_length,
            x=BitField(16, 16, False, sc.width_mm / sc.max_x, 0.0, None, 0, int(sc.max_x)),
            y=BitField(32, 16, False, sc.height_mm / sc.max_y, 0.0, None, 0, int(sc.max_y)),
            pressure=BitField(48, 16, False, 1.0 / sc.max_pressure, 0.0, None, 0, int(sc.max_pressure)),
            tilt_x=tilt,
            tilt_y=tilt,
            units=self.units,
            width=float(sc.width_mm),
            height=float(sc.height_mm),
            source=f"{self.source} ({lay.name} vendor layout)",
            max_pressure_count=int(sc.max_pressure),
            size_source=self.size_source,
        )

    def _check(self, k: int, r: bytes) -> bool:
        """Whether report ``k`` is of the pen's id and long enough (raises on a bad length when strict)."""
        lay = self.layout
        if not r or r[0] != lay.report_id:
            return False
        n = len(r)
        if n < lay.report_length or (n > lay.report_length and not self.allow_padding):
            raise ReportError(f"report {k} (id {r[0]}) is {n} bytes: expected {lay.report_length} for the {lay.name} layout", min(n, lay.report_length))
        return True

    def decode_report(self, report: bytes, t: float = float("nan")) -> np.ndarray:
        """Decode one report into zero samples (a pad/aux report) or one.

        Raises
        ------
        ReportError
            Empty report, another report id, or the wrong length.
        """
        r = bytes(report)
        if not r:
            raise ReportError("empty report: expected at least a report-id byte", 0)
        if r[0] != self.layout.report_id:
            raise ReportError(f"report id {r[0]}: expected the {self.layout.name} pen report id {self.layout.report_id}", 0)
        self._check(0, r)
        arr = np.frombuffer(r[: self.layout.report_length], dtype=np.uint8).reshape(1, -1)
        return self.decode_array(arr, np.array([t], dtype=np.float64))

    def decode(self, reports: Iterable[bytes], t: Sequence[float] | np.ndarray | None = None, *, strict: bool = True) -> np.ndarray:
        """Decode a batch of reports in order (see :meth:`PenDecoder.decode <capture.hid.pen.PenDecoder.decode>`).

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``, dtype SAMPLE_DTYPE: one sample per pen report.
        """
        reps = [bytes(r) for r in reports]
        times = np.full(len(reps), np.nan) if t is None else np.asarray(t, dtype=np.float64)
        if times.shape != (len(reps),):
            raise ReportError(f"decode: expected {len(reps)} times, got shape {times.shape}")
        keep: list[int] = []
        for k, r in enumerate(reps):
            try:
                ok = self._check(k, r)
            except ReportError:
                if strict:
                    raise
                self.rejected += 1
                continue
            if ok:
                keep.append(k)
            else:
                self.ignored += 1
                self.ignored_ids[r[0] if r else -1] += 1
        if not keep:
            return empty_samples(0)
        L = self.layout.report_length
        arr = np.frombuffer(b"".join(reps[k][:L] for k in keep), dtype=np.uint8).reshape(-1, L)
        return self.decode_array(arr, times[keep])

    def decode_array(self, data: np.ndarray, t: np.ndarray | None = None) -> np.ndarray:
        """Decode reports held as rows of a uint8 array; pad/aux rows are dropped (counted in :attr:`ignored`).

        Parameters
        ----------
        data : numpy.ndarray of uint8, shape (n, >= report_length)
        t : numpy.ndarray, shape (n,), optional
            Host times in seconds.

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``, m <= n, dtype SAMPLE_DTYPE: x, y in mm, pressure
            0..1, tilt in degrees, flags and buttons as
            :class:`~capture.hid.pen.PenDecoder` gives them.
        """
        lay, sc = self.layout, self.scale
        if not isinstance(data, np.ndarray) or data.ndim != 2 or data.shape[1] < lay.report_length:
            raise ReportError(f"decode_array: expected a uint8 array of shape (n, >= {lay.report_length}), got {getattr(data, 'shape', type(data))}")
        data = data.astype(np.uint8, copy=False)
        c = lay.counts(data)
        pen = c["pen"]
        aux = int((~pen).sum())
        if aux:
            self.ignored += aux
            self.ignored_ids[lay.report_id] += aux
        c = {k: v[pen] for k, v in c.items()}
        n = int(pen.sum())
        out = np.empty(n, dtype=SAMPLE_DTYPE)
        out["t"] = np.nan if t is None else np.asarray(t, dtype=np.float64)[pen]
        out["device_t"] = np.nan
        out["z"] = np.nan
        inr = c["in_range"]
        tip = c["tip"] & inr
        nan = np.float64(np.nan)
        out["x"] = np.where(inr, c["x"] * (sc.width_mm / sc.max_x), nan)
        out["y"] = np.where(inr, c["y"] * (sc.height_mm / sc.max_y), nan)
        out["pressure"] = np.where(inr, np.clip(c["pressure"] / sc.max_pressure, 0.0, 1.0), 0.0)
        if lay.has_tilt:
            out["tilt_x"] = np.where(inr, c["tilt_x"].astype(np.float64), nan)
            out["tilt_y"] = np.where(inr, c["tilt_y"].astype(np.float64), nan)
        else:
            out["tilt_x"] = nan
            out["tilt_y"] = nan
        buttons = tip.astype(np.uint32)
        buttons |= (c["barrel"] & inr).astype(np.uint32) << np.uint32(1)
        buttons |= (c["secondary_barrel"] & inr).astype(np.uint32) << np.uint32(2)
        out["buttons"] = buttons
        flags = np.where(inr, FLAG_IN_RANGE | FLAG_VALID, 0).astype(np.uint16)
        flags |= np.where(tip, FLAG_CONTACT, 0).astype(np.uint16)
        flags |= np.where(c["eraser"] & inr, FLAG_ERASER, 0).astype(np.uint16)
        out["flags"] = flags
        self.decoded += n
        return out


__all__ = ["VendorLayout", "UCLogicV2", "XPPenV1", "VENDOR_LAYOUTS", "VendorScale", "VendorPenDecoder", "COUNT_NAMES"]

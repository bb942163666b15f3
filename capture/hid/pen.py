"""Decode pen-tablet input reports into samples (pure: bytes in, samples out).

A :class:`PenLayout` says where each pen value sits in one input report (bit
offset, size, signedness) and how counts map to physical units.  Layouts
come from a report descriptor (:func:`layouts_from_descriptor`, using the
digitizer usages In Range, Tip Switch, Barrel / Secondary Barrel Switch,
Invert, Eraser, Tip Pressure, X/Y Tilt and Generic Desktop X/Y) or from a
device profile (:mod:`capture.hid.profiles`) for tablets whose descriptor
does not describe the pen.

:class:`PenDecoder` turns a batch of reports into
:data:`~capture.samples.SAMPLE_DTYPE` samples, vectorised with numpy:

- ``x``, ``y`` in millimetres from the tablet's origin (top left, y down),
  or device counts when neither the descriptor nor a profile gives a size;
- ``pressure`` normalised to 0..1 (0 while hovering);
- ``tilt_x``, ``tilt_y`` in degrees (NaN without tilt sensors);
- ``buttons``: bit 0 tip, bit 1 barrel, bit 2 secondary barrel;
- ``flags``: ``FLAG_IN_RANGE | FLAG_VALID`` while the pen is in range,
  ``FLAG_CONTACT`` while the tip (or eraser) touches, ``FLAG_ERASER`` for
  the eraser end.  Out of range: no flags, positions and tilt NaN.

:func:`pen_states`, :func:`transitions` and :func:`strokes` read states,
state changes and contact strokes off decoded samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, Iterable, Sequence

import numpy as np

from capture.hid.descriptor import (
    DIG_BARREL_SWITCH,
    DIG_DIGITIZER,
    DIG_ERASER,
    DIG_FINGER,
    DIG_IN_RANGE,
    DIG_INVERT,
    DIG_PEN,
    DIG_SECONDARY_BARREL_SWITCH,
    DIG_STYLUS,
    DIG_TIP_PRESSURE,
    DIG_TIP_SWITCH,
    DIG_TOUCH_PAD,
    DIG_TOUCH_SCREEN,
    DIG_X_TILT,
    DIG_Y_TILT,
    GD_X,
    GD_Y,
    Field,
    Report,
    ReportDescriptor,
)
from capture.hid.errors import ReportError
from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE, empty_samples

#: pen states of :func:`pen_states`
STATE_OUT, STATE_HOVER, STATE_CONTACT, STATE_ERASER_HOVER, STATE_ERASER_CONTACT = 0, 1, 2, 3, 4
STATE_NAMES = ("out of range", "hovering", "in contact", "eraser hovering", "eraser in contact")

#: Wacom's vendor digitizer page (its usages mirror the standard pages)
WACOM_VENDOR_DIGITIZER_PAGE = 0xFF0D


def equivalent_usage(u: int) -> int:
    """Map a Wacom vendor-page usage onto the standard usage it stands for.

    Wacom's native descriptors put the pen on page ``FF0Dh`` with usage ids
    ``0xSSUU``: sub-page ``SS`` (0 meaning the Digitizer page) and usage
    ``UU``; e.g. ``FF0D:0130`` is Generic Desktop X, ``FF0D:0042`` Tip
    Switch.  (The same mapping the Linux ``hid-wacom`` driver applies in
    ``wacom_equivalent_usage``.)  Other usages are returned unchanged.
    """
    if (u >> 16) == WACOM_VENDOR_DIGITIZER_PAGE:
        sub = (u >> 8) & 0xFF
        return ((sub or 0x0D) << 16) | (u & 0xFF)
    return u


@dataclass(frozen=True)
class BitField:
    """Where one value sits in a report and how its counts map to units.

    Parameters
    ----------
    bit_offset : int
        Offset of the value's least significant bit from the start of the
        report as read (report-id byte included), LSB-first.
    bit_size : int
        Bits, 1..32.
    signed : bool
        Two's complement.
    scale, offset : float
        ``value = offset + scale * count`` in the layout's units.
    equals : int, optional
        For a state read off a multi-bit code (e.g. a tool-type field): the
        state is true when the count equals this.
    logical_min, logical_max : int
        Range of valid counts (for encoding and clipping).
    """

    bit_offset: int
    bit_size: int
    signed: bool = False
    scale: float = 1.0
    offset: float = 0.0
    equals: int | None = None
    logical_min: int = 0
    logical_max: int = 1

    def __post_init__(self) -> None:
        if not (1 <= self.bit_size <= 32) or self.bit_offset < 0:
            raise ReportError(f"BitField: expected 1..32 bits at a non-negative offset, got {self.bit_size} bits at {self.bit_offset}")

    @property
    def end_byte(self) -> int:
        """Bytes a report needs to hold this value."""
        return (self.bit_offset + self.bit_size + 7) // 8

    def counts(self, data: np.ndarray) -> np.ndarray:
        """Raw counts from reports.

        Parameters
        ----------
        data : numpy.ndarray of uint8, shape (n, length)
            Reports, one per row, each at least :attr:`end_byte` long.

        Returns
        -------
        numpy.ndarray of int64, shape (n,)
        """
        first = self.bit_offset // 8
        last = (self.bit_offset + self.bit_size - 1) // 8
        acc = np.zeros(data.shape[0], dtype=np.uint64)
        for k in range(last - first + 1):
            acc |= data[:, first + k].astype(np.uint64) << np.uint64(8 * k)
        acc >>= np.uint64(self.bit_offset - 8 * first)
        acc &= np.uint64((1 << self.bit_size) - 1)
        out = acc.astype(np.int64)
        if self.signed:
            top = 1 << (self.bit_size - 1)
            out = np.where(out >= top, out - (1 << self.bit_size), out)
        return out

    def values(self, data: np.ndarray) -> np.ndarray:
        """Counts mapped to units (float64, shape (n,))."""
        return self.offset + self.scale * self.counts(data).astype(np.float64)

    def truth(self, data: np.ndarray) -> np.ndarray:
        """A state: count equal to :attr:`equals`, or non-zero (bool, shape (n,))."""
        c = self.counts(data)
        return c == self.equals if self.equals is not None else c != 0

    def encode(self, buf: bytearray, count: int) -> None:
        """Write ``count`` (clipped to the logical range) into a report buffer."""
        count = int(min(max(count, self.logical_min), self.logical_max)) if self.logical_max > self.logical_min else int(count)
        raw = count & ((1 << self.bit_size) - 1)
        first = self.bit_offset // 8
        shift = self.bit_offset - 8 * first
        nbytes = (shift + self.bit_size + 7) // 8
        cur = int.from_bytes(buf[first : first + nbytes], "little")
        mask = ((1 << self.bit_size) - 1) << shift
        cur = (cur & ~mask) | (raw << shift)
        buf[first : first + nbytes] = cur.to_bytes(nbytes, "little")

    def to_count(self, value: float) -> int:
        """The count nearest to a value in units (inverse of :meth:`values`)."""
        return int(round((value - self.offset) / self.scale)) if self.scale else 0


@dataclass(frozen=True)
class PenLayout:
    """Where a pen's values sit in one input report.

    Parameters
    ----------
    report_id : int
        Report id (the first byte) or 0 when reports carry none.
    report_length : int
        Bytes per report as read, report-id byte included.
    x, y : BitField
        Position, in :attr:`units` (``"mm"`` or ``"counts"``).
    pressure : BitField, optional
        Tip pressure, scaled to 0..1.
    tilt_x, tilt_y : BitField, optional
        Tilt in degrees.
    in_range, tip, barrel, secondary_barrel, invert, eraser : BitField, optional
        Pen states.  Without ``in_range`` every report counts as in range.
    units : str
        ``"mm"`` or ``"counts"`` for ``x`` and ``y``.
    width, height : float
        Extent of the active area in :attr:`units`.
    source : str
        Where the layout came from (``"descriptor"`` or a profile id).
    max_pressure_count : int
        Largest pressure count (for information).
    """

    report_id: int
    report_length: int
    x: BitField
    y: BitField
    pressure: BitField | None = None
    tilt_x: BitField | None = None
    tilt_y: BitField | None = None
    in_range: BitField | None = None
    tip: BitField | None = None
    barrel: BitField | None = None
    secondary_barrel: BitField | None = None
    invert: BitField | None = None
    eraser: BitField | None = None
    units: str = "mm"
    width: float = 0.0
    height: float = 0.0
    source: str = "descriptor"
    max_pressure_count: int = 0
    extra: dict = field(default_factory=dict, compare=False)

    STATE_NAMES: ClassVar[tuple[str, ...]] = ("in_range", "tip", "barrel", "secondary_barrel", "invert", "eraser")

    def bitfields(self) -> dict[str, BitField]:
        """Every BitField of the layout by name."""
        names = ("x", "y", "pressure", "tilt_x", "tilt_y") + self.STATE_NAMES
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}

    @property
    def needed_bytes(self) -> int:
        """Bytes a report needs to hold every field."""
        return max(bf.end_byte for bf in self.bitfields().values())


# -- layouts from descriptors -----------------------------------------------------------
_MM_PER_UNIT = {0x1: 10.0, 0x3: 25.4}  # SI linear: centimetre, English linear: inch
_PEN_APPLICATIONS = {DIG_DIGITIZER, DIG_PEN, DIG_TOUCH_SCREEN, DIG_TOUCH_PAD}


def _length_mm_per_unit(f: Field) -> float | None:
    system, length = f.unit & 0xF, (f.unit >> 4) & 0xF
    if system in _MM_PER_UNIT and length == 1 and (f.unit >> 8) == 0:
        return _MM_PER_UNIT[system] * 10.0 ** f.unit_exponent
    return None


def _degrees_per_unit(f: Field) -> float | None:
    system, angle = f.unit & 0xF, (f.unit >> 4) & 0xF
    if angle == 1 and (f.unit >> 8) == 0:
        if system == 0x4:  # English rotation: degrees
            return 10.0 ** f.unit_exponent
        if system == 0x2:  # SI rotation: radians
            return math.degrees(1.0) * 10.0 ** f.unit_exponent
    return None


def _bit(f: Field, i: int, scale: float = 1.0, offset: float = 0.0) -> BitField:
    return BitField(f.element_offset(i), f.bit_size, f.signed, scale, offset, None, f.logical_min, f.logical_max)


def _usage_map(report: Report) -> dict[int, tuple[Field, int]]:
    out: dict[int, tuple[Field, int]] = {}
    for f in report.fields:
        if f.is_constant or not f.is_variable or f.bit_size > 32:
            continue
        for i, u in enumerate(f.usages):
            out.setdefault(equivalent_usage(u), (f, i))
    return out


def _is_pen_report(report: Report, um: dict[int, tuple[Field, int]]) -> bool:
    if GD_X not in um or GD_Y not in um:
        return False
    fx = um[GD_X][0]
    if fx.is_relative:
        return False
    colls = {equivalent_usage(u) for f in report.fields for _, u in f.collections}
    if DIG_FINGER in colls:
        return False
    pen_bits = {DIG_TIP_PRESSURE, DIG_TIP_SWITCH, DIG_IN_RANGE}
    return bool(pen_bits & set(um)) and bool(colls & (_PEN_APPLICATIONS | {DIG_STYLUS}) or DIG_TIP_PRESSURE in um)


def layout_from_report(report: Report, *, source: str = "descriptor") -> PenLayout:
    """A :class:`PenLayout` for one input report of a descriptor.

    Parameters
    ----------
    report : Report
        An input report carrying absolute X and Y and at least one of Tip
        Pressure, Tip Switch or In Range.
    source : str
        Recorded in the layout.

    Raises
    ------
    ReportError
        The report carries no pen.
    """
    um = _usage_map(report)
    if not _is_pen_report(report, um):
        raise ReportError(f"input report {report.report_id} carries no pen (absolute X/Y with tip, pressure or in-range)")
    fx, ix = um[GD_X]
    fy, iy = um[GD_Y]
    mx, my = _length_mm_per_unit(fx), _length_mm_per_unit(fy)
    units = "mm" if mx is not None and my is not None else "counts"

    def axis(f: Field, i: int, mm: float | None) -> tuple[BitField, float]:
        span = f.logical_max - f.logical_min
        if units == "mm" and span > 0:
            assert mm is not None
            scale = (f.physical_max - f.physical_min) * mm / span
            off = f.physical_min * mm - scale * f.logical_min
            return _bit(f, i, scale, off), abs(scale * span)
        return _bit(f, i), float(max(span, 0))

    bx, width = axis(fx, ix, mx)
    by, height = axis(fy, iy, my)
    kw: dict = {}
    if DIG_TIP_PRESSURE in um:
        f, i = um[DIG_TIP_PRESSURE]
        span = max(f.logical_max - f.logical_min, 1)
        kw["pressure"] = _bit(f, i, 1.0 / span, -f.logical_min / span)
        kw["max_pressure_count"] = f.logical_max
    for name, u in (("tilt_x", DIG_X_TILT), ("tilt_y", DIG_Y_TILT)):
        if u in um:
            f, i = um[u]
            deg = _degrees_per_unit(f)
            span = f.logical_max - f.logical_min
            if deg is not None and span > 0:
                scale = (f.physical_max - f.physical_min) * deg / span
                kw[name] = _bit(f, i, scale, f.physical_min * deg - scale * f.logical_min)
            else:  # no angular unit: the counts are taken as degrees
                kw[name] = _bit(f, i)
    for name, u in (
        ("in_range", DIG_IN_RANGE),
        ("tip", DIG_TIP_SWITCH),
        ("barrel", DIG_BARREL_SWITCH),
        ("secondary_barrel", DIG_SECONDARY_BARREL_SWITCH),
        ("invert", DIG_INVERT),
        ("eraser", DIG_ERASER),
    ):
        if u in um:
            kw[name] = _bit(*um[u])
    return PenLayout(report.report_id, report.byte_length, bx, by, units=units, width=width, height=height, source=source, **kw)


def layouts_from_descriptor(desc: ReportDescriptor) -> list[PenLayout]:
    """Pen layouts of every input report of a descriptor that carries a pen.

    Returns
    -------
    list of PenLayout
        Richest first (pressure, then tilt, then millimetre units); empty
        when the descriptor describes no pen (a mouse-only or vendor-only
        interface: see :mod:`capture.hid.profiles`).
    """
    out = []
    for rid in sorted(desc.input_reports):
        rep = desc.input_reports[rid]
        um = _usage_map(rep)
        if _is_pen_report(rep, um):
            out.append(layout_from_report(rep))
    out.sort(key=lambda l: (l.pressure is None, l.tilt_x is None, l.units != "mm"))
    return out


# -- decoding --------------------------------------------------------------------------
def as_report_array(reports: Sequence[bytes] | np.ndarray, length: int) -> np.ndarray:
    """Stack equal-length reports into an ``(n, length)`` uint8 array (no copy for arrays)."""
    if isinstance(reports, np.ndarray):
        arr = np.asarray(reports, dtype=np.uint8)
        if arr.ndim != 2:
            raise ReportError(f"expected reports as an (n, length) uint8 array, got shape {arr.shape}")
        return arr
    return np.frombuffer(b"".join(bytes(r) for r in reports), dtype=np.uint8).reshape(-1, length)


class PenDecoder:
    """Decode pen reports of one or more layouts into samples.

    Parameters
    ----------
    layouts : sequence of PenLayout
        One per report id (the first layout wins where ids repeat).
    allow_padding : bool
        Accept reports longer than the layout (hidapi on Windows pads every
        report to the device's longest); the extra bytes are ignored.

    Attributes
    ----------
    ignored : int
        Reports skipped because their id belongs to no pen layout (pad
        buttons, mouse-mode reports...).
    rejected : int
        Reports of a pen id but the wrong length (non-strict decoding only).
    """

    def __init__(self, layouts: Sequence[PenLayout], *, allow_padding: bool = False) -> None:
        if not layouts:
            raise ReportError("PenDecoder: no pen layout given; the descriptor describes no pen and no profile matches")
        self.layouts: dict[int, PenLayout] = {}
        for lay in layouts:
            self.layouts.setdefault(lay.report_id, lay)
        self.allow_padding = allow_padding
        self.ignored = 0
        self.rejected = 0

    @property
    def primary(self) -> PenLayout:
        """The first layout (its units and extent describe the stream)."""
        return next(iter(self.layouts.values()))

    def _layout_for(self, report: bytes) -> PenLayout:
        if not report:
            raise ReportError("empty report: expected at least a report-id byte", 0)
        rid = report[0]
        lay = self.layouts.get(rid) or self.layouts.get(0)
        if lay is None:
            known = ", ".join(str(k) for k in self.layouts)
            raise ReportError(f"report id {rid}: expected one of the pen report ids {known}", 0)
        n = len(report)
        if n < lay.report_length or (n > lay.report_length and not self.allow_padding):
            raise ReportError(f"report id {rid} is {n} bytes: expected {lay.report_length}", min(n, lay.report_length))
        return lay

    def decode_report(self, report: bytes, t: float = float("nan")) -> np.ndarray:
        """Decode one report into one sample (shape (1,)).

        Raises
        ------
        ReportError
            Empty report, an id no pen layout has, or the wrong length.
        """
        lay = self._layout_for(bytes(report))
        arr = np.frombuffer(bytes(report)[: lay.report_length], dtype=np.uint8).reshape(1, -1)
        return self.decode_array(arr, np.array([t], dtype=np.float64), lay)

    def decode(self, reports: Iterable[bytes], t: Sequence[float] | np.ndarray | None = None, *, strict: bool = True) -> np.ndarray:
        """Decode a batch of reports of any ids, in order.

        Parameters
        ----------
        reports : iterable of bytes
            Reports as read (report-id byte first when the device uses ids).
        t : array_like of float, shape (n,), optional
            Host time of each report in seconds; NaN when omitted.
        strict : bool
            Raise on a pen report of the wrong length (default); otherwise
            skip it and count it in :attr:`rejected`.  Reports of other ids
            are always skipped and counted in :attr:`ignored`.

        Returns
        -------
        numpy.ndarray
            Shape ``(m,)``, dtype SAMPLE_DTYPE, one sample per pen report, in input order.
        """
        reps = [bytes(r) for r in reports]
        times = np.full(len(reps), np.nan) if t is None else np.asarray(t, dtype=np.float64)
        if times.shape != (len(reps),):
            raise ReportError(f"decode: expected {len(reps)} times, got shape {times.shape}")
        groups: dict[int, list[int]] = {}
        for k, r in enumerate(reps):
            rid = r[0] if r else -1
            lay = self.layouts.get(rid) or self.layouts.get(0)
            if lay is None:
                self.ignored += 1
                continue
            n = len(r)
            if n < lay.report_length or (n > lay.report_length and not self.allow_padding):
                if strict:
                    raise ReportError(f"report {k} (id {rid}) is {n} bytes: expected {lay.report_length}", min(n, lay.report_length))
                self.rejected += 1
                continue
            groups.setdefault(lay.report_id, []).append(k)
        parts, order = [], []
        for rid, idx in groups.items():
            lay = self.layouts[rid]
            arr = as_report_array([reps[k][: lay.report_length] for k in idx], lay.report_length)
            parts.append(self.decode_array(arr, times[idx], lay))
            order.extend(idx)
        if not parts:
            return empty_samples(0)
        out = np.concatenate(parts)
        return out[np.argsort(np.asarray(order), kind="stable")]

    def decode_array(self, data: np.ndarray, t: np.ndarray | None = None, layout: PenLayout | None = None) -> np.ndarray:
        """Decode reports of one layout held as rows of a uint8 array (the fast path).

        Parameters
        ----------
        data : numpy.ndarray of uint8, shape (n, length)
            ``length >= layout.report_length``; the report-id byte is not checked.
        t : numpy.ndarray, shape (n,), optional
            Host times in seconds.
        layout : PenLayout, optional
            The layout (default :attr:`primary`).

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)``, dtype SAMPLE_DTYPE.
        """
        lay = layout or self.primary
        if data.ndim != 2 or data.shape[1] < lay.needed_bytes:
            raise ReportError(f"decode_array: expected shape (n, >= {lay.needed_bytes}), got {data.shape}")
        n = data.shape[0]
        out = np.empty(n, dtype=SAMPLE_DTYPE)
        out["t"] = np.nan if t is None else t
        out["device_t"] = np.nan
        out["z"] = np.nan
        in_range = lay.in_range.truth(data) if lay.in_range is not None else np.ones(n, dtype=bool)
        tip = lay.tip.truth(data) if lay.tip is not None else None
        pressure = np.clip(lay.pressure.values(data), 0.0, 1.0) if lay.pressure is not None else None
        if tip is None:
            tip = pressure > 0 if pressure is not None else np.zeros(n, dtype=bool)
        tip &= in_range
        eraser = np.zeros(n, dtype=bool)
        for bf in (lay.invert, lay.eraser):
            if bf is not None:
                eraser |= bf.truth(data)
        eraser &= in_range
        nan = np.float64(np.nan)
        out["x"] = np.where(in_range, lay.x.values(data), nan)
        out["y"] = np.where(in_range, lay.y.values(data), nan)
        out["pressure"] = np.where(in_range, pressure, 0.0) if pressure is not None else np.nan
        out["tilt_x"] = np.where(in_range, lay.tilt_x.values(data), nan) if lay.tilt_x is not None else np.nan
        out["tilt_y"] = np.where(in_range, lay.tilt_y.values(data), nan) if lay.tilt_y is not None else np.nan
        buttons = tip.astype(np.uint32)
        if lay.barrel is not None:
            buttons |= (lay.barrel.truth(data) & in_range).astype(np.uint32) << np.uint32(1)
        if lay.secondary_barrel is not None:
            buttons |= (lay.secondary_barrel.truth(data) & in_range).astype(np.uint32) << np.uint32(2)
        out["buttons"] = buttons
        flags = np.where(in_range, FLAG_IN_RANGE | FLAG_VALID, 0).astype(np.uint16)
        flags |= np.where(tip, FLAG_CONTACT, 0).astype(np.uint16)
        flags |= np.where(eraser, FLAG_ERASER, 0).astype(np.uint16)
        out["flags"] = flags
        return out


# -- states, transitions, strokes -----------------------------------------------------------
def pen_states(samples: np.ndarray) -> np.ndarray:
    """The pen state of each sample (``STATE_*``, uint8, shape (n,))."""
    f = samples["flags"]
    inr = (f & FLAG_IN_RANGE) != 0
    con = (f & FLAG_CONTACT) != 0
    era = (f & FLAG_ERASER) != 0
    st = np.where(con, STATE_CONTACT, STATE_HOVER)
    st = np.where(era, st + 2, st)
    return np.where(inr, st, STATE_OUT).astype(np.uint8)


TRANSITION_DTYPE = np.dtype([("index", "<i8"), ("t", "<f8"), ("before", "u1"), ("after", "u1")])


def transitions(samples: np.ndarray) -> np.ndarray:
    """Where the pen state changes.

    Returns
    -------
    numpy.ndarray
        Dtype :data:`TRANSITION_DTYPE`: the index and time of the first
        sample in the new state, the state before and after.
    """
    st = pen_states(samples)
    k = np.nonzero(st[1:] != st[:-1])[0] + 1
    out = np.empty(k.shape[0], dtype=TRANSITION_DTYPE)
    out["index"] = k
    out["t"] = samples["t"][k]
    out["before"] = st[k - 1]
    out["after"] = st[k]
    return out


def strokes(samples: np.ndarray) -> list[tuple[int, int]]:
    """Contact strokes as ``(start, stop)`` index ranges (``samples[start:stop]`` all touch)."""
    con = (samples["flags"] & FLAG_CONTACT) != 0
    d = np.diff(np.concatenate([[0], con.astype(np.int8), [0]]))
    starts = np.nonzero(d == 1)[0]
    stops = np.nonzero(d == -1)[0]
    return list(zip(starts.tolist(), stops.tolist()))


__all__ = [
    "BitField",
    "PenLayout",
    "PenDecoder",
    "layout_from_report",
    "layouts_from_descriptor",
    "equivalent_usage",
    "pen_states",
    "transitions",
    "strokes",
    "STATE_OUT",
    "STATE_HOVER",
    "STATE_CONTACT",
    "STATE_ERASER_HOVER",
    "STATE_ERASER_CONTACT",
    "STATE_NAMES",
]

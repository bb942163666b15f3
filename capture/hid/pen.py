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

import logging
import math
from collections import Counter
from dataclasses import dataclass, field, replace
from functools import cached_property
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
    big_endian : bool
        The bytes are most significant first (whole bytes only; a vendor
        quirk: HID itself is little-endian).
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
    big_endian: bool = False

    def __post_init__(self) -> None:
        if not (1 <= self.bit_size <= 32) or self.bit_offset < 0:
            raise ReportError(f"BitField: expected 1..32 bits at a non-negative offset, got {self.bit_size} bits at {self.bit_offset}")
        if self.big_endian and (self.bit_offset % 8 or self.bit_size % 8):
            raise ReportError(f"BitField: a big-endian value must be whole bytes at a byte boundary, got {self.bit_size} bits at {self.bit_offset}")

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
        first, nb, width, shift = self._geometry
        n = data.shape[0]
        size = self.bit_size
        if nb == 1:
            v = data[:, first]
            if size == 8:
                return (v.view(np.int8) if self.signed else v).astype(np.int64)
            v = (v >> np.uint8(shift)) & np.uint8((1 << size) - 1)
            out = v.astype(np.int64)
        else:
            seg = data[:, first : first + nb]
            if self.big_endian:
                seg = seg[:, ::-1]
            if nb == width:
                buf = np.ascontiguousarray(seg)
            else:
                buf = np.zeros((n, width), dtype=np.uint8)
                buf[:, :nb] = seg
            if shift == 0 and size == 8 * width:  # a whole aligned integer: one view
                return buf.view(f"<{'i' if self.signed else 'u'}{width}").reshape(n).astype(np.int64)
            v = buf.view(f"<u{width}").reshape(n).astype(np.int64)
            if shift:
                v >>= shift
            v &= (1 << size) - 1
            out = v
        if self.signed:
            top = 1 << (size - 1)
            out = np.where(out >= top, out - (1 << size), out)
        return out

    @cached_property
    def _geometry(self) -> tuple[int, int, int, int]:
        """(first byte, bytes spanned, integer width in bytes, bit shift) of the value."""
        first = self.bit_offset // 8
        nb = (self.bit_offset + self.bit_size - 1) // 8 - first + 1
        width = 1 if nb == 1 else 2 if nb == 2 else 4 if nb <= 4 else 8
        return first, nb, width, self.bit_offset - 8 * first

    def values(self, data: np.ndarray) -> np.ndarray:
        """Counts mapped to units (float64, shape (n,))."""
        return self.offset + self.scale * self.counts(data).astype(np.float64)

    def truth(self, data: np.ndarray) -> np.ndarray:
        """A state: count equal to :attr:`equals`, or non-zero (bool, shape (n,))."""
        if self.bit_size == 1 and self.equals is None:  # one bit: one mask
            return (data[:, self.bit_offset // 8] & np.uint8(1 << (self.bit_offset % 8))) != 0
        c = self.counts(data)
        return c == self.equals if self.equals is not None else c != 0

    def encode(self, buf: bytearray, count: int) -> None:
        """Write ``count`` (clipped to the logical range) into a report buffer."""
        count = int(min(max(count, self.logical_min), self.logical_max)) if self.logical_max > self.logical_min else int(count)
        raw = count & ((1 << self.bit_size) - 1)
        first = self.bit_offset // 8
        shift = self.bit_offset - 8 * first
        nbytes = (shift + self.bit_size + 7) // 8
        if self.big_endian:
            buf[first : first + nbytes] = raw.to_bytes(nbytes, "big")
            return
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
    size_source : str
        Where the millimetres come from (the descriptor's units, a profile,
        a quirk entry, UC-Logic parameters...); "" while :attr:`units` is
        ``"counts"``.
    tilt_units : str
        ``"degrees"``, or ``"counts"`` when the descriptor gives tilt no
        angular unit (the counts are passed through).
    quirks : tuple of str
        Ids of the quirk entries (:mod:`capture.hid.quirks`) applied.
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
    size_source: str = ""
    tilt_units: str = "degrees"
    quirks: tuple[str, ...] = ()

    STATE_NAMES: ClassVar[tuple[str, ...]] = ("in_range", "tip", "barrel", "secondary_barrel", "invert", "eraser")

    def bitfields(self) -> dict[str, BitField]:
        """Every BitField of the layout by name."""
        names = ("x", "y", "pressure", "tilt_x", "tilt_y") + self.STATE_NAMES
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}

    @cached_property
    def needed_bytes(self) -> int:
        """Bytes a report needs to hold every field."""
        return max(bf.end_byte for bf in self.bitfields().values())

    def field_units(self) -> dict[str, str]:
        """The unit of each value this layout gives, by sample field name.

        ``x``/``y``: ``"mm"`` or ``"counts"``; ``pressure``: ``"0..1"``;
        ``tilt_x``/``tilt_y``: ``"degrees"`` or ``"counts"``.  Values the
        layout does not carry are left out.
        """
        out = {"x": self.units, "y": self.units}
        if self.pressure is not None:
            out["pressure"] = "0..1"
        for n in ("tilt_x", "tilt_y"):
            if getattr(self, n) is not None:
                out[n] = self.tilt_units
        return out

    def with_size(self, width_mm: float, height_mm: float, source: str) -> "PenLayout":
        """This layout with X/Y mapped to millimetres over a known active area.

        The logical range of each axis is taken to span the area (as the
        compatibility reports of tablets do: 0..32767 or 0..2047 across the
        whole surface).

        Parameters
        ----------
        width_mm, height_mm : float
            Active area in millimetres (positive).
        source : str
            Where the size comes from (kept in :attr:`size_source`).

        Raises
        ------
        ReportError
            A non-positive size or an axis without a range.
        """
        if not (width_mm > 0 and height_mm > 0 and math.isfinite(width_mm) and math.isfinite(height_mm)):
            raise ReportError(f"with_size: expected a positive width and height in mm, got {width_mm} x {height_mm}")

        def axis(bf: BitField, size: float) -> BitField:
            span = bf.logical_max - bf.logical_min
            if span <= 0:
                raise ReportError(f"with_size: the axis at bit {bf.bit_offset} has no logical range ({bf.logical_min}..{bf.logical_max})")
            sc = size / span
            return replace(bf, scale=sc, offset=-sc * bf.logical_min)

        return replace(
            self, x=axis(self.x, width_mm), y=axis(self.y, height_mm), units="mm", width=float(width_mm), height=float(height_mm), size_source=source
        )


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
    if units == "mm":
        kw["size_source"] = f"report descriptor (input report {report.report_id}: physical range and length unit of X/Y)"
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
            else:  # no angular unit: the counts are passed through, and labelled so
                kw[name] = _bit(f, i)
                kw["tilt_units"] = "counts"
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


def harmonise_units(layouts: Sequence[PenLayout]) -> list[PenLayout]:
    """Give every layout of one stream the same units for X and Y.

    A descriptor may declare one report in inches and another (the
    "absolute mouse" compatibility report) without units: decoded as is,
    the stream would mix millimetres and counts.  Each counts layout is
    mapped onto the active area of the first millimetre layout (both
    reports span the whole surface).  When no layout knows a size, every
    layout is mapped onto the first one's count range, so the stream is in
    one kind of counts.

    Returns
    -------
    list of PenLayout
        Same order; layouts already consistent are returned unchanged.
    """
    lays = list(layouts)
    if not lays:
        return lays
    ref = next((lay for lay in lays if lay.units == "mm"), None)
    out = []
    for lay in lays:
        if ref is not None and lay.units != "mm":
            try:
                lay = lay.with_size(ref.width, ref.height, f"{ref.size_source or 'the millimetre layout'}, mapped from report {ref.report_id}'s area "
                                    f"(report {lay.report_id} declares no length unit)")
            except ReportError:  # an axis without a range cannot be mapped; it stays in counts (and says so)
                pass
        elif ref is None and lay is not lays[0] and (lay.width, lay.height) != (lays[0].width, lays[0].height) and lay.width > 0 and lay.height > 0:
            sx, sy = lays[0].width / lay.width, lays[0].height / lay.height
            lay = replace(lay, x=replace(lay.x, scale=lay.x.scale * sx, offset=lay.x.offset * sx),
                          y=replace(lay.y, scale=lay.y.scale * sy, offset=lay.y.offset * sy), width=lays[0].width, height=lays[0].height)
        out.append(lay)
    return out


_log = logging.getLogger("capture.hid")


class PenDecoder:
    """Decode pen reports of one or more layouts into samples.

    Parameters
    ----------
    layouts : sequence of PenLayout
        One per report id (the first layout wins where ids repeat).  Their
        units are made consistent (:func:`harmonise_units`).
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
    decoded : int
        Samples produced so far.
    ignored_ids : collections.Counter
        Report id -> reports ignored (what :meth:`empty_take_problem` names).
    warnings : list of str
        One line per field whose raw values went past its declared logical
        maximum (each also logged once on logger ``capture.hid``).
    learned : dict of (int, str) to int
        (report id, field) -> the largest raw count seen past the declared
        maximum; the field's range is that from then on.
    notes : list of str
        What the decoder decided about the stream (e.g. which reading of
        the in-range bits a tablet uses).
    """

    def __init__(self, layouts: Sequence[PenLayout], *, allow_padding: bool = False) -> None:
        if not layouts:
            raise ReportError("PenDecoder: no pen layout given; the descriptor describes no pen and no profile matches")
        self.layouts: dict[int, PenLayout] = {}
        for lay in harmonise_units(layouts):
            self.layouts.setdefault(lay.report_id, lay)
        self.allow_padding = allow_padding
        self.ignored = 0
        self.rejected = 0
        self.decoded = 0
        self.ignored_ids: Counter = Counter()
        self.warnings: list[str] = []
        self.learned: dict[tuple[int, str], int] = {}
        self.notes: list[str] = []
        self._polarity: dict[int, list[int]] = {}

    @property
    def primary(self) -> PenLayout:
        """The first layout (its units and extent describe the stream)."""
        return next(iter(self.layouts.values()))

    @property
    def expected_ids(self) -> list[int]:
        """Report ids the decoder turns into samples."""
        return sorted(self.layouts)

    def empty_take_problem(self) -> str | None:
        """Why a take gave no sample although reports came, or None.

        Returns
        -------
        str or None
            A sentence naming the report ids seen (with counts) and the ones
            expected, when every report was ignored or rejected; None when
            samples were decoded or no report came at all.
        """
        return empty_take_message(self.decoded, self.ignored_ids, self.rejected, self.expected_ids)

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
            are always skipped and counted in :attr:`ignored` and
            :attr:`ignored_ids`.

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
        layouts = self.layouts
        fallback = layouts.get(0)
        for k, r in enumerate(reps):
            rid = r[0] if r else -1
            lay = layouts.get(rid) or fallback
            if lay is None:
                self.ignored += 1
                self.ignored_ids[rid] += 1
                continue
            n = len(r)
            if n != lay.report_length and (n < lay.report_length or not self.allow_padding):
                if strict:
                    raise ReportError(f"report {k} (id {rid}) is {n} bytes: expected {lay.report_length}", min(n, lay.report_length))
                self.rejected += 1
                continue
            groups.setdefault(lay.report_id, []).append(k)
        if not groups:
            return empty_samples(0)
        if len(groups) == 1:
            (rid, idx), = groups.items()
            lay = layouts[rid]
            L = lay.report_length
            arr = as_report_array([reps[k][:L] for k in idx] if self.allow_padding else [reps[k] for k in idx], L)
            return self.decode_array(arr, times[idx] if len(idx) != len(reps) else times, lay)
        parts, order = [], []
        for rid, idx in groups.items():
            lay = layouts[rid]
            arr = as_report_array([reps[k][: lay.report_length] for k in idx], lay.report_length)
            parts.append(self.decode_array(arr, times[idx], lay))
            order.extend(idx)
        out = np.concatenate(parts)
        return out[np.argsort(np.asarray(order), kind="stable")]

    def _past_maximum(self, lay: PenLayout, name: str, top: int) -> PenLayout:
        """Learn a field's range from a raw count past its declared maximum; warn once per field."""
        bf = getattr(lay, name)
        key = (lay.report_id, name)
        first = key not in self.learned
        self.learned[key] = top
        if name == "pressure":
            span = max(top - bf.logical_min, 1)
            new = replace(bf, scale=1.0 / span, offset=-bf.logical_min / span, logical_max=top)
            lay = replace(lay, pressure=new, max_pressure_count=top)
        else:  # positions keep their mm per count; the extent grows
            new = replace(bf, logical_max=top)
            ext = abs(new.scale * (top - bf.logical_min))
            lay = replace(lay, **{name: new, ("width" if name == "x" else "height"): ext})
        if first:
            msg = (
                f"report {lay.report_id} {name}: raw value {top} is past the declared logical maximum {bf.logical_max}; "
                f"the range 0..{top} is used from now on"
                + (" (pressure is normalised to it; reports decoded before this are not re-scaled)" if name == "pressure" else "")
            )
            self.warnings.append(msg)
            _log.warning("%s", msg)
        if self.layouts.get(lay.report_id) is not None:
            self.layouts[lay.report_id] = lay
        return lay

    def _detect_in_range(self, lay: PenLayout, data: np.ndarray) -> PenLayout:
        """Decide which meaning of the in-range bits a stream uses (an ``in_range_bit`` quirk with ``detect``).

        Evidence accumulates per report id: a touching report (tip bit) with
        the declared In Range bit clear but the marker bit set means the
        quirk's reading; with it set, the declared one.  Without three
        touches, the state most of 32 reports are in counts as "in range"
        (a leaving report comes once).  Until then each batch uses the
        current leader; once decided, the layout is fixed and a note says so.
        """
        det = lay.extra["in_range_detect"]
        rid = lay.report_id
        declared = det["declared"].truth(data)
        marker = BitField(det["marker_bit"], 1).truth(data)
        tip = BitField(det["tip_bit"], 1).truth(data)
        ev = self._polarity.setdefault(rid, [0, 0, 0, 0])
        ev[0] += int((tip & declared).sum())
        ev[1] += int((tip & ~declared & marker).sum())
        ev[2] += int(declared.sum())
        ev[3] += int((~declared & marker).sum())
        decided = ev[0] + ev[1] >= 3 or ev[2] + ev[3] >= 32
        quirk_reading = ev[1] > ev[0] if ev[0] != ev[1] else ev[3] >= ev[2]
        chosen = det["quirk"] if quirk_reading else det["declared"]
        if not decided:
            return replace(lay, in_range=chosen)
        extra = {k: v for k, v in lay.extra.items() if k != "in_range_detect"}
        quirks = lay.quirks if quirk_reading else tuple(q for q in lay.quirks if q != det["id"])
        new = replace(lay, in_range=chosen, extra=extra, quirks=quirks)
        msg = (
            f"report {rid}: in range read from bits {det['declared'].bit_offset % 8}-{det['marker_bit'] % 8} of byte "
            f"{det['marker_bit'] // 8} equal to binary 10, as quirk {det['id']} says (touches with the declared In Range bit clear: "
            f"{ev[1]}, set: {ev[0]})"
            if quirk_reading
            else f"report {rid}: the In Range bit means what the descriptor declares (quirk {det['id']} not needed: touches with it set: {ev[0]}, clear: {ev[1]})"
        )
        self.notes.append(msg)
        _log.info("%s", msg)
        if rid in self.layouts:
            self.layouts[rid] = new
        return new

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

        Notes
        -----
        Raw pressure or X/Y counts past the field's declared logical maximum
        are not clipped silently: the first time per field a warning says
        which field and the largest count seen (:attr:`warnings`), and that
        range is used from then on (:attr:`learned`).
        """
        lay = layout or self.primary
        if (self.learned or self.notes) and layout is not None:
            cur = self.layouts.get(layout.report_id)
            if cur is not None and cur is not layout and cur.source == layout.source:
                lay = cur  # a range learned since the caller took the layout
        if data.ndim != 2 or data.shape[1] < lay.needed_bytes:
            raise ReportError(f"decode_array: expected shape (n, >= {lay.needed_bytes}), got {data.shape}")
        n = data.shape[0]
        out = np.empty(n, dtype=SAMPLE_DTYPE)
        out["t"] = np.nan if t is None else t
        out["device_t"] = np.nan
        out["z"] = np.nan
        if n == 0:
            return out
        if lay.extra and "in_range_detect" in lay.extra:
            lay = self._detect_in_range(lay, data)
        in_range = lay.in_range.truth(data) if lay.in_range is not None else None
        all_in = in_range is None or bool(in_range.all())
        if in_range is None:
            in_range = np.ones(n, dtype=bool)
        cx, cy = lay.x.counts(data), lay.y.counts(data)
        cp = lay.pressure.counts(data) if lay.pressure is not None else None
        if all_in or in_range.any():  # out-of-range reports may hold anything (0x7fff, stale values): not checked
            for name, c in (("pressure", cp), ("x", cx), ("y", cy)):
                bf = getattr(lay, name)
                if c is None or bf.logical_max <= bf.logical_min:
                    continue
                top = int(c.max() if all_in else c[in_range].max())
                if top > bf.logical_max:
                    lay = self._past_maximum(lay, name, top)
        tip = lay.tip.truth(data) if lay.tip is not None else None
        pressure = np.clip(lay.pressure.offset + lay.pressure.scale * cp, 0.0, 1.0) if cp is not None else None
        if tip is None:
            tip = pressure > 0 if pressure is not None else np.zeros(n, dtype=bool)
        if not all_in:
            tip &= in_range
        eraser = None
        for bf in (lay.invert, lay.eraser):
            if bf is not None:
                e = bf.truth(data)
                eraser = e if eraser is None else eraser | e
        if eraser is not None and not all_in:
            eraser &= in_range
        nan = np.float64(np.nan)
        xv = lay.x.offset + lay.x.scale * cx
        yv = lay.y.offset + lay.y.scale * cy
        if all_in:
            out["x"] = xv
            out["y"] = yv
            out["pressure"] = pressure if pressure is not None else np.nan
            out["tilt_x"] = lay.tilt_x.values(data) if lay.tilt_x is not None else np.nan
            out["tilt_y"] = lay.tilt_y.values(data) if lay.tilt_y is not None else np.nan
        else:
            out["x"] = np.where(in_range, xv, nan)
            out["y"] = np.where(in_range, yv, nan)
            out["pressure"] = np.where(in_range, pressure, 0.0) if pressure is not None else np.nan
            out["tilt_x"] = np.where(in_range, lay.tilt_x.values(data), nan) if lay.tilt_x is not None else np.nan
            out["tilt_y"] = np.where(in_range, lay.tilt_y.values(data), nan) if lay.tilt_y is not None else np.nan
        buttons = tip.astype(np.uint32)
        if lay.barrel is not None:
            b = lay.barrel.truth(data)
            buttons |= (b if all_in else b & in_range).astype(np.uint32) << np.uint32(1)
        if lay.secondary_barrel is not None:
            b = lay.secondary_barrel.truth(data)
            buttons |= (b if all_in else b & in_range).astype(np.uint32) << np.uint32(2)
        out["buttons"] = buttons
        if all_in:
            flags = np.full(n, FLAG_IN_RANGE | FLAG_VALID, dtype=np.uint16)
        else:
            flags = np.where(in_range, FLAG_IN_RANGE | FLAG_VALID, 0).astype(np.uint16)
        flags |= tip.astype(np.uint16) * np.uint16(FLAG_CONTACT)
        if eraser is not None:
            flags |= eraser.astype(np.uint16) * np.uint16(FLAG_ERASER)
        out["flags"] = flags
        self.decoded += n
        return out


def empty_take_message(decoded: int, ignored_ids: Counter | dict, rejected: int, expected: Sequence[int]) -> str | None:
    """The sentence for a take whose every report was ignored (None if it is not such a take).

    Parameters
    ----------
    decoded : int
        Samples decoded.
    ignored_ids : mapping of int to int
        Report id -> reports ignored (-1 for empty reports).
    rejected : int
        Reports of a pen id with the wrong length.
    expected : sequence of int
        Report ids the decoder decodes.
    """
    seen = sum(ignored_ids.values()) + rejected
    if decoded or not seen:
        return None
    ids = ", ".join(f"{rid} ({k} report{'s' if k != 1 else ''})" for rid, k in sorted(ignored_ids.items()))
    parts = [f"every one of the {seen} reports was ignored: report ids seen: {ids or 'none'}"]
    if rejected:
        parts.append(f"{rejected} report(s) of a pen id had the wrong length")
    parts.append(f"the pen layout(s) expect report id(s) {', '.join(str(r) for r in expected) or 'none'}")
    return "; ".join(parts) + (
        ". The tablet sends reports its descriptor does not describe as a pen (a vendor mode or quirk perftime does not know): "
        "record a capture (raw=FILE) and open an issue with it, or try another interface=N"
    )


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
    "harmonise_units",
    "empty_take_message",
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

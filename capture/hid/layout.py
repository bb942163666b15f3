"""Pen layouts: where each pen value sits in an input report and what its counts mean (pure).

A :class:`PenLayout` says where each pen value sits in one input report (bit
offset, size, signedness, as :class:`BitField` s) and how counts map to
physical units.  Layouts come from a report descriptor
(:func:`layouts_from_descriptor`, using the digitizer usages In Range, Tip
Switch, Barrel / Secondary Barrel Switch, Invert, Eraser, Tip Pressure, X/Y
Tilt and Generic Desktop X/Y) or from a device profile
(:mod:`capture.hid.profiles`) for tablets whose descriptor does not describe
the pen; :func:`harmonise_units` puts the layouts of one stream in one unit.
The decoder that reads reports through them is :mod:`capture.hid.pen`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import ClassVar, Sequence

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


def usage_map(report: Report) -> dict[int, tuple[Field, int]]:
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
    um = usage_map(report)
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
        um = usage_map(rep)
        if _is_pen_report(rep, um):
            out.append(layout_from_report(rep))
    out.sort(key=lambda l: (l.pressure is None, l.tilt_x is None, l.units != "mm"))
    return out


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

__all__ = [
    "WACOM_VENDOR_DIGITIZER_PAGE",
    "equivalent_usage",
    "BitField",
    "PenLayout",
    "usage_map",
    "layout_from_report",
    "layouts_from_descriptor",
    "harmonise_units",
]

"""A pure parser of HID report descriptors (bytes in, fields out).

The whole item grammar of the USB HID 1.11 specification (section 6.2.2):
short items (main, global, local), long items, push/pop of the global state,
report ids, usage pages and extended (32-bit) usages, usage ranges,
logical and physical ranges, units and unit exponents, collections,
array and variable main items, constant padding and delimiters.

:func:`parse_descriptor` returns a :class:`ReportDescriptor` holding every
item (:class:`Item`) and, for each report (input, output, feature) and
report id, its :class:`Field` s with their bit offsets.  Bit offsets count
from the first bit of the report *as read from the device*: when the
descriptor uses report ids, the report-id byte is bits 0..7 and the first
field starts at bit 8.

Nothing here touches a device; malformed or truncated descriptors raise
:class:`~capture.hid.errors.DescriptorError` with the byte offset and what
was expected.

Usages are *extended* usages throughout: ``(usage_page << 16) | usage_id``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

from capture.hid.errors import DescriptorError

# -- usage pages and usages we name ---------------------------------------------------
PAGE_GENERIC_DESKTOP = 0x01
PAGE_BUTTON = 0x09
PAGE_DIGITIZER = 0x0D


def usage(page: int, uid: int) -> int:
    """The extended usage ``(page << 16) | uid``."""
    return (page << 16) | uid


GD_POINTER = usage(0x01, 0x01)
GD_MOUSE = usage(0x01, 0x02)
GD_X = usage(0x01, 0x30)
GD_Y = usage(0x01, 0x31)
GD_Z = usage(0x01, 0x32)
GD_WHEEL = usage(0x01, 0x38)
DIG_DIGITIZER = usage(0x0D, 0x01)
DIG_PEN = usage(0x0D, 0x02)
DIG_TOUCH_SCREEN = usage(0x0D, 0x04)
DIG_TOUCH_PAD = usage(0x0D, 0x05)
DIG_STYLUS = usage(0x0D, 0x20)
DIG_PUCK = usage(0x0D, 0x21)
DIG_FINGER = usage(0x0D, 0x22)
DIG_TIP_PRESSURE = usage(0x0D, 0x30)
DIG_BARREL_PRESSURE = usage(0x0D, 0x31)
DIG_IN_RANGE = usage(0x0D, 0x32)
DIG_TOUCH = usage(0x0D, 0x33)
DIG_X_TILT = usage(0x0D, 0x3D)
DIG_Y_TILT = usage(0x0D, 0x3E)
DIG_TIP_SWITCH = usage(0x0D, 0x42)
DIG_SECONDARY_TIP_SWITCH = usage(0x0D, 0x43)
DIG_BARREL_SWITCH = usage(0x0D, 0x44)
DIG_ERASER = usage(0x0D, 0x45)
DIG_TABLET_PICK = usage(0x0D, 0x46)
DIG_CONFIDENCE = usage(0x0D, 0x47)
DIG_INVERT = usage(0x0D, 0x3C)
DIG_SECONDARY_BARREL_SWITCH = usage(0x0D, 0x5A)
DIG_TRANSDUCER_SERIAL = usage(0x0D, 0x5B)

USAGE_NAMES: dict[int, str] = {
    GD_POINTER: "Pointer",
    GD_MOUSE: "Mouse",
    GD_X: "X",
    GD_Y: "Y",
    GD_Z: "Z",
    GD_WHEEL: "Wheel",
    DIG_DIGITIZER: "Digitizer",
    DIG_PEN: "Pen",
    DIG_TOUCH_SCREEN: "Touch Screen",
    DIG_TOUCH_PAD: "Touch Pad",
    DIG_STYLUS: "Stylus",
    DIG_PUCK: "Puck",
    DIG_FINGER: "Finger",
    DIG_TIP_PRESSURE: "Tip Pressure",
    DIG_BARREL_PRESSURE: "Barrel Pressure",
    DIG_IN_RANGE: "In Range",
    DIG_TOUCH: "Touch",
    DIG_X_TILT: "X Tilt",
    DIG_Y_TILT: "Y Tilt",
    DIG_TIP_SWITCH: "Tip Switch",
    DIG_SECONDARY_TIP_SWITCH: "Secondary Tip Switch",
    DIG_BARREL_SWITCH: "Barrel Switch",
    DIG_ERASER: "Eraser",
    DIG_TABLET_PICK: "Tablet Pick",
    DIG_CONFIDENCE: "Confidence",
    DIG_INVERT: "Invert",
    DIG_SECONDARY_BARREL_SWITCH: "Secondary Barrel Switch",
    DIG_TRANSDUCER_SERIAL: "Transducer Serial Number",
}


def usage_name(u: int) -> str:
    """A short name for an extended usage, ``"PPPP:UUUU"`` in hex when we have none."""
    if u in USAGE_NAMES:
        return USAGE_NAMES[u]
    if (u >> 16) == PAGE_BUTTON:
        return f"Button {u & 0xFFFF}"
    return f"{u >> 16:04X}:{u & 0xFFFF:04X}"


# -- items -----------------------------------------------------------------------------
MAIN, GLOBAL, LOCAL, RESERVED, LONG = "main", "global", "local", "reserved", "long"

_MAIN_NAMES = {0x8: "Input", 0x9: "Output", 0xB: "Feature", 0xA: "Collection", 0xC: "End Collection"}
_GLOBAL_NAMES = {
    0x0: "Usage Page",
    0x1: "Logical Minimum",
    0x2: "Logical Maximum",
    0x3: "Physical Minimum",
    0x4: "Physical Maximum",
    0x5: "Unit Exponent",
    0x6: "Unit",
    0x7: "Report Size",
    0x8: "Report ID",
    0x9: "Report Count",
    0xA: "Push",
    0xB: "Pop",
}
_LOCAL_NAMES = {
    0x0: "Usage",
    0x1: "Usage Minimum",
    0x2: "Usage Maximum",
    0x3: "Designator Index",
    0x4: "Designator Minimum",
    0x5: "Designator Maximum",
    0x7: "String Index",
    0x8: "String Minimum",
    0x9: "String Maximum",
    0xA: "Delimiter",
}

#: main-item data bits (Input/Output/Feature)
FLAG_CONSTANT = 1 << 0
FLAG_VARIABLE = 1 << 1
FLAG_RELATIVE = 1 << 2
FLAG_WRAP = 1 << 3
FLAG_NONLINEAR = 1 << 4
FLAG_NO_PREFERRED = 1 << 5
FLAG_NULL_STATE = 1 << 6
FLAG_VOLATILE = 1 << 7
FLAG_BUFFERED_BYTES = 1 << 8

COLLECTION_TYPES = {0: "Physical", 1: "Application", 2: "Logical", 3: "Report", 4: "Named Array", 5: "Usage Switch", 6: "Usage Modifier"}

#: longest report we accept, bytes (the Linux HID core's HID_MAX_BUFFER_SIZE)
MAX_REPORT_BYTES = 16384


@dataclass(frozen=True)
class Item:
    """One descriptor item.

    Attributes
    ----------
    offset : int
        Byte offset of the item's prefix byte in the descriptor.
    kind : {"main", "global", "local", "reserved", "long"}
        Item type.
    tag : int
        Item tag (4 bits for short items, 8 bits for long items).
    name : str
        The specification's name for the item (``"Report Size"``), or
        ``"Reserved"``/``"Long Item"``.
    data : bytes
        The item's data bytes (0, 1, 2 or 4 for short items).
    """

    offset: int
    kind: str
    tag: int
    name: str
    data: bytes

    @property
    def size(self) -> int:
        """Bytes of item data."""
        return len(self.data)

    @property
    def length(self) -> int:
        """Bytes the whole item takes in the descriptor (prefix included)."""
        return len(self.data) + (3 if self.kind == LONG else 1)

    @property
    def value(self) -> int:
        """The data as an unsigned little-endian integer (0 for no data)."""
        return int.from_bytes(self.data, "little", signed=False)

    @property
    def signed_value(self) -> int:
        """The data as a signed (two's complement) little-endian integer."""
        return int.from_bytes(self.data, "little", signed=True) if self.data else 0


def iter_items(data: bytes) -> Iterable[Item]:
    """Split a descriptor into items.

    Parameters
    ----------
    data : bytes
        The raw report descriptor.

    Yields
    ------
    Item

    Raises
    ------
    DescriptorError
        An item runs past the end of the data (truncated descriptor).
    """
    buf = bytes(data)
    n = len(buf)
    i = 0
    while i < n:
        prefix = buf[i]
        if prefix == 0xFE:  # long item: FE, bDataSize, bLongItemTag, data
            if i + 3 > n:
                raise DescriptorError(f"long item header truncated: expected 3 bytes (FE, size, tag), {n - i} left", i)
            size, tag = buf[i + 1], buf[i + 2]
            if i + 3 + size > n:
                raise DescriptorError(f"long item truncated: expected {size} data bytes, {n - i - 3} left", i)
            yield Item(i, LONG, tag, "Long Item", buf[i + 3 : i + 3 + size])
            i += 3 + size
            continue
        size = (0, 1, 2, 4)[prefix & 0x3]
        typ = (prefix >> 2) & 0x3
        tag = prefix >> 4
        if i + 1 + size > n:
            raise DescriptorError(f"item 0x{prefix:02x} truncated: expected {size} data byte(s), {n - i - 1} left", i)
        payload = buf[i + 1 : i + 1 + size]
        if typ == 0:
            kind, name = MAIN, _MAIN_NAMES.get(tag, f"Reserved Main {tag:X}h")
        elif typ == 1:
            kind, name = GLOBAL, _GLOBAL_NAMES.get(tag, f"Reserved Global {tag:X}h")
        elif typ == 2:
            kind, name = LOCAL, _LOCAL_NAMES.get(tag, f"Reserved Local {tag:X}h")
        else:
            kind, name = RESERVED, "Reserved"
        yield Item(i, kind, tag, name, payload)
        i += 1 + size


# -- fields and reports ----------------------------------------------------------------
@dataclass(frozen=True)
class Field:
    """One Input, Output or Feature main item of a report.

    A field is ``count`` elements of ``bit_size`` bits each, back to back.

    Attributes
    ----------
    kind : {"input", "output", "feature"}
        Report type.
    report_id : int
        Report id, 0 when the descriptor uses none.
    bit_offset : int
        Bit offset of element 0 from the start of the report as read,
        counting the report-id byte when there is one (LSB-first, as HID
        packs reports).
    bit_size : int
        Bits per element (Report Size).
    count : int
        Elements (Report Count).
    flags : int
        The main item's data bits (``FLAG_*``).
    logical_min, logical_max : int
        Logical range of each element.
    physical_min, physical_max : int
        Physical range (equal to the logical one where the descriptor
        gives none, as the specification says).
    unit : int
        The Unit item's code (0 = none).
    unit_exponent : int
        Power of ten of the unit, -8..7.
    usages : tuple of int
        Variable fields: the extended usage of each element (length
        ``count``).  Array fields: every usage the array can report, in
        index order (``logical_min`` is index 0).
    collections : tuple of (str, int)
        Enclosing collections outermost first, as (type, extended usage).
    item_offset : int
        Byte offset of the main item in the descriptor.
    """

    kind: str
    report_id: int
    bit_offset: int
    bit_size: int
    count: int
    flags: int
    logical_min: int
    logical_max: int
    physical_min: int
    physical_max: int
    unit: int
    unit_exponent: int
    usages: tuple[int, ...]
    collections: tuple[tuple[str, int], ...] = ()
    item_offset: int = 0

    @property
    def is_constant(self) -> bool:
        """Padding or constant data."""
        return bool(self.flags & FLAG_CONSTANT)

    @property
    def is_variable(self) -> bool:
        """One value per element (as opposed to an array of usage indices)."""
        return bool(self.flags & FLAG_VARIABLE)

    @property
    def is_array(self) -> bool:
        """Elements hold indices into :attr:`usages`."""
        return not self.flags & FLAG_VARIABLE

    @property
    def is_relative(self) -> bool:
        """Values are changes, not positions."""
        return bool(self.flags & FLAG_RELATIVE)

    @property
    def has_null_state(self) -> bool:
        """Values outside the logical range mean "no value"."""
        return bool(self.flags & FLAG_NULL_STATE)

    @property
    def signed(self) -> bool:
        """Elements are two's complement (the logical minimum is negative)."""
        return self.logical_min < 0

    @property
    def bit_length(self) -> int:
        """Bits the whole field takes."""
        return self.bit_size * self.count

    @property
    def application(self) -> int:
        """Extended usage of the outermost application collection (0 if none)."""
        for ctype, u in self.collections:
            if ctype == "Application":
                return u
        return 0

    def element_offset(self, index: int) -> int:
        """Bit offset of element ``index`` (see :attr:`bit_offset`)."""
        if not 0 <= index < self.count:
            raise IndexError(index)
        return self.bit_offset + index * self.bit_size

    def usage_of(self, index: int) -> int:
        """Extended usage of element ``index`` of a variable field."""
        return self.usages[index]

    def extract(self, report: bytes, index: int = 0) -> int:
        """Value of element ``index`` in ``report`` (sign-extended if :attr:`signed`).

        Raises
        ------
        ReportError
            The report is too short for the element.
        """
        from capture.hid.errors import ReportError

        off = self.element_offset(index)
        end = off + self.bit_size
        if end > 8 * len(report):
            raise ReportError(f"report of {len(report)} bytes too short for a {self.bit_size}-bit value at bit {off}", off // 8)
        first, last = off // 8, (end + 7) // 8
        raw = int.from_bytes(report[first:last], "little") >> (off - 8 * first)
        raw &= (1 << self.bit_size) - 1
        if self.signed and self.bit_size and raw >> (self.bit_size - 1):
            raw -= 1 << self.bit_size
        return raw


@dataclass(frozen=True)
class Report:
    """All fields of one report type and id.

    Attributes
    ----------
    kind : {"input", "output", "feature"}
    report_id : int
        0 when the descriptor uses no report ids.
    fields : tuple of Field
        In descriptor order.
    byte_length : int
        Bytes of the report as read from the device, report-id byte included.
    """

    kind: str
    report_id: int
    fields: tuple[Field, ...]
    byte_length: int

    def find(self, u: int) -> list[tuple[Field, int]]:
        """Every (field, element index) of a variable field carrying usage ``u``."""
        out = []
        for f in self.fields:
            if f.is_variable and not f.is_constant:
                out.extend((f, i) for i, fu in enumerate(f.usages) if fu == u)
        return out

    @property
    def usages(self) -> set[int]:
        """Usages of the report's non-constant variable elements."""
        return {u for f in self.fields if f.is_variable and not f.is_constant for u in f.usages}


@dataclass
class _Globals:
    usage_page: int = 0
    logical_min: int = 0
    logical_max: int = 0
    logical_max_raw: bytes = b""
    physical_min: int = 0
    physical_max: int = 0
    physical_max_raw: bytes = b""
    unit_exponent: int = 0
    unit: int = 0
    report_size: int = 0
    report_id: int = 0
    report_count: int = 0

    def copy(self) -> "_Globals":
        return _Globals(**self.__dict__)


@dataclass(frozen=True)
class ReportDescriptor:
    """A parsed report descriptor.

    Attributes
    ----------
    data : bytes
        The descriptor as given.
    items : tuple of Item
        Every item in order.
    fields : tuple of Field
        Every Input/Output/Feature field in order (zero-size ones omitted).
    reports : dict of (str, int) to Report
        Keyed by (kind, report id).
    uses_report_ids : bool
        Whether reports start with a report-id byte.
    warnings : tuple of str
        Oddities that do not stop parsing (unclosed collections, reserved
        items), each naming its byte offset.
    """

    data: bytes
    items: tuple[Item, ...]
    fields: tuple[Field, ...]
    reports: dict[tuple[str, int], Report]
    uses_report_ids: bool
    warnings: tuple[str, ...] = field(default=())

    @property
    def input_reports(self) -> dict[int, Report]:
        """Input reports by report id."""
        return {rid: r for (kind, rid), r in self.reports.items() if kind == "input"}

    def input_report(self, report_id: int) -> Report:
        """The input report with this id.

        Raises
        ------
        DescriptorError
            The descriptor declares no such input report.
        """
        try:
            return self.reports[("input", report_id)]
        except KeyError:
            known = ", ".join(str(r) for r in sorted(self.input_reports)) or "none"
            raise DescriptorError(f"no input report with id {report_id}; the descriptor declares ids: {known}") from None


def _unit_exponent(item: Item) -> int:
    if item.size == 1 and item.value <= 0xF:  # the usual 4-bit two's complement nibble
        v = item.value
        return v - 16 if v >= 8 else v
    e = item.signed_value
    if -8 <= e <= 7:
        return e
    v = item.value & 0xF  # only the low nibble is meaningful (HID 1.11, 6.2.2.7)
    return v - 16 if v >= 8 else v


def _maximum(raw: bytes, minimum: int) -> int:
    """A Logical/Physical Maximum: signed, unless that would fall below the minimum."""
    signed = int.from_bytes(raw, "little", signed=True) if raw else 0
    if signed < minimum:
        return int.from_bytes(raw, "little", signed=False)
    return signed


def parse_descriptor(data: bytes | bytearray | memoryview) -> ReportDescriptor:
    """Parse a HID report descriptor.

    Parameters
    ----------
    data : bytes-like
        The raw descriptor (e.g. from ``/sys/class/hidraw/*/device/report_descriptor``
        or ``hid.device().get_report_descriptor()``).

    Returns
    -------
    ReportDescriptor

    Raises
    ------
    DescriptorError
        Truncated items, Pop without Push, End Collection without
        Collection, a Report ID of 0 or above 255, a report longer than
        :data:`MAX_REPORT_BYTES`, usage ranges that are inverted or not
        paired, or a descriptor that is not bytes.  The message names the
        byte offset and what was expected.

    Notes
    -----
    A Logical or Physical Maximum is read as signed unless that makes it
    smaller than the minimum (many descriptors write ``25 FF`` for 255).
    Physical ranges that are both zero are taken equal to the logical
    range.  A 1-byte Unit Exponent of 0..15 is the 4-bit two's complement
    nibble of the specification; other sizes are signed integers, and where
    those fall outside -8..7 only their low nibble is used.
    """
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise DescriptorError(f"expected the descriptor as bytes, got {type(data).__name__}")
    buf = bytes(data)
    if not buf:
        raise DescriptorError("empty report descriptor: expected at least one item", 0)
    items = tuple(iter_items(buf))
    parser = _DescriptorParser()
    for it in items:
        parser.item(it)
    return parser.descriptor(buf, items)


class _DescriptorParser:
    """The parser's state while it reads a descriptor's items in order.

    Global items set :attr:`g` (a :class:`_Globals`, pushed and popped on
    :attr:`stack`), local items collect the usages of the next main item,
    and main items open and close collections or lay down fields (their
    bit offsets counted per report in :attr:`bits`).
    """

    def __init__(self) -> None:
        self.g = _Globals()
        self.stack: list[_Globals] = []
        self.local_usages: list[int] = []
        self.usage_min: int | None = None
        self.usage_min_at = 0
        self.usage_ranges: list[tuple[int, int]] = []
        self.collections: list[tuple[str, int]] = []
        self.collection_at: list[int] = []
        self.warnings: list[str] = []
        self.bits: dict[tuple[str, int], int] = {}
        self.pending: list[tuple[str, int, int, dict]] = []  # (kind, report id, relative bit offset, field kwargs)
        self.uses_ids = False
        self.delimiter_depth = 0

    def reset_local(self) -> None:
        self.local_usages.clear()
        self.usage_ranges.clear()
        self.usage_min = None

    def extend(self, item: Item) -> int:
        if item.size == 4:
            return item.value  # extended usage: page in the high 16 bits
        return (self.g.usage_page << 16) | item.value

    def item(self, it: Item) -> None:
        """Apply one item."""
        if it.kind == GLOBAL:
            self.global_item(it)
        elif it.kind == LOCAL:
            self.local_item(it)
        elif it.kind == MAIN:
            self.main_item(it)
        elif it.kind == RESERVED:
            self.warnings.append(f"byte {it.offset}: reserved item type ignored")
        else:
            self.warnings.append(f"byte {it.offset}: long item (tag {it.tag:02X}h, {it.size} bytes) ignored")

    def global_item(self, it: Item) -> None:
        """Usage page, logical and physical ranges, units, report size, id and count; Push and Pop."""
        g = self.g
        t = it.tag
        if t == 0x0:
            g.usage_page = it.value & 0xFFFF
        elif t == 0x1:
            g.logical_min = it.signed_value
        elif t == 0x2:
            g.logical_max_raw = it.data
        elif t == 0x3:
            g.physical_min = it.signed_value
        elif t == 0x4:
            g.physical_max_raw = it.data
        elif t == 0x5:
            g.unit_exponent = _unit_exponent(it)
        elif t == 0x6:
            g.unit = it.value
        elif t == 0x7:
            g.report_size = it.value
            if g.report_size > 8 * MAX_REPORT_BYTES:
                raise DescriptorError(f"Report Size {g.report_size} bits: expected at most {8 * MAX_REPORT_BYTES}", it.offset)
        elif t == 0x8:
            if it.value == 0 or it.value > 255:
                raise DescriptorError(f"Report ID {it.value}: expected 1..255", it.offset)
            g.report_id = it.value
            self.uses_ids = True
        elif t == 0x9:
            g.report_count = it.value
        elif t == 0xA:
            self.stack.append(g.copy())
            if len(self.stack) > 256:
                raise DescriptorError("more than 256 nested Push items", it.offset)
        elif t == 0xB:
            if not self.stack:
                raise DescriptorError("Pop without a matching Push", it.offset)
            self.g = self.stack.pop()
        else:
            self.warnings.append(f"byte {it.offset}: reserved global item tag {t:X}h ignored")

    def local_item(self, it: Item) -> None:
        """Usages and usage ranges for the next main item; delimiters."""
        t = it.tag
        if t == 0x0:
            self.local_usages.append(self.extend(it))
        elif t == 0x1:
            self.usage_min = self.extend(it)
            self.usage_min_at = it.offset
        elif t == 0x2:
            usage_min = self.usage_min
            if usage_min is None:
                raise DescriptorError("Usage Maximum without a preceding Usage Minimum", it.offset)
            umax = self.extend(it)
            if it.size != 4 and (usage_min >> 16) != (umax >> 16):
                umax = (usage_min & 0xFFFF0000) | (umax & 0xFFFF)
            if umax < usage_min:
                raise DescriptorError(
                    f"Usage Maximum 0x{umax & 0xFFFF:x} below Usage Minimum 0x{usage_min & 0xFFFF:x} (byte {self.usage_min_at})", it.offset
                )
            self.usage_ranges.append((usage_min, umax))
            self.usage_min = None
        elif t == 0xA:
            if it.value == 1:
                self.delimiter_depth += 1
            elif it.value == 0:
                if self.delimiter_depth == 0:
                    raise DescriptorError("Delimiter close without an open", it.offset)
                self.delimiter_depth -= 1
        # designators and strings carry nothing we decode

    def main_item(self, it: Item) -> None:
        """Collection, End Collection, and the Input, Output and Feature items that make fields."""
        t = it.tag
        if t == 0xA:  # Collection
            ctype = COLLECTION_TYPES.get(it.value & 0xFF, f"Vendor {it.value:02X}h")
            cu = self.local_usages[0] if self.local_usages else (self.usage_ranges[0][0] if self.usage_ranges else 0)
            self.collections.append((ctype, cu))
            self.collection_at.append(it.offset)
            self.reset_local()
        elif t == 0xC:  # End Collection
            if not self.collections:
                raise DescriptorError("End Collection without an open Collection", it.offset)
            self.collections.pop()
            self.collection_at.pop()
            self.reset_local()
        elif t in (0x8, 0x9, 0xB):
            self.data_item(it, {0x8: "input", 0x9: "output", 0xB: "feature"}[t])
            self.reset_local()
        else:
            self.warnings.append(f"byte {it.offset}: reserved main item tag {t:X}h ignored")
            self.reset_local()

    def data_item(self, it: Item, kind: str) -> None:
        """Lay down ``Report Count`` fields of ``Report Size`` bits in report ``(kind, id)``."""
        g = self.g
        size, count = g.report_size, g.report_count
        key = (kind, g.report_id)
        start = self.bits.get(key, 0)
        if size * count > 8 * MAX_REPORT_BYTES or start + size * count > 8 * MAX_REPORT_BYTES:
            raise DescriptorError(
                f"{kind} report {g.report_id} would be longer than {MAX_REPORT_BYTES} bytes "
                f"(Report Size {size} x Report Count {count})",
                it.offset,
            )
        self.bits[key] = start + size * count
        if self.usage_min is not None:
            self.warnings.append(f"byte {self.usage_min_at}: Usage Minimum without Usage Maximum ignored")
        flags = it.value
        lmin = g.logical_min
        lmax = _maximum(g.logical_max_raw, lmin)
        pmin = g.physical_min
        pmax = _maximum(g.physical_max_raw, pmin)
        if pmin == 0 and pmax == 0:
            pmin, pmax = lmin, lmax
        if not (size and count):
            return
        kw = dict(
            bit_size=size,
            count=count,
            flags=flags,
            logical_min=lmin,
            logical_max=lmax,
            physical_min=pmin,
            physical_max=pmax,
            unit=g.unit,
            unit_exponent=g.unit_exponent,
            usages=self.field_usages(it, flags, count),
            collections=tuple(self.collections),
            item_offset=it.offset,
        )
        self.pending.append((kind, g.report_id, start, kw))

    def field_usages(self, it: Item, flags: int, count: int) -> tuple[int, ...]:
        """The usages of a main item: one per value for a variable item (the last repeated), else the array's list."""
        if flags & FLAG_VARIABLE:
            us: list[int] = []
            for u in self.local_usages:
                if len(us) >= count:
                    break
                us.append(u)
            for lo, hi in self.usage_ranges:
                if len(us) >= count:
                    break
                us.extend(range(lo, min(hi, lo + count - len(us) - 1) + 1))
            if us and len(us) < count:
                us.extend([us[-1]] * (count - len(us)))
            elif not us:
                us = [0] * count
            return tuple(us[:count])
        arr = list(self.local_usages)
        for lo, hi in self.usage_ranges:
            if hi - lo > 0xFFFF:
                raise DescriptorError(f"usage range of {hi - lo + 1} usages: expected at most 65536", it.offset)
            arr.extend(range(lo, hi + 1))
        return tuple(arr)

    def descriptor(self, buf: bytes, items: tuple[Item, ...]) -> ReportDescriptor:
        """The fields and reports laid down, with the warnings of what was left open."""
        warnings = self.warnings
        for at in self.collection_at:
            warnings.append(f"byte {at}: Collection never closed")
        if self.stack:
            warnings.append(f"{len(self.stack)} Push item(s) never popped")
        base = 8 if self.uses_ids else 0
        fields = tuple(Field(kind=k, report_id=rid, bit_offset=base + off, **kw) for k, rid, off, kw in self.pending)
        reports: dict[tuple[str, int], Report] = {}
        for key, nbits in self.bits.items():
            fs = tuple(f for f in fields if (f.kind, f.report_id) == key)
            if nbits == 0 and not fs:
                continue
            reports[key] = Report(key[0], key[1], fs, (base + nbits + 7) // 8)
        return ReportDescriptor(buf, items, fields, reports, self.uses_ids, tuple(warnings))

__all__ = [
    "Item",
    "Field",
    "Report",
    "ReportDescriptor",
    "iter_items",
    "parse_descriptor",
    "usage",
    "usage_name",
    "USAGE_NAMES",
]

"""The UC-Logic / Huion vendor protocol: pen parameters from USB string descriptors (pure).

Many Huion, Gaomon, Ugee, XP-Pen and UC-Logic tablets keep their pen in a
compatibility mode until the host reads a particular USB *string*
descriptor.  The answer is not text: it packs the pen's parameters, and
reading it switches the tablet to its vendor report layout.  The facts below
are those the Linux ``hid-uclogic`` driver (``hid-uclogic-params.c``)
documents, checked against the string-descriptor probes of the DIGImend
tablet database (Huion H640P, New 1060 Plus, H58L; XP-Pen G430, Deco 01 v2).
Offsets count from the start of the string descriptor (byte 0
``bLength``, byte 1 ``bDescriptorType`` = 3):

protocol 2 (string 200, at least 18 bytes, not plain UTF-16 text)
    maximum X = 24-bit little-endian at byte 2, maximum Y = 24-bit at byte
    5, maximum pressure = 16-bit at byte 8, resolution (counts per inch) =
    16-bit at byte 10.  Pen reports then come as id 8, 12 bytes
    (:class:`capture.hid.vendor.UCLogicV2`).
protocol 1 (string 100, at least 12 bytes)
    maximum X = 16-bit little-endian at byte 2, maximum Y = 16-bit at byte
    4, maximum pressure = 16-bit at byte 8, resolution = 16-bit at byte 10.
    Pen reports then come as id 7, 8 bytes: byte 1 bit 0 tip, bit 1
    barrel, bit 2 secondary barrel, bits 6-7 = binary 10 while in range
    (0xC0 when the pen leaves: ``hid-uclogic`` calls this in-range
    "inverted"); X, Y, pressure 16-bit little-endian at bytes 2, 4, 6.

hidapi hands a string descriptor over as text (UTF-16 code units), so
:func:`string_descriptor_bytes` rebuilds the bytes from it.
:func:`read_params` runs the handshake over any callable that reads a
string by index (``hid.device().get_indexed_string``); nothing here opens a
device.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from capture.hid.errors import ReportError
from capture.hid.layout import BitField, PenLayout

#: vendor ids whose tablets may speak the protocol (Huion/Gaomon, UC-Logic/Ugee/Yiynova, XP-Pen)
UCLOGIC_VENDOR_IDS = {0x256C: "Huion / Gaomon", 0x5543: "UC-Logic / Ugee / Yiynova", 0x28BD: "XP-Pen / Ugee"}
#: string descriptor indices of the two protocol versions
STRING_V2, STRING_V1 = 200, 100
#: report ids of the pen after the switch
V2_PEN_ID, V1_PEN_ID = 8, 7
MM_PER_INCH = 25.4


@dataclass(frozen=True)
class UCLogicParams:
    """Pen parameters a UC-Logic tablet reports in a string descriptor.

    Attributes
    ----------
    protocol : int
        1 (string 100) or 2 (string 200).
    max_x, max_y : int
        Counts at the right and bottom edge.
    max_pressure : int
        Count of full pressure.
    resolution : int
        Counts per inch (0: the tablet does not say).
    raw : bytes
        The string descriptor as rebuilt.
    """

    protocol: int
    max_x: int
    max_y: int
    max_pressure: int
    resolution: int
    raw: bytes = b""

    @property
    def width_mm(self) -> float | None:
        """Active width in millimetres (None without a resolution)."""
        return self.max_x / self.resolution * MM_PER_INCH if self.resolution else None

    @property
    def height_mm(self) -> float | None:
        """Active height in millimetres (None without a resolution)."""
        return self.max_y / self.resolution * MM_PER_INCH if self.resolution else None

    @property
    def source(self) -> str:
        """Where the figures came from, for a take's header."""
        idx = STRING_V2 if self.protocol == 2 else STRING_V1
        return (
            f"UC-Logic protocol {self.protocol} parameters (USB string descriptor {idx}): max X {self.max_x}, max Y {self.max_y}, "
            f"max pressure {self.max_pressure}, {self.resolution} counts per inch"
        )


def _le(buf: bytes, at: int, n: int) -> int:
    return int.from_bytes(buf[at : at + n], "little")


def _check(buf: bytes, need: int, idx: int) -> bytes:
    if not isinstance(buf, (bytes, bytearray, memoryview)):
        raise ReportError(f"string descriptor {idx}: expected bytes, got {type(buf).__name__}")
    b = bytes(buf)
    if len(b) < need:
        raise ReportError(f"string descriptor {idx} is {len(b)} bytes: expected at least {need} for UC-Logic pen parameters")
    if b[1] != 3:
        raise ReportError(f"string descriptor {idx}: byte 1 is 0x{b[1]:02x}, expected 0x03 (a string descriptor)", 1)
    return b


def _params(protocol: int, b: bytes, mx: int, my: int) -> UCLogicParams:
    p = UCLogicParams(protocol, mx, my, _le(b, 8, 2), _le(b, 10, 2), b)
    if p.max_x <= 0 or p.max_y <= 0 or p.max_pressure <= 0:
        raise ReportError(f"UC-Logic protocol {protocol} parameters: max X/Y/pressure must be positive, got {p.max_x}/{p.max_y}/{p.max_pressure}")
    return p


def parse_params_v2(buf: bytes) -> UCLogicParams:
    """Parse string descriptor 200 (protocol 2).

    Parameters
    ----------
    buf : bytes
        The string descriptor, ``bLength`` and ``bDescriptorType`` first.

    Raises
    ------
    ReportError
        Shorter than 18 bytes, not a string descriptor, plain UTF-16 text
        (the model name some tablets return for every unknown index), or
        zero maxima.
    """
    b = _check(buf, 18, STRING_V2)
    n = len(b) - len(b) % 2
    if all(0x20 <= b[i] < 0x7F and b[i + 1] == 0 for i in range(2, n, 2)):
        raise ReportError(f"string descriptor 200 is plain text ({b[2:n].decode('utf-16-le', 'replace')!r}): the tablet does not speak protocol 2")
    return _params(2, b, _le(b, 2, 3), _le(b, 5, 3))


def parse_params_v1(buf: bytes) -> UCLogicParams:
    """Parse string descriptor 100 (protocol 1); see :func:`parse_params_v2`."""
    b = _check(buf, 12, STRING_V1)
    return _params(1, b, _le(b, 2, 2), _le(b, 4, 2))


def encode_params(protocol: int, max_x: int, max_y: int, max_pressure: int, resolution: int) -> bytes:
    """The string descriptor a tablet answers with (the published byte format), for simulated tablets.

    Protocol 2 gives 18 bytes (``12 03``, X and Y 24-bit, pressure,
    resolution, then ``03 06 00 00 04 00`` as a Huion H640P sends);
    protocol 1 gives 12 bytes (``0c 03``, X, Y, ``03 00``, pressure,
    resolution, as an XP-Pen G430 sends).
    """
    if protocol == 2:
        body = max_x.to_bytes(3, "little") + max_y.to_bytes(3, "little") + max_pressure.to_bytes(2, "little") + resolution.to_bytes(2, "little")
        body += bytes([0x03, 0x06, 0x00, 0x00, 0x04, 0x00])
    elif protocol == 1:
        body = max_x.to_bytes(2, "little") + max_y.to_bytes(2, "little") + b"\x03\x00" + max_pressure.to_bytes(2, "little") + resolution.to_bytes(2, "little")
    else:
        raise ReportError(f"UC-Logic protocol {protocol}: expected 1 or 2")
    return bytes([len(body) + 2, 3]) + body


def descriptor_text(desc: bytes) -> str:
    """A string descriptor as hidapi's ``get_indexed_string`` returns it (UTF-16LE code units; an odd last byte is lost)."""
    body = bytes(desc[2 : desc[0] if desc else 0])
    body = body[: len(body) - len(body) % 2]
    return body.decode("utf-16-le", "surrogatepass")


def string_descriptor_bytes(text: str) -> bytes:
    """Rebuild a string descriptor's bytes from the text hidapi returned (inverse of :func:`descriptor_text`)."""
    if not isinstance(text, str):
        raise ReportError(f"expected the string descriptor as text, got {type(text).__name__}")
    body = text.encode("utf-16-le", "surrogatepass")[:253]
    return bytes([len(body) + 2, 3]) + body


def v1_pen_layout(params: UCLogicParams) -> PenLayout:
    """The protocol 1 pen report (id 7, 8 bytes) as a :class:`PenLayout` in mm (counts without a resolution)."""
    mm = params.width_mm is not None
    sx = params.width_mm / params.max_x if mm else 1.0  # type: ignore[operator]
    sy = params.height_mm / params.max_y if mm else 1.0  # type: ignore[operator]
    return PenLayout(
        report_id=V1_PEN_ID,
        report_length=8,
        x=BitField(16, 16, False, sx, 0.0, None, 0, params.max_x),
        y=BitField(32, 16, False, sy, 0.0, None, 0, params.max_y),
        pressure=BitField(48, 16, False, 1.0 / params.max_pressure, 0.0, None, 0, params.max_pressure),
        in_range=BitField(14, 2, False, 1.0, 0.0, 2, 0, 3),
        tip=BitField(8, 1),
        barrel=BitField(9, 1),
        secondary_barrel=BitField(10, 1),
        units="mm" if mm else "counts",
        width=float(params.width_mm) if mm else float(params.max_x),  # type: ignore[arg-type]
        height=float(params.height_mm) if mm else float(params.max_y),  # type: ignore[arg-type]
        source="UC-Logic protocol 1 (string 100; report 7)",
        max_pressure_count=params.max_pressure,
        size_source=params.source if mm else "",
    )


def read_params(get_string: Callable[[int], str]) -> tuple[UCLogicParams | None, list[str]]:
    """Run the handshake: read string 200 (protocol 2), else string 100 (protocol 1).

    Reading the string is what switches the tablet; the first one that
    parses wins.

    Parameters
    ----------
    get_string : callable
        ``index -> text`` (hidapi's ``get_indexed_string``); may raise
        ``OSError``/``ValueError`` for an index the tablet refuses.

    Returns
    -------
    (UCLogicParams or None, list of str)
        The parameters (None when neither string parses) and what was
        tried, one line per string.
    """
    tried: list[str] = []
    for idx, parse in ((STRING_V2, parse_params_v2), (STRING_V1, parse_params_v1)):
        try:
            text = get_string(idx)
        except (OSError, IOError, ValueError) as exc:
            tried.append(f"string {idx}: refused ({exc})")
            continue
        if not text:
            tried.append(f"string {idx}: empty")
            continue
        try:
            p = parse(string_descriptor_bytes(text))
        except (ReportError, UnicodeError) as exc:
            tried.append(f"string {idx}: {exc}")
            continue
        tried.append(f"string {idx}: protocol {p.protocol}, max X {p.max_x}, Y {p.max_y}, pressure {p.max_pressure}, {p.resolution} per inch")
        return p, tried
    return None, tried


__all__ = [
    "UCLogicParams",
    "UCLOGIC_VENDOR_IDS",
    "parse_params_v1",
    "parse_params_v2",
    "encode_params",
    "descriptor_text",
    "string_descriptor_bytes",
    "v1_pen_layout",
    "read_params",
    "STRING_V1",
    "STRING_V2",
]

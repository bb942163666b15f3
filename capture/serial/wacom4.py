"""Wacom Protocol IV (ArtPad, ArtZ, UltraPad, PenPartner, early Graphire): the pure parser.

Wire format (facts from the notes in ``shared/protocols``; 9600 baud 8N1).
Commands are ASCII ending in ``\\r`` (the model query is ``~#`` alone);
replies are ASCII lines ``~<letter>...\\r``:

* ``~#`` model and ROM version, e.g. ``~#UD-1212-R00 V1.2-1``: letters 2-3
  are the model ("UD" Digitizer II / ArtZ, "KT" ArtPad II, "ET" Graphire,
  "CT" PenPartner, "PL"/"DT" Cintiq), the number after the last ``V`` the
  version.
* ``~C`` maximum coordinates, ``~Cx_max,y_max``.
* ``~R`` configuration, ``~R<hex>,<n>,<n>,<res_x>,<res_y>`` (lines per inch).
* ``ST`` / ``SP`` start / stop sending packets.

Packets are 7 bytes; byte 0 has bit 7 set (sync), the others bit 7 clear:

* ``b0 & 0x40`` pointing device in proximity, ``b0 & 0x20`` stylus (else cursor),
* ``x = (b0 & 3)<<14 | b1<<7 | b2``, ``y = (b3 & 3)<<14 | b4<<7 | b5``,
* buttons ``(b3 & 0x78) >> 3`` (stylus: bit 0 tip, 1 side, 2 second side or eraser),
* pressure (stylus in proximity): ``z = b6 & 0x7f``; with one extra bit
  ``z = z<<1 | (b3 & 4)>>2``; with two ``z = z<<1 | (b0 & 4)>>2``; then
  ``z ^= 0x40 << extra_z_bits``, giving 0..``2**(7+extra) - 1``.

How many extra pressure bits a tablet sends depends on its model
(:func:`model_from_reply`): one by default, none for a Digitizer II with ROM
1.0-1.2, two for Graphire and the Cintiq PL-550/710/800.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE, FLAG_VALID
from capture.serial.framing import NAN, HeaderFramedParser

PACKET_LENGTH = 7
BAUD = 9600

REQUEST_MODEL = b"~#"
REQUEST_MAX_COORDINATES = b"~C\r"
REQUEST_CONFIGURATION = b"~R\r"
COMMAND_START = b"ST\r"
COMMAND_STOP = b"SP\r"
#: set-up sent before ``ST``: multi mode, origin upper left, all macro buttons,
#: max rate, absolute mode, continuous mode, z filter (as the Linux driver does)
SETUP = b"MU1\rOC1\r~M0\r~M1\rIT0\rIN0\rSR\rZF1\r"

#: longest ASCII reply kept (longer runs of text are garbage)
MAX_REPLY = 64

MODEL_NAMES = {
    "PL": "Wacom Cintiq",
    "DT": "Wacom Cintiq II",
    "UD": "Wacom Digitizer II (ArtZ / UltraPad)",
    "KT": "Wacom ArtPad II",
    "ET": "Wacom Graphire",
    "CT": "Wacom PenPartner",
}


@dataclass(frozen=True)
class Model:
    """What the ``~#`` reply says about a Protocol IV tablet.

    Attributes
    ----------
    code : str
        Two-letter model code ("UD", "ET", ...), "" when unreadable.
    name : str
        Human-readable model name.
    version : tuple of (int, int)
        ROM version (major, minor), (0, 0) when unreadable.
    extra_z_bits : int
        Pressure bits beyond the basic 7 (0, 1 or 2).
    eraser_mask : int
        Button bit that means "eraser end".
    known : bool
        The model code is one this parser knows.
    reply : str
        The reply text.
    """

    code: str
    name: str
    version: tuple[int, int]
    extra_z_bits: int
    eraser_mask: int
    known: bool
    reply: str

    @property
    def pressure_max(self) -> int:
        """Largest pressure value in counts: ``2**(7 + extra_z_bits) - 1``."""
        return (1 << (7 + self.extra_z_bits)) - 1


DEFAULT_MODEL = Model("", "Wacom Protocol IV tablet", (0, 0), 1, 0x04, False, "")


def model_from_reply(text: str) -> Model:
    """Decode a model reply such as ``"~#UD-1212-R00 V1.2-1"`` (leading ``~#`` optional).

    Never raises: text it cannot read gives the default model (one extra
    pressure bit, as the Linux driver assumes) with ``known=False``.
    """
    body = text if text.startswith("~#") else "~#" + text
    code = body[2:4] if len(body) >= 4 and body[2:4].isalpha() else ""
    version = (0, 0)
    k = body.rfind("V")
    if k >= 0:
        m = re.match(r"(\d+)\.(\d+)", body[k + 1 :])
        if m:
            version = (int(m.group(1)), int(m.group(2)))
    extra, eraser = 1, 0x04
    if code in ("PL", "DT"):
        if body[5:7] in ("55", "71", "80"):
            extra = 2
    elif code == "ET":
        extra, eraser = 2, 0x08
    elif code == "UD":
        if version[0] == 1 and version[1] <= 2:
            extra = 0
    known = code in MODEL_NAMES
    name = MODEL_NAMES.get(code, f"Wacom Protocol IV tablet ({code or 'unknown model'})")
    return Model(code, name, version, extra, eraser, known, body)


def parse_coordinates_reply(text: str) -> tuple[int, int] | None:
    """``"~C20320,16240"`` -> ``(20320, 16240)``; None when it does not read so."""
    m = re.match(r"~C\s*(\d+)\s*,\s*(\d+)", text)
    return (int(m.group(1)), int(m.group(2))) if m else None


def parse_configuration_reply(text: str) -> tuple[int, int] | None:
    """The resolution (lines per inch, x and y) from a ``~R`` reply; None when unreadable."""
    m = re.match(r"~R\s*[0-9A-Fa-f]+\s*,\s*\d+\s*,\s*\d+\s*,\s*(\d+)\s*,\s*(\d+)", text)
    return (int(m.group(1)), int(m.group(2))) if m else None


def encode_packet(
    x: int,
    y: int,
    pressure: int = 0,
    *,
    proximity: bool = True,
    stylus: bool = True,
    buttons: int = 0,
    extra_z_bits: int = 1,
) -> bytes:
    """The 7 bytes of a Protocol IV packet (inverse of the parser's decode).

    Parameters
    ----------
    x, y : int
        Coordinates, counts, 0..65535.
    pressure : int
        0..``2**(7+extra_z_bits) - 1`` counts (stylus in proximity).
    proximity, stylus : bool
        Status bits (stylus False = cursor / puck).
    buttons : int
        0..15: bit 0 tip, 1 side switch, 2 second switch / eraser.
    extra_z_bits : int
        0, 1 or 2.
    """
    for name, v, hi in (("x", x, 0xFFFF), ("y", y, 0xFFFF), ("buttons", buttons, 15), ("extra_z_bits", extra_z_bits, 2)):
        if not 0 <= int(v) <= hi:
            raise ValueError(f"Protocol IV: {name}={v} outside 0..{hi}")
    zmax = (1 << (7 + extra_z_bits)) - 1
    if not 0 <= pressure <= zmax:
        raise ValueError(f"Protocol IV: pressure={pressure} outside 0..{zmax}")
    z = pressure ^ (0x40 << extra_z_bits)
    p0 = p1 = 0
    if extra_z_bits == 2:
        p0 = z & 1
        z >>= 1
    if extra_z_bits >= 1:
        p1 = z & 1
        z >>= 1
    b0 = 0x80 | (0x40 if proximity else 0) | (0x20 if stylus else 0) | (0x08 if buttons else 0) | p0 << 2 | (x >> 14) & 3
    b3 = (buttons & 15) << 3 | p1 << 2 | (y >> 14) & 3
    return bytes([b0, (x >> 7) & 0x7F, x & 0x7F, b3, (y >> 7) & 0x7F, y & 0x7F, z & 0x7F])


class Wacom4Parser(HeaderFramedParser):
    """Incremental Protocol IV stream parser.

    Parameters
    ----------
    model : Model, optional
        Sets the pressure bits and the eraser button; a ``~#`` reply in the
        stream replaces it.  Default: one extra pressure bit.
    max_xy : (int, int), optional
        Coordinate maxima (a ``~C`` reply in the stream sets them); packets
        beyond them are rejected as bad.

    Notes
    -----
    Samples: ``x``, ``y`` counts; ``pressure`` 0..1 for the stylus, NaN for
    the cursor; buttons as sent (bit 0 tip / left); ``FLAG_IN_RANGE |
    FLAG_VALID`` in proximity, ``FLAG_CONTACT`` when the stylus tip (bit 0)
    is down, ``FLAG_ERASER`` when the eraser button bit is set.  Replies are
    the ASCII text (``str``, without the ``\\r``).
    """

    protocol = "wacom4"

    def __init__(self, *, model: Model | None = None, max_xy: tuple[int, int] | None = None) -> None:
        super().__init__()
        self.model = model if model is not None else DEFAULT_MODEL
        self.max_xy = max_xy
        self._text = bytearray()
        self._text_start = 0
        self.resolution: tuple[int, int] | None = None

    @property
    def pending(self) -> int:
        return super().pending + len(self._text)

    def _length(self, first: int) -> int:
        return PACKET_LENGTH

    def _on_header(self) -> None:
        if self._text:  # text cut off by a packet: not a reply
            self.counts.garbage_bytes += len(self._text)
            self._text.clear()

    def _outside(self, data: bytes, start: int, end: int, replies: list) -> None:
        base = self.position - len(data)
        i = start
        text = self._text
        while i < end:
            if not text:
                k = data.find(b"~", i, end)
                if k < 0:
                    self.counts.garbage_bytes += end - i
                    return
                self.counts.garbage_bytes += k - i
                self._text_start = base + k
                i = k
            cr = data.find(b"\r", i, end)
            stop = end if cr < 0 else cr
            text += data[i:stop]
            if len(text) > MAX_REPLY:
                self.counts.garbage_bytes += len(text)
                text.clear()
                i = stop
                continue
            if cr < 0:
                return
            i = cr + 1
            self._reply(text.decode("ascii", "replace"), self._text_start, replies)
            text.clear()

    def _reply(self, s: str, offset: int, replies: list) -> None:
        if s.startswith("~#"):
            self.model = model_from_reply(s)
        elif s.startswith("~C"):
            xy = parse_coordinates_reply(s)
            if xy is not None:
                self.max_xy = xy
        elif s.startswith("~R"):
            res = parse_configuration_reply(s)
            if res is not None:
                self.resolution = res
        self.counts.replies += 1
        replies.append((offset, s))

    def _decode(self, packet: bytes, offset: int, rows: list, offsets: list, replies: list) -> None:
        b = packet
        prox = b[0] & 0x40
        stylus = b[0] & 0x20
        buttons = (b[3] & 0x78) >> 3
        x = (b[0] & 3) << 14 | b[1] << 7 | b[2]
        y = (b[3] & 3) << 14 | b[4] << 7 | b[5]
        if self.max_xy is not None and (x > self.max_xy[0] or y > self.max_xy[1]):
            self.counts.bad_packets += 1
            return
        pressure = NAN
        flags = (FLAG_IN_RANGE | FLAG_VALID) if prox else 0
        m = self.model
        if stylus:
            if prox:
                z = b[6] & 0x7F
                if m.extra_z_bits >= 1:
                    z = z << 1 | (b[3] & 4) >> 2
                if m.extra_z_bits > 1:
                    z = z << 1 | (b[0] & 4) >> 2
                z ^= 0x40 << m.extra_z_bits
                pressure = z / m.pressure_max
            if buttons & 1:
                flags |= FLAG_CONTACT
            if buttons & m.eraser_mask:
                flags |= FLAG_ERASER
        rows.append((NAN, NAN, float(x), float(y), NAN, pressure, NAN, NAN, buttons, flags))
        offsets.append(offset)
        self.counts.packets += 1

    def flush(self):  # type: ignore[override]
        if self._text:
            self.counts.garbage_bytes += len(self._text)
            self._text.clear()
        return super().flush()

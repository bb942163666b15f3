"""Wacom ISDV4 (TabletPC serial digitiser, "W8001"): the pure parser.

Wire format (facts from the notes in ``shared/protocols``; 8N1 at 19200 or
38400 baud).  Commands are single ASCII bytes: ``'0'`` stop, ``'1'`` start
sampling, ``'*'`` pen query, ``'%'`` touch query, ``'&'`` touch reset.
Every packet starts with a byte with bit 7 set; the other bytes carry 7 bits.

========================  ======  =============================================
packet                    bytes   first byte
========================  ======  =============================================
query reply (pen/touch)   11      ``0x80 | 0x40 | data_id`` (0 pen, 1 touch)
pen coordinates           9       ``0x80``, bit 4 clear; bit 5 proximity,
                                  bit 0 tip, bit 1 side switch, bit 2 eraser
touch                     5/7/13  ``0x80 | 0x10``; bit 0 finger 1 down,
                                  bit 1 finger 2 down (13-byte packets)
========================  ======  =============================================

Pen packet: ``x = b1<<9 | b2<<2 | (b6>>5 & 3)``, ``y = b3<<9 | b4<<2 |
(b6>>3 & 3)``, ``pressure = (b6 & 7)<<7 | b5``, ``tilt_x = b7``,
``tilt_y = b8``.  The pen query reply carries the maxima in the same
layout (``tilt_y_max = b7``, ``tilt_x_max = b8``) and ``version = b9<<7 |
b10``.  The touch query reply gives the sensor id whose packet length is
5, 7, 5, 7, 7, 13 bytes for ids 0..5.

A query read at the wrong baud rate still "parses", into nonsense (e.g.
x max 512, y max 61440, pressure max 0; libwacom issue 318), so
:meth:`QueryReply.problems` checks a reply is a plausible digitiser.

Tilt: the query's tilt maxima are raw counts; a sample's tilt in degrees
is taken as ``raw - (max + 1) // 2`` (one count per degree, centred), an
assumption, since the notes do not give the tilt scale.  Most ISDV4
TabletPCs report a tilt maximum of 0 (no tilt): tilt is then NaN.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from capture.samples import FLAG_CONTACT, FLAG_ERASER, FLAG_IN_RANGE, FLAG_VALID
from capture.serial.framing import NAN, HeaderFramedParser

CMD_STOP = b"0"
CMD_START = b"1"
CMD_QUERY = b"*"
CMD_TOUCH_QUERY = b"%"
CMD_TOUCH_RESET = b"&"

HEADER_BIT = 0x80
CONTROL_BIT = 0x40
TOUCH_BIT = 0x10
PROXIMITY_BIT = 0x20

PEN_LENGTH = 9
QUERY_LENGTH = 11
#: touch packet length by touch sensor id
TOUCH_LENGTHS = (5, 7, 5, 7, 7, 13)

#: buttons bit marking a sample that came from a touch (finger) packet
TOUCH_SAMPLE_BUTTON = 1 << 8

BAUD_RATES = (19200, 38400)


@dataclass(frozen=True)
class QueryReply:
    """The pen query reply: the digitiser's ranges and firmware version.

    Attributes
    ----------
    data_id : int
        Reply id (0 for the pen query).
    x_max, y_max : int
        Largest coordinates, counts.
    pressure_max : int
        Largest pressure, counts.
    tilt_x_max, tilt_y_max : int
        Largest raw tilt values (0: no tilt sensor).
    version : int
        Firmware version.
    """

    data_id: int
    x_max: int
    y_max: int
    pressure_max: int
    tilt_x_max: int
    tilt_y_max: int
    version: int

    def problems(self) -> list[str]:
        """Why this reply cannot come from a real digitiser (empty when plausible).

        A reply read at the wrong baud rate decodes into values like these;
        the checks are: pen reply id 0, pressure maximum 63..2047, both
        coordinate maxima at least 1000 and an aspect ratio within 1:4.
        """
        out = []
        if self.data_id != 0:
            out.append(f"reply id {self.data_id} (expected 0 for the pen query)")
        if not 63 <= self.pressure_max <= 2047:
            out.append(f"pressure max {self.pressure_max} (expected 63..2047)")
        if self.x_max < 1000 or self.y_max < 1000:
            out.append(f"coordinate max {self.x_max} x {self.y_max} (expected at least 1000 each)")
        elif max(self.x_max, self.y_max) > 4 * min(self.x_max, self.y_max):
            out.append(f"aspect ratio of {self.x_max} x {self.y_max} beyond 1:4")
        return out

    @property
    def plausible(self) -> bool:
        """True when :meth:`problems` finds nothing."""
        return not self.problems()


@dataclass(frozen=True)
class TouchQueryReply:
    """The touch query reply.

    Attributes
    ----------
    data_id : int
        Reply id (1 for the touch query).
    panel_resolution : int
        Panel resolution as reported.
    sensor_id : int
        Touch sensor type; selects the touch packet length.
    x_max, y_max : int
        Largest touch coordinates, counts.
    capacity_resolution : int
        Capacity resolution as reported.
    version : int
        Firmware version.
    """

    data_id: int
    panel_resolution: int
    sensor_id: int
    x_max: int
    y_max: int
    capacity_resolution: int
    version: int

    @property
    def packet_length(self) -> int:
        """Touch packet length in bytes for this sensor (5 when the id is unknown)."""
        return TOUCH_LENGTHS[self.sensor_id] if self.sensor_id < len(TOUCH_LENGTHS) else 5


def _hi_lo(b_hi: int, b_mid: int, low2: int) -> int:
    return b_hi << 9 | b_mid << 2 | low2


def parse_query_reply(packet: bytes) -> QueryReply | TouchQueryReply:
    """Decode an 11-byte query reply (pen reply for id 0, touch reply for id 1).

    Parameters
    ----------
    packet : bytes
        Exactly 11 bytes, the first with the header and control bits.

    Returns
    -------
    QueryReply or TouchQueryReply

    Raises
    ------
    ValueError
        Wrong length or framing (a :class:`ValueError`, never anything else).
    """
    if len(packet) != QUERY_LENGTH or (packet[0] & 0xC0) != 0xC0 or any(b & 0x80 for b in packet[1:]):
        raise ValueError(f"ISDV4 query reply: expected 11 bytes, first with bits 7 and 6 set, got {bytes(packet).hex()}")
    b = packet
    data_id = b[0] & 0x3F
    if data_id == 1:
        return TouchQueryReply(
            data_id=1,
            panel_resolution=b[1],
            sensor_id=b[2] & 7,
            x_max=_hi_lo(b[3], b[4], (b[2] >> 5) & 3),
            y_max=_hi_lo(b[5], b[6], (b[2] >> 3) & 3),
            capacity_resolution=b[7],
            version=b[9] << 7 | b[10],
        )
    return QueryReply(
        data_id=data_id,
        x_max=_hi_lo(b[1], b[2], (b[6] >> 5) & 3),
        y_max=_hi_lo(b[3], b[4], (b[6] >> 3) & 3),
        pressure_max=(b[6] & 7) << 7 | b[5],
        tilt_x_max=b[8],
        tilt_y_max=b[7],
        version=b[9] << 7 | b[10],
    )


def _check(name: str, v: int, hi: int) -> int:
    v = int(v)
    if not 0 <= v <= hi:
        raise ValueError(f"ISDV4: {name}={v} outside 0..{hi}")
    return v


def encode_query_reply(q: QueryReply) -> bytes:
    """The 11 bytes a digitiser sends for a pen query reply (the inverse of :func:`parse_query_reply`)."""
    x, y = _check("x_max", q.x_max, 0xFFFF), _check("y_max", q.y_max, 0xFFFF)
    p = _check("pressure_max", q.pressure_max, 0x3FF)
    ver = _check("version", q.version, 0x3FFF)
    b6 = (x & 3) << 5 | (y & 3) << 3 | (p >> 7) & 7
    return bytes(
        [
            0xC0 | (q.data_id & 0x3F),
            x >> 9,
            (x >> 2) & 0x7F,
            y >> 9,
            (y >> 2) & 0x7F,
            p & 0x7F,
            b6,
            _check("tilt_y_max", q.tilt_y_max, 0x7F),
            _check("tilt_x_max", q.tilt_x_max, 0x7F),
            ver >> 7,
            ver & 0x7F,
        ]
    )


def encode_touch_query_reply(q: TouchQueryReply) -> bytes:
    """The 11 bytes of a touch query reply (inverse of :func:`parse_query_reply` for id 1)."""
    x, y = _check("x_max", q.x_max, 0xFFFF), _check("y_max", q.y_max, 0xFFFF)
    ver = _check("version", q.version, 0x3FFF)
    b2 = (x & 3) << 5 | (y & 3) << 3 | _check("sensor_id", q.sensor_id, 7)
    return bytes(
        [
            0xC1,
            _check("panel_resolution", q.panel_resolution, 0x7F),
            b2,
            x >> 9,
            (x >> 2) & 0x7F,
            y >> 9,
            (y >> 2) & 0x7F,
            _check("capacity_resolution", q.capacity_resolution, 0x7F),
            0,
            ver >> 7,
            ver & 0x7F,
        ]
    )


def encode_pen(
    x: int,
    y: int,
    pressure: int = 0,
    *,
    proximity: bool = True,
    tip: bool = False,
    side: bool = False,
    eraser: bool = False,
    tilt_x: int = 0,
    tilt_y: int = 0,
) -> bytes:
    """The 9 bytes of a pen coordinate packet.

    Parameters
    ----------
    x, y : int
        Coordinates, counts, 0..65535.
    pressure : int
        0..1023 counts.
    proximity, tip, side, eraser : bool
        Status bits.
    tilt_x, tilt_y : int
        Raw tilt, 0..127.
    """
    x, y = _check("x", x, 0xFFFF), _check("y", y, 0xFFFF)
    p = _check("pressure", pressure, 0x3FF)
    b0 = HEADER_BIT | (PROXIMITY_BIT if proximity else 0) | (4 if eraser else 0) | (2 if side else 0) | (1 if tip else 0)
    b6 = (x & 3) << 5 | (y & 3) << 3 | (p >> 7) & 7
    return bytes(
        [b0, x >> 9, (x >> 2) & 0x7F, y >> 9, (y >> 2) & 0x7F, p & 0x7F, b6, _check("tilt_x", tilt_x, 0x7F), _check("tilt_y", tilt_y, 0x7F)]
    )


def encode_touch(x: int, y: int, down: bool = True, *, length: int = 5, capacity: int = 0, x2: int = 0, y2: int = 0, down2: bool = False) -> bytes:
    """A touch packet of ``length`` (5, 7 or 13) bytes; coordinates 0..16383 counts."""
    if length not in (5, 7, 13):
        raise ValueError(f"ISDV4 touch packet length {length}: expected 5, 7 or 13")
    x, y = _check("x", x, 0x3FFF), _check("y", y, 0x3FFF)
    b0 = HEADER_BIT | TOUCH_BIT | (1 if down else 0) | (2 if down2 and length == 13 else 0)
    out = [b0, x >> 7, x & 0x7F, y >> 7, y & 0x7F]
    if length == 7:
        c = _check("capacity", capacity, 0x3FFF)
        out += [c >> 7, c & 0x7F]
    elif length == 13:
        x2, y2 = _check("x2", x2, 0x3FFF), _check("y2", y2, 0x3FFF)
        out += [0, 0, x2 >> 7, x2 & 0x7F, y2 >> 7, y2 & 0x7F, 0, 0]
    return bytes(out)


class ISDV4Parser(HeaderFramedParser):
    """Incremental ISDV4 stream parser.

    Parameters
    ----------
    touch : bool
        Turn touch packets into samples (finger 1 only, scaled to the pen's
        coordinate range when both query replies are known, buttons bit 8
        set); False counts them as ``ignored``.
    query : QueryReply, optional
        The pen query reply, if already known; a reply seen in the stream
        replaces it.  With it, pen packets beyond its maxima are rejected
        (``bad_packets``) and pressure is normalised to 0..1.
    touch_query : TouchQueryReply, optional
        The touch query reply (sets the touch packet length).

    Notes
    -----
    Samples: ``x``, ``y`` in counts; ``pressure`` 0..1 (NaN before a query
    reply); buttons bit 0 tip, bit 1 side switch; ``FLAG_IN_RANGE |
    FLAG_VALID`` in proximity, ``FLAG_CONTACT`` on tip, ``FLAG_ERASER`` for
    the eraser end.  Query replies appear in :attr:`Parsed.replies`.
    """

    protocol = "isdv4"

    def __init__(self, *, touch: bool = False, query: QueryReply | None = None, touch_query: TouchQueryReply | None = None) -> None:
        super().__init__()
        self.touch = bool(touch)
        self.query = query
        self.touch_query = touch_query

    def _length(self, first: int) -> int:
        if first & CONTROL_BIT:
            return QUERY_LENGTH
        if first & TOUCH_BIT:
            return self.touch_query.packet_length if self.touch_query is not None else TOUCH_LENGTHS[0]
        return PEN_LENGTH

    def _decode(self, packet: bytes, offset: int, rows: list, offsets: list, replies: list) -> None:
        b0 = packet[0]
        if b0 & CONTROL_BIT:
            reply = parse_query_reply(packet)
            if isinstance(reply, TouchQueryReply):
                self.touch_query = reply
            elif reply.plausible:
                self.query = reply
            self.counts.replies += 1
            replies.append((offset, reply))
            return
        if b0 & TOUCH_BIT:
            self._touch(packet, offset, rows, offsets)
            return
        b = packet
        x = b[1] << 9 | b[2] << 2 | (b[6] >> 5) & 3
        y = b[3] << 9 | b[4] << 2 | (b[6] >> 3) & 3
        p = (b[6] & 7) << 7 | b[5]
        q = self.query
        pressure = NAN
        tx = ty = NAN
        if q is not None:
            if x > q.x_max or y > q.y_max or p > q.pressure_max or (q.tilt_x_max and b[7] > q.tilt_x_max) or (q.tilt_y_max and b[8] > q.tilt_y_max):
                self.counts.bad_packets += 1
                return
            pressure = p / q.pressure_max if q.pressure_max else NAN
            if q.tilt_x_max:
                tx = float(b[7] - (q.tilt_x_max + 1) // 2)
            if q.tilt_y_max:
                ty = float(b[8] - (q.tilt_y_max + 1) // 2)
        prox = b0 & PROXIMITY_BIT
        tip = b0 & 1
        flags = (FLAG_IN_RANGE | FLAG_VALID) if prox else 0
        if tip:
            flags |= FLAG_CONTACT
        if b0 & 4:
            flags |= FLAG_ERASER
        buttons = (1 if tip else 0) | (2 if b0 & 2 else 0)
        rows.append((NAN, NAN, float(x), float(y), NAN, pressure, tx, ty, buttons, flags))
        offsets.append(offset)
        self.counts.packets += 1

    def _touch(self, packet: bytes, offset: int, rows: list, offsets: list) -> None:
        if not self.touch:
            self.counts.ignored += 1
            return
        b = packet
        down = b[0] & 1
        x = b[1] << 7 | b[2]
        y = b[3] << 7 | b[4]
        tq, q = self.touch_query, self.query
        if tq is not None and (x > tq.x_max or y > tq.y_max):
            self.counts.bad_packets += 1
            return
        fx, fy = float(x), float(y)
        if tq is not None and q is not None and tq.x_max and tq.y_max:
            fx = x * q.x_max / tq.x_max
            fy = y * q.y_max / tq.y_max
        if len(packet) == 13 and b[0] & 2:
            self.counts.bump("second_finger_ignored")
        flags = (FLAG_IN_RANGE | FLAG_VALID | FLAG_CONTACT) if down else 0
        buttons = TOUCH_SAMPLE_BUTTON | (1 if down else 0)
        rows.append((NAN, NAN, fx, fy, NAN, NAN, NAN, NAN, buttons, flags))
        offsets.append(offset)
        self.counts.packets += 1


def describe_query(q: QueryReply) -> dict[str, Any]:
    """The query reply as a JSON-serialisable dict (for ``DeviceInfo.extra``)."""
    return {
        "x_max": q.x_max,
        "y_max": q.y_max,
        "pressure_max": q.pressure_max,
        "tilt_x_max": q.tilt_x_max,
        "tilt_y_max": q.tilt_y_max,
        "version": q.version,
    }

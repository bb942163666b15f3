"""What the serial packet parsers share: counts, results and header-bit framing.

A parser is fed the bytes of a serial stream in whatever pieces the port
hands out and returns what those bytes completed.  It never reads a clock:
each sample comes with the stream offset of its packet's first byte, and
the transport (which stamped the bytes as they arrived) turns offsets into
host times.

Both Wacom protocols frame packets the same way: the first byte of a packet
has bit 7 set (the *header* bit) and every other byte has it clear.  So
:class:`HeaderFramedParser` resynchronises by discarding bytes up to the
next header, and a header arriving before a packet is complete cuts that
packet off (it is counted as truncated; the new header starts the next
packet).  Subclasses say how long a packet is, given its first byte, and
decode complete packets.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from capture.samples import SAMPLE_DTYPE

#: any byte with the header bit (bit 7) set
HEADER_RE = re.compile(rb"[\x80-\xff]")


@dataclass
class ParseCounts:
    """What a parser has seen, for the report at the end of a take.

    Attributes
    ----------
    bytes : int
        Bytes fed.
    packets : int
        Packets decoded into samples.
    replies : int
        Command replies decoded (query replies, ASCII responses, header lines).
    ignored : int
        Valid packets deliberately not turned into samples (e.g. touch
        packets when touch is off, a second finger).
    garbage_bytes : int
        Bytes outside any packet, discarded while resynchronising.
    truncated : int
        Packets cut short (a new header arrived first, or the stream ended).
    truncated_bytes : int
        Bytes of those truncated packets.
    bad_packets : int
        Complete packets (or lines) rejected: impossible values, failed
        checksum, text that does not parse.
    """

    bytes: int = 0
    packets: int = 0
    replies: int = 0
    ignored: int = 0
    garbage_bytes: int = 0
    truncated: int = 0
    truncated_bytes: int = 0
    bad_packets: int = 0
    extra: dict[str, int] = field(default_factory=dict)

    def bump(self, name: str, n: int = 1) -> None:
        """Add ``n`` to a protocol-specific counter in :attr:`extra`."""
        self.extra[name] = self.extra.get(name, 0) + n

    def as_dict(self) -> dict[str, int]:
        """Every count as a flat dict (``extra`` merged in)."""
        d = asdict(self)
        extra = d.pop("extra")
        d.update(extra)
        return d

    @property
    def trouble(self) -> int:
        """Garbage bytes + truncated + bad packets: zero on a clean line."""
        return self.garbage_bytes + self.truncated + self.bad_packets


@dataclass
class Parsed:
    """What one :meth:`PacketParser.feed` call completed.

    Attributes
    ----------
    samples : numpy.ndarray
        Shape ``(n,)``, dtype :data:`~capture.samples.SAMPLE_DTYPE`; ``t`` is
        NaN (the transport fills it), ``device_t`` NaN unless the protocol
        carries a device clock.
    offsets : numpy.ndarray
        Shape ``(n,)``, int64: stream offset (bytes since the parser was
        made) of the first byte of each sample's packet.
    replies : list of (int, object)
        Command replies (protocol-specific objects) with their offsets.
    """

    samples: np.ndarray
    offsets: np.ndarray
    replies: list[tuple[int, Any]]

    @classmethod
    def build(cls, rows: list[tuple[Any, ...]], offsets: list[int], replies: list[tuple[int, Any]]) -> "Parsed":
        """From rows of SAMPLE_DTYPE field values, in field order."""
        samples = np.array(rows, dtype=SAMPLE_DTYPE) if rows else np.empty(0, dtype=SAMPLE_DTYPE)
        return cls(samples, np.asarray(offsets, dtype=np.int64), replies)

    @classmethod
    def empty(cls) -> "Parsed":
        """Nothing completed."""
        return cls(np.empty(0, dtype=SAMPLE_DTYPE), np.empty(0, dtype=np.int64), [])


NAN = float("nan")


class PacketParser:
    """Base of the pure stream parsers.

    Attributes
    ----------
    counts : ParseCounts
        Running counts.
    position : int
        Stream offset of the next byte to be fed.
    """

    #: protocol name as in the URL's ``protocol=`` option
    protocol: str = ""

    def __init__(self) -> None:
        self.counts = ParseCounts()
        self.position = 0

    def feed(self, data: bytes) -> Parsed:
        """Parse the next bytes of the stream.

        Parameters
        ----------
        data : bytes
            Any number of bytes (the pieces may split packets anywhere).

        Returns
        -------
        Parsed
            Samples and replies completed by these bytes.
        """
        raise NotImplementedError

    def flush(self) -> Parsed:
        """End of stream: count a pending partial packet as truncated and forget it."""
        return Parsed.empty()

    @property
    def pending(self) -> int:
        """Bytes held in a partial packet or line."""
        return 0


class HeaderFramedParser(PacketParser):
    """Framing by the header bit; subclasses implement :meth:`_length` and :meth:`_decode`.

    ``_decode(packet, offset, rows, offsets, replies)`` appends what a
    complete packet holds (or bumps a count) and returns nothing.
    Bytes with bit 7 clear outside a packet go to :meth:`_outside`, which by
    default counts them as garbage.
    """

    def __init__(self) -> None:
        super().__init__()
        self._buf = bytearray()
        self._need = 0
        self._buf_start = 0

    @property
    def pending(self) -> int:
        return len(self._buf)

    def _length(self, first: int) -> int:
        """Packet length in bytes for a packet whose first byte is ``first``."""
        raise NotImplementedError

    def _decode(self, packet: bytes, offset: int, rows: list, offsets: list, replies: list) -> None:
        raise NotImplementedError

    def _outside(self, data: bytes, start: int, end: int, replies: list) -> None:
        """Bytes ``data[start:end]`` (bit 7 clear) between packets; default: garbage."""
        self.counts.garbage_bytes += end - start

    def _on_header(self) -> None:
        """Called when a header byte starts a packet outside any packet (hook; default nothing)."""

    def _truncate(self) -> None:
        self.counts.truncated += 1
        self.counts.truncated_bytes += len(self._buf)
        self._buf.clear()

    def feed(self, data: bytes) -> Parsed:
        data = bytes(data)
        n = len(data)
        base = self.position
        self.position += n
        self.counts.bytes += n
        rows: list[tuple[Any, ...]] = []
        offsets: list[int] = []
        replies: list[tuple[int, Any]] = []
        buf = self._buf
        i = 0
        search = HEADER_RE.search
        while i < n:
            if buf:
                missing = self._need - len(buf)
                m = search(data, i, i + missing)
                if m is not None:  # a header before the packet was complete
                    buf += data[i : m.start()]
                    self._truncate()
                    i = m.start()
                    continue
                take = min(missing, n - i)
                buf += data[i : i + take]
                i += take
                if len(buf) == self._need:
                    packet = bytes(buf)
                    buf.clear()
                    self._decode(packet, self._buf_start, rows, offsets, replies)
                continue
            m = search(data, i)
            if m is None:
                self._outside(data, i, n, replies)
                break
            j = m.start()
            if j > i:
                self._outside(data, i, j, replies)
            self._on_header()
            need = self._length(data[j])
            end = j + need
            m2 = search(data, j + 1, min(end, n))
            if m2 is not None:  # cut off by the next header inside this piece
                self.counts.truncated += 1
                self.counts.truncated_bytes += m2.start() - j
                i = m2.start()
                continue
            if end <= n:
                self._decode(data[j:end], base + j, rows, offsets, replies)
                i = end
                continue
            buf += data[j:]
            self._need = need
            self._buf_start = base + j
            i = n
        return Parsed.build(rows, offsets, replies)

    def flush(self) -> Parsed:
        if self._buf:
            self._truncate()
        return Parsed.empty()

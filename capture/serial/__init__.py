"""``serial:`` — serial-line input devices: the transport, pure wire-format parsers and pty emulators.

Modules
-------
device
    The ``serial:`` device: pyserial transport, host-clock stamping, reconnects.
framing
    What every parser shares: :class:`~capture.serial.framing.ParseCounts`
    (garbage, truncated and bad packets) and the
    :class:`~capture.serial.framing.Parsed` result of one ``feed``.
isdv4
    Wacom ISDV4 (TabletPC, W8001): query reply, pen and touch packets.
wacom4
    Wacom Protocol IV (ArtPad, ArtZ, UltraPad...): 7-byte packets, ASCII replies.
lines
    The perftime line protocol for home-made devices (``docs/line-protocol.md``).
sim
    The simulator: devices simulated at the wire: they write real protocol bytes into a
    pseudo-terminal that the driver opens through pyserial.

The parsers are pure (``bytes -> samples``, no I/O, no clock): the transport
in :mod:`capture.serial.device` reads the port, stamps the bytes with the
host clock and turns packet offsets into times.
"""

from capture.serial.framing import Parsed, ParseCounts, PacketParser

__all__ = ["Parsed", "ParseCounts", "PacketParser"]

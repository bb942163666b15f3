"""Serial devices simulated at the wire: real protocol bytes into a pseudo-terminal.

An emulator opens a pseudo-terminal (:func:`os.openpty`), answers the
driver's commands and writes real packets into it from a thread, so the
driver opens a real ``/dev/pts/N`` through pyserial and runs the same
framing, parsing and timing code a user's hardware runs.

Faults, all seeded and recorded:

``garbage``
    Probability, per packet, of a burst of random bytes before it.  Bursts
    are shorter than a packet (ISDV4, Protocol IV) or end in a newline
    (line protocol), so they never join into a packet that passes framing:
    undetectable corruption is a property of a protocol, not of the test.
``drop``
    Probability, per packet, that one of its bytes is lost on the wire.
    Faults never hit two packets in a row (a short packet followed by a
    short one or by garbage could add up to a well-framed false packet, for
    the same reason).  A packet is recorded as not intact when a fault hit
    it, or when the line terminator before it was lost.
``baud``
    The device's own bit rate.  When the port is set to another rate, bytes
    in both directions are re-sampled as a UART would sample them
    (:func:`uart_resample`): commands arrive mangled and replies read as
    nonsense.  ``hears_any_baud=True`` makes the device understand commands
    anyway (as an auto-bauding device), so its replies reach the driver
    garbled.
``hangup_after``
    After this many packets (and once the driver has read them) the
    emulator closes the pty; the driver sees "device reports readiness to
    read but returned no data".
``replug_after``
    Seconds after a hang-up to come back on a new pty; the stable path is
    the symlink :attr:`PtyEmulator.port` (like ``/dev/serial/by-id/...``).

Every packet sent is recorded in :attr:`PtyEmulator.sent` (values, whether
it left intact, the host time it was written), which is what the tests
compare the driver's samples with.

Run ``python -m capture.serial.sim isdv4`` (or ``wacom4``,
``lines``) to get a simulated tablet to record from.
"""

from __future__ import annotations

import argparse
import errno
import fcntl
import os
import select
import struct
import tempfile
import termios
import threading
import time
import tty
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from capture.clock import HostClock
from capture.serial import isdv4, lines, wacom4

_SPEEDS = {getattr(termios, f"B{b}"): b for b in (1200, 2400, 4800, 9600, 19200, 38400, 57600, 115200, 230400) if hasattr(termios, f"B{b}")}


def uart_resample(data: bytes, tx_baud: float, rx_baud: float) -> bytes:
    """What a UART at ``rx_baud`` reads when bytes are sent back to back at ``tx_baud``.

    Parameters
    ----------
    data : bytes
        Bytes sent, 8N1 (start bit 0, 8 data bits LSB first, stop bit 1).
    tx_baud, rx_baud : float
        Bit rates of sender and receiver, bits per second.

    Returns
    -------
    bytes
        The bytes the receiver assembles: it waits for a falling edge,
        samples each bit in the middle of its own bit time and delivers
        the byte even on a framing error (as a raw port does).  Equal rates
        return ``data`` unchanged.
    """
    if tx_baud == rx_baud or not data:
        return bytes(data)
    bits: list[int] = [1, 1]
    for b in data:
        bits.append(0)
        bits.extend((b >> k) & 1 for k in range(8))
        bits.append(1)
    bits.extend([1] * 12)
    line = np.asarray(bits, dtype=np.uint8)
    tx_bit, rx_bit = 1.0 / tx_baud, 1.0 / rx_baud
    n = line.shape[0]
    t_end = n * tx_bit

    def level(t: float) -> int:
        k = int(t / tx_bit)
        return int(line[k]) if k < n else 1

    out = bytearray()
    # falling edges happen only at tx bit boundaries
    edges = np.flatnonzero((line[1:] == 0) & (line[:-1] == 1)) + 1
    t_free = 0.0
    for e in edges:
        t0 = e * tx_bit
        if t0 < t_free:
            continue
        if t0 + 9.5 * rx_bit > t_end:
            break
        if level(t0 + 0.5 * rx_bit) != 0:  # a glitch, not a start bit
            continue
        v = 0
        for k in range(8):
            v |= level(t0 + (1.5 + k) * rx_bit) << k
        out.append(v)
        t_free = t0 + 9.5 * rx_bit
    return bytes(out)


@dataclass
class SentPacket:
    """One packet an emulator wrote.

    Attributes
    ----------
    index : int
        Position in the trajectory.
    kind : str
        ``"pen"``, ``"touch"`` or ``"line"``.
    values : dict
        What the packet encodes (protocol counts / raw line values).
    wire : bytes
        The bytes as written (after faults).
    intact : bool
        No byte of it was dropped or garbled and no garbage joined it.
    t_write : float
        Host clock (the emulator's :class:`HostClock`) just before the write, s.
    """

    index: int
    kind: str
    values: dict[str, Any]
    wire: bytes
    intact: bool
    t_write: float


@dataclass
class FaultLog:
    """Counts of the faults an emulator injected."""

    garbage_bursts: int = 0
    garbage_bytes: int = 0
    dropped_bytes: int = 0
    hangups: int = 0
    replugs: int = 0
    garbled_writes: int = 0
    commands: list[bytes] = field(default_factory=list)


class PtyEmulator:
    """Base of the pty emulators: pty, thread, pacing, faults and the record of what was sent.

    Parameters
    ----------
    rate : float
        Packets per second while streaming.
    baud : int
        The device's bit rate (see the module notes).
    garbage, drop : float
        Fault probabilities per packet, 0..1.
    hangup_after : int, optional
        Packets after which the pty is closed.
    replug_after : float, optional
        Seconds after a hang-up before a new pty appears at :attr:`port`.
    hears_any_baud : bool
        Understand commands whatever the port's rate.
    autostart : bool
        Stream from :meth:`start` on, without waiting for a start command.
    repeat : bool
        Loop over the trajectory forever (default: stop streaming at its end).
    seed : int
        Seed of the fault generator.
    clock : HostClock, optional
        Clock for :attr:`SentPacket.t_write` (share the driver's to measure latency).

    Attributes
    ----------
    port : str
        Path the driver opens: a symlink to the current ``/dev/pts/N``.
    sent : list of SentPacket
    faults : FaultLog
    """

    protocol = ""
    default_baud = 9600
    packet_length = 0  # longest garbage burst is one less

    def __init__(
        self,
        *,
        rate: float = 200.0,
        baud: int | None = None,
        garbage: float = 0.0,
        drop: float = 0.0,
        hangup_after: int | None = None,
        replug_after: float | None = None,
        hears_any_baud: bool = False,
        autostart: bool = False,
        repeat: bool = False,
        seed: int = 0,
        clock: HostClock | None = None,
    ) -> None:
        if not rate > 0:
            raise ValueError(f"emulator: rate must be positive packets per second, got {rate!r}")
        for name, p in (("garbage", garbage), ("drop", drop)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"emulator: {name} must be a probability in 0..1, got {p!r}")
        self.rate = float(rate)
        self.baud = int(baud or self.default_baud)
        self.garbage = float(garbage)
        self.drop = float(drop)
        self.hangup_after = hangup_after
        self.replug_after = replug_after
        self.hears_any_baud = hears_any_baud
        self.repeat = repeat
        self.clock = clock if clock is not None else HostClock()
        self.rng = np.random.default_rng(seed)
        self.sent: list[SentPacket] = []
        self.faults = FaultLog()
        self.streaming = autostart
        self._autostart = autostart
        self._dir = tempfile.mkdtemp(prefix="perftime-pty-")
        self.port = os.path.join(self._dir, f"tty{self.protocol}")
        self._master = -1
        self._slave = -1
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._next = 0  # trajectory index
        self._inbuf = bytearray()
        self._damaged = False  # faults never hit two packets in a row (see the module notes)
        self._poison_next = False
        self.finished = threading.Event()  # set when the trajectory has been sent (repeat=False)
        self.gone = threading.Event()  # set when hung up for good
        self._lock = threading.Lock()
        self._make_pty()

    # -- pty -------------------------------------------------------------------------
    def _make_pty(self) -> None:
        m, s = os.openpty()
        tty.setraw(s)
        os.set_blocking(m, False)
        self._master, self._slave = m, s
        self.pts = os.ttyname(s)
        tmp = self.port + ".new"
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(self.pts, tmp)
        os.replace(tmp, self.port)

    def _hangup(self) -> None:
        for fd in (self._master, self._slave):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = -1
        self.faults.hangups += 1

    def _wait_drained(self, seconds: float) -> None:
        """Wait (at most ``seconds``) until the driver has read everything written.

        Bytes still queued in a pty when it hangs up are lost; a real unplug
        loses what is in flight too, but the tests want to know exactly what
        the driver could have read.
        """
        deadline = time.monotonic() + seconds
        empty_checks = 0
        while time.monotonic() < deadline and self._slave >= 0:
            time.sleep(0.01)  # the pty moves bytes to the reading side asynchronously
            try:
                waiting = struct.unpack("i", fcntl.ioctl(self._slave, termios.FIONREAD, b"\0\0\0\0"))[0]
            except OSError:
                return
            empty_checks = empty_checks + 1 if waiting == 0 else 0
            if empty_checks >= 3:
                return

    def port_baud(self) -> int | None:
        """The bit rate the driver has set on the port (None when unknown)."""
        if self._slave < 0:
            return None
        try:
            return _SPEEDS.get(termios.tcgetattr(self._slave)[5])
        except termios.error:
            return None

    def _mismatch(self) -> int | None:
        b = self.port_baud()
        return b if (b is not None and b != self.baud) else None

    # -- life cycle ------------------------------------------------------------------
    def start(self) -> "PtyEmulator":
        """Start the emulator thread; returns ``self``."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name=f"{type(self).__name__}", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the thread and remove the pty and its symlink."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._hangup()
        self.faults.hangups -= 1  # a stop is not a fault
        try:
            os.unlink(self.port)
        except OSError:
            pass
        try:
            os.rmdir(self._dir)
        except OSError:
            pass

    def __enter__(self) -> "PtyEmulator":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def url(self, **options: Any) -> str:
        """A ``serial://`` URL for this emulator's port with ``protocol`` and ``options``."""
        opts = {"protocol": self.protocol, **options}
        return f"serial://{self.port}?" + "&".join(f"{k}={v}" for k, v in opts.items())

    # -- I/O -------------------------------------------------------------------------
    def write(self, data: bytes) -> None:
        """Write bytes to the driver as the device would (garbled at a baud mismatch)."""
        rx = self._mismatch()
        if rx is not None:
            data = uart_resample(data, self.baud, rx)
            self.faults.garbled_writes += 1
        view = memoryview(data)
        while view and not self._stop.is_set() and self._master >= 0:
            try:
                k = os.write(self._master, view)
                view = view[k:]
            except BlockingIOError:
                select.select([], [self._master], [], 0.05)
            except OSError as exc:
                if exc.errno in (errno.EIO, errno.EBADF):
                    return
                raise

    def _run(self) -> None:
        period = 1.0 / self.rate
        next_t = time.monotonic()
        while not self._stop.is_set():
            if self._master < 0:
                if self.replug_after is None:
                    self.gone.set()
                    return
                if self._stop.wait(self.replug_after):
                    return
                with self._lock:
                    self._make_pty()
                    self.streaming = self._autostart
                    self.faults.replugs += 1
                next_t = time.monotonic()
                continue
            now = time.monotonic()
            wait = max(0.0, next_t - now) if self.streaming else 0.05
            try:
                r, _, _ = select.select([self._master], [], [], min(wait, 0.05))
            except (OSError, ValueError):
                r = []
            if r:
                try:
                    data = os.read(self._master, 4096)
                except BlockingIOError:
                    data = b""
                except OSError:
                    data = b""
                if data:
                    rx = self._mismatch()
                    if rx is not None and not self.hears_any_baud:
                        data = uart_resample(data, rx, self.baud)
                    self._inbuf += data
                    self._commands()
            if self.streaming and time.monotonic() >= next_t:
                next_t = max(next_t + period, time.monotonic() - 10 * period)
                if not self._send_next():
                    continue

    def _send_next(self) -> bool:
        n = self.trajectory_length()
        if self._next >= n:
            if self.repeat and n:
                self._next = 0
            else:
                self.finished.set()
                self.streaming = False
                return False
        i = self._next
        self._next += 1
        kind, values, packet = self.packet(i)
        intact = True
        wire = bytearray()
        rng = self.rng
        garbage = False
        damaged_before = self._damaged
        self._damaged = False
        if self._poison_next:  # a lost terminator joined this packet to the one before
            intact = False
            self._poison_next = False
        if self.garbage and not damaged_before and rng.random() < self.garbage:
            wire += self.garbage_burst()
            garbage = True
            self._damaged = True
            self.faults.garbage_bursts += 1
            self.faults.garbage_bytes += len(wire)
        body = bytearray(packet)
        if self.drop and not garbage and not damaged_before and rng.random() < self.drop:
            k = int(rng.integers(0, len(body)))
            del body[k]
            intact = False
            self._damaged = True
            self._poison_next = self.drop_damages_next(len(packet), k)
            self.faults.dropped_bytes += 1
        wire += body
        if self._mismatch() is not None:
            intact = False
        t = self.clock.now()
        self.write(bytes(wire))
        self.sent.append(SentPacket(i, kind, values, bytes(wire), intact, t))
        if self.hangup_after is not None and len(self.sent) == self.hangup_after:
            self._wait_drained(2.0)
            with self._lock:
                self._hangup()
        return True

    def drop_damages_next(self, length: int, k: int) -> bool:
        """Whether losing byte ``k`` of a ``length``-byte packet also spoils the next one."""
        return False

    def garbage_burst(self) -> bytes:
        """Random bytes, fewer than a packet's length."""
        n = int(self.rng.integers(1, max(self.packet_length, 2)))
        return bytes(self.rng.integers(0, 256, n, dtype=np.uint8))

    def _commands(self) -> None:
        """Act on the bytes in ``self._inbuf`` (subclasses)."""
        self._inbuf.clear()

    # -- the trajectory (subclasses) ----------------------------------------------------
    def trajectory_length(self) -> int:
        raise NotImplementedError

    def packet(self, i: int) -> tuple[str, dict[str, Any], bytes]:
        """Kind, values and bytes of trajectory entry ``i``."""
        raise NotImplementedError


def figure8(n: int, *, x_max: int, y_max: int, p_max: int, seed: int = 0) -> dict[str, np.ndarray]:
    """A figure-eight pen trajectory in device counts.

    Parameters
    ----------
    n : int
        Points.
    x_max, y_max, p_max : int
        Coordinate and pressure maxima, counts.
    seed : int
        Seed for the small random wobble.

    Returns
    -------
    dict of str to numpy.ndarray
        ``x``, ``y``, ``pressure`` (int64, shape (n,)), ``tip`` and
        ``proximity`` (bool): the pen hovers for the first and last 5%.
    """
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    x = (0.5 + 0.4 * np.sin(s)) * x_max + rng.normal(0, 2, n)
    y = (0.5 + 0.3 * np.sin(2 * s)) * y_max + rng.normal(0, 2, n)
    k = np.arange(n)
    tip = (k >= n // 20) & (k < n - n // 20)
    p = np.where(tip, (0.3 + 0.6 * np.sin(s / 2) ** 2) * p_max, 0)
    return {
        "x": np.clip(np.round(x), 0, x_max).astype(np.int64),
        "y": np.clip(np.round(y), 0, y_max).astype(np.int64),
        "pressure": np.clip(np.round(p), 0, p_max).astype(np.int64),
        "tip": tip,
        "proximity": np.ones(n, dtype=bool),
    }


class ISDV4Emulator(PtyEmulator):
    """A Wacom ISDV4 TabletPC digitiser on a pty.

    Parameters
    ----------
    trajectory : dict of str to array_like, optional
        ``x``, ``y``, ``pressure`` (counts), ``tip``, ``proximity`` (bool),
        optionally ``side``, ``eraser``, ``tilt_x``, ``tilt_y``; default
        :func:`figure8` of 1000 points.
    query : isdv4.QueryReply, optional
        Ranges it reports (default 26202 x 16325, pressure 1023, no tilt).
    touch_every : int
        Send a touch packet after every this many pen packets (0: none).
    touch_sensor_id : int
        Touch sensor id in the touch query reply (sets the packet length).
    baud : int
        Default 38400.
    **kw
        :class:`PtyEmulator` options.
    """

    protocol = "isdv4"
    default_baud = 38400
    packet_length = isdv4.PEN_LENGTH

    def __init__(
        self,
        trajectory: dict[str, Any] | None = None,
        *,
        query: isdv4.QueryReply | None = None,
        touch_every: int = 0,
        touch_sensor_id: int = 0,
        **kw: Any,
    ) -> None:
        self.query = query or isdv4.QueryReply(0, 26202, 16325, 1023, 0, 0, 0x0E10)
        self.touch_query = isdv4.TouchQueryReply(1, 10, touch_sensor_id, 4095, 4095, 10, 0x0E10)
        q = self.query
        self.traj = {k: np.asarray(v) for k, v in (trajectory or figure8(1000, x_max=q.x_max, y_max=q.y_max, p_max=q.pressure_max)).items()}
        self.touch_every = int(touch_every)
        super().__init__(**kw)

    def trajectory_length(self) -> int:
        n = len(self.traj["x"])
        return n + (n // self.touch_every if self.touch_every else 0)

    def packet(self, i: int) -> tuple[str, dict[str, Any], bytes]:
        if self.touch_every:
            block, r = divmod(i, self.touch_every + 1)
            if r == self.touch_every:
                j = block * self.touch_every
                tq = self.touch_query
                tx = int(self.traj["x"][j]) * tq.x_max // self.query.x_max
                ty = int(self.traj["y"][j]) * tq.y_max // self.query.y_max
                vals = {"x": tx, "y": ty, "down": True}
                return "touch", vals, isdv4.encode_touch(tx, ty, True, length=tq.packet_length)
            j = block * self.touch_every + r
        else:
            j = i
        t = self.traj

        def g(name: str, default: Any) -> Any:
            return t[name][j] if name in t else default

        vals = {
            "x": int(t["x"][j]),
            "y": int(t["y"][j]),
            "pressure": int(t["pressure"][j]),
            "tip": bool(g("tip", False)),
            "proximity": bool(g("proximity", True)),
            "side": bool(g("side", False)),
            "eraser": bool(g("eraser", False)),
            "tilt_x": int(g("tilt_x", 0)),
            "tilt_y": int(g("tilt_y", 0)),
        }
        return "pen", vals, isdv4.encode_pen(**vals)

    def _commands(self) -> None:
        data = bytes(self._inbuf)
        self._inbuf.clear()
        for c in data:
            cmd = bytes([c])
            self.faults.commands.append(cmd)
            if cmd == isdv4.CMD_STOP:
                self.streaming = False
            elif cmd == isdv4.CMD_START:
                self.streaming = True
            elif cmd == isdv4.CMD_QUERY:
                self.write(isdv4.encode_query_reply(self.query))
            elif cmd == isdv4.CMD_TOUCH_QUERY and self.touch_every:
                self.write(isdv4.encode_touch_query_reply(self.touch_query))


class Wacom4Emulator(PtyEmulator):
    """A Wacom Protocol IV tablet (default: an ArtZ II, "UD" model) on a pty.

    Parameters
    ----------
    trajectory : dict of str to array_like, optional
        ``x``, ``y``, ``pressure`` (counts), ``tip``, ``proximity`` (bool),
        optionally ``buttons`` (0..15, overrides ``tip``); default
        :func:`figure8` of 1000 points.
    model : str
        The ``~#`` reply text (decides the pressure bits).
    max_xy : (int, int)
        The ``~C`` reply.
    resolution : (int, int)
        Lines per inch in the ``~R`` reply.
    baud : int
        Default 9600.
    **kw
        :class:`PtyEmulator` options.
    """

    protocol = "wacom4"
    default_baud = 9600
    packet_length = wacom4.PACKET_LENGTH

    def __init__(
        self,
        trajectory: dict[str, Any] | None = None,
        *,
        model: str = "~#UD-0608-R00 V1.4-3",
        max_xy: tuple[int, int] = (15240, 15240),
        resolution: tuple[int, int] = (2540, 2540),
        **kw: Any,
    ) -> None:
        self.model_text = model
        self.model = wacom4.model_from_reply(model)
        self.max_xy = max_xy
        self.resolution = resolution
        self.traj = {
            k: np.asarray(v)
            for k, v in (trajectory or figure8(1000, x_max=max_xy[0], y_max=max_xy[1], p_max=self.model.pressure_max)).items()
        }
        super().__init__(**kw)

    def trajectory_length(self) -> int:
        return len(self.traj["x"])

    def packet(self, i: int) -> tuple[str, dict[str, Any], bytes]:
        t = self.traj
        buttons = int(t["buttons"][i]) if "buttons" in t else (1 if bool(t["tip"][i]) else 0)
        prox = bool(t["proximity"][i]) if "proximity" in t else True
        vals = {"x": int(t["x"][i]), "y": int(t["y"][i]), "pressure": int(t["pressure"][i]), "buttons": buttons, "proximity": prox}
        return "pen", vals, wacom4.encode_packet(
            vals["x"], vals["y"], vals["pressure"], proximity=prox, buttons=buttons, extra_z_bits=self.model.extra_z_bits
        )

    def _commands(self) -> None:
        buf = self._inbuf
        while True:
            if buf.startswith(b"~#"):
                del buf[:2]
                if buf[:1] == b"\r":
                    del buf[:1]
                self.faults.commands.append(b"~#")
                self.write(self.model_text.encode("ascii") + b"\r")
                continue
            k = buf.find(b"\r")
            if k < 0:
                if len(buf) > 64:
                    buf.clear()
                return
            cmd = bytes(buf[:k])
            del buf[: k + 1]
            self.faults.commands.append(cmd)
            if cmd == b"~C":
                self.write(f"~C{self.max_xy[0]},{self.max_xy[1]}\r".encode())
            elif cmd == b"~R":
                self.write(f"~RE202C900,002,02,{self.resolution[0]},{self.resolution[1]}\r".encode())
            elif cmd == b"ST":
                self.streaming = True
            elif cmd == b"SP":
                self.streaming = False


class LineEmulator(PtyEmulator):
    """A microcontroller speaking the line protocol on a pty.

    It prints its header when it receives ``?`` and, unless ``autostart``,
    starts streaming then (like a board that resets when the port opens).

    Parameters
    ----------
    trajectory : dict of str to array_like, optional
        One array per field of ``config`` (``t`` in ticks, ``p`` raw, ``b``
        integer); default: a figure-eight in millimetres at ``rate``.
    config : lines.LineConfig, optional
        What the header declares; default ``fields=t,x,y,p,b units=mm
        clock=ms`` with ranges, ``check=xor``.
    **kw
        :class:`PtyEmulator` options (default baud 115200).
    """

    protocol = "lines"
    default_baud = 115200
    packet_length = 24

    def __init__(self, trajectory: dict[str, Any] | None = None, *, config: lines.LineConfig | None = None, **kw: Any) -> None:
        rate = float(kw.get("rate", 200.0))
        self.config = config or lines.LineConfig(
            fields=("t", "x", "y", "p", "b"),
            units="mm",
            tick=1e-3,
            ranges={"x": (0.0, 200.0), "y": (0.0, 150.0), "p": (0.0, 1023.0)},
            rate=rate,
            name="emulated stick",
            check=True,
        )
        if trajectory is None:
            n = 1000
            s = np.linspace(0, 2 * np.pi, n, endpoint=False)
            trajectory = {
                "t": 5000 + np.round(np.arange(n) * 1000.0 / rate).astype(np.int64),
                "x": np.round(100 + 80 * np.sin(s), 2),
                "y": np.round(75 + 50 * np.sin(2 * s), 2),
                "p": np.round(512 + 400 * np.sin(s)).astype(np.int64),
                "b": (np.sin(s) > -0.5).astype(np.int64),
            }
        self.traj = {k: np.asarray(v) for k, v in trajectory.items()}
        missing = [f for f in self.config.fields if f not in self.traj]
        if missing:
            raise ValueError(f"LineEmulator: trajectory lacks field(s) {', '.join(missing)} declared by the header")
        super().__init__(**kw)

    def trajectory_length(self) -> int:
        return len(self.traj["t"])

    def packet(self, i: int) -> tuple[str, dict[str, Any], bytes]:
        vals = {f: self.traj[f][i].item() for f in self.config.fields}
        return "line", vals, (lines.format_sample(self.config, vals) + "\n").encode("ascii")

    def drop_damages_next(self, length: int, k: int) -> bool:
        return k == length - 1  # the newline: the next line joins this one

    def garbage_burst(self) -> bytes:
        """Random bytes then a newline (noise between lines)."""
        n = int(self.rng.integers(1, 16))
        junk = bytes(self.rng.integers(0, 256, n, dtype=np.uint8)).replace(b"\n", b"").replace(b"\r", b"")
        return junk + b"\n"

    def header(self) -> bytes:
        """The header line as sent (with a checksum under ``check=xor``)."""
        h = self.config.header_line()
        return ((lines.with_checksum(h) if self.config.check else h) + "\n").encode("ascii")

    def _commands(self) -> None:
        data = bytes(self._inbuf)
        self._inbuf.clear()
        if lines.QUERY in data:
            self.faults.commands.append(lines.QUERY)
            self.write(self.header())
            self.streaming = True


EMULATORS: dict[str, type[PtyEmulator]] = {"isdv4": ISDV4Emulator, "wacom4": Wacom4Emulator, "lines": LineEmulator}


def main(argv: list[str] | None = None) -> int:
    """``python -m capture.serial.sim PROTOCOL``: run an emulator until interrupted."""
    ap = argparse.ArgumentParser(prog="python -m capture.serial.sim", description=__doc__.split("\n\n")[0])
    ap.add_argument("protocol", choices=sorted(EMULATORS))
    ap.add_argument("--rate", type=float, default=200.0, help="packets per second")
    ap.add_argument("--garbage", type=float, default=0.0, help="probability of a garbage burst before a packet")
    ap.add_argument("--drop", type=float, default=0.0, help="probability of losing a byte of a packet")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    emu = EMULATORS[args.protocol](rate=args.rate, garbage=args.garbage, drop=args.drop, seed=args.seed, repeat=True)
    with emu:
        print(f"emulated {args.protocol} device on {emu.port} (-> {emu.pts}); record it with:\n  perftime record '{emu.url()}' take.perf")
        try:
            while not emu.gone.is_set():
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

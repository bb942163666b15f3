"""``serial:`` — tablets and home-made devices on a serial line, through pyserial.

URLs::

    serial:///dev/ttyUSB0?protocol=isdv4          Wacom ISDV4 TabletPC digitiser (baud 19200, then 38400)
    serial:///dev/ttyS0?protocol=wacom4           Wacom Protocol IV tablet (9600 baud)
    serial:///dev/ttyACM0?protocol=lines          a microcontroller printing the line protocol
    serial://COM3?protocol=lines&baud=115200      a Windows port
    serial:socket://host:7777?protocol=lines      any pyserial URL as the port (socket://,
    serial:rfc2217://host:2217?protocol=isdv4     rfc2217://, loop://, ...)

The transport is split from the parsing, as everywhere in :mod:`capture`: a
reader thread reads the port and stamps every piece of bytes with the host
clock the moment the read returns; the pure parsers of
:mod:`capture.serial` turn bytes into samples and report, for each
packet, the stream offset of its first byte.  A packet's time is the time
its first byte arrived: the arrival of the piece holding that byte, less
the wire time (10 bits per byte at the port's rate) of the bytes after it
in the piece, never earlier than the previous piece.  The reader asks for
one byte and then for whatever is waiting, so the first byte of a burst
usually arrives alone and its time is the read's.

Tablets have no clock of their own (``timestamp_source="host"``).  Line
protocol devices send their own time; it is mapped onto the host clock by
a :class:`~capture.clock.ClockMapping` (offset and drift, lower envelope of
the arrival times), restarted when the device clock runs backwards.

Bad input never stops a take: garbage between packets, truncated packets,
impossible values and lines that do not parse are dropped and counted
(:attr:`SerialDevice.counts`, logged at the end of a take on the
``capture.serial.device`` logger, as a warning when anything went wrong).
A disconnect (pyserial's "device reports readiness to read but returned no
data", or any read error) closes the port and retries it with backoff for
``reconnect`` seconds, redoing the protocol's handshake; the samples read
so far stay.  If the port does not come back the stream ends
(:attr:`~capture.device.Device.ended`, :attr:`SerialDevice.end_reason`).
"""

from __future__ import annotations

import bisect
import contextlib
import logging
import threading
import time
from collections import deque
from typing import Any, Callable, Iterator

import numpy as np

from capture.clock import ClockMapping, HostClock
from capture.device import Device, Option, ParsedURL
from capture.errors import CaptureError, DeviceNotFoundError, DeviceURLError
from capture.info import Capabilities, DeviceInfo
from capture.samples import SAMPLE_DTYPE, empty_samples
from capture.serial import isdv4, lines, wacom4
from capture.serial.framing import PacketParser, Parsed

log = logging.getLogger(__name__)

PROTOCOLS = ("isdv4", "wacom4", "lines")
DEFAULT_BAUD = {"wacom4": wacom4.BAUD, "lines": 115200}
#: seconds of device time before the line protocol's clock map fits a drift
MIN_DRIFT_SPAN = 10.0
#: seconds the reader blocks in one read (bounds the stop latency)
READ_TIMEOUT = 0.05


def _serial() -> Any:
    try:
        import serial
    except ImportError as exc:  # pragma: no cover - pyserial is a dependency
        raise CaptureError(f"serial: pyserial is not importable ({exc}); install pyserial>=3.5") from None
    return serial


class _Handshake:
    """Reads replies during a protocol handshake, through a parser of its own."""

    def __init__(self, port: Any, parser: PacketParser, counts: dict[str, int]) -> None:
        self.port = port
        self.parser = parser
        self.counts = counts

    def send(self, data: bytes) -> None:
        self.port.write(data)
        self.port.flush()

    def drain(self, seconds: float) -> None:
        """Read and parse (discarding samples) for ``seconds``."""
        self.wait_for(lambda r: False, seconds)

    def _account(self, got: Parsed) -> None:
        self.counts["handshake_samples_discarded"] += got.samples.shape[0]

    def wait_for(self, want: Callable[[Any], bool], seconds: float) -> Any:
        """Parse what arrives until a reply satisfying ``want`` or ``seconds`` pass; None on timeout."""
        return self._wait(want, seconds, lambda: self.port.read(max(1, self.port.in_waiting)))

    def wait_for_line(self, want: Callable[[Any], bool], seconds: float) -> Any:
        """Like :meth:`wait_for`, reading one line at a time so nothing after the reply is consumed."""
        return self._wait(want, seconds, lambda: self.port.read_until(b"\n", lines.MAX_LINE + 2))

    def _wait(self, want: Callable[[Any], bool], seconds: float, read: Callable[[], bytes]) -> Any:
        deadline = time.monotonic() + seconds
        try:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self.port.timeout = min(left, READ_TIMEOUT)
                data = read()
                if not data:
                    continue
                got = self.parser.feed(data)
                self._account(got)
                for _, reply in got.replies:
                    if want(reply):
                        return reply
        finally:
            self.port.timeout = READ_TIMEOUT

    def finish(self) -> None:
        """Count what the handshake's own parser threw away."""
        c = self.parser.counts
        self.counts["handshake_garbage_bytes"] = self.counts.get("handshake_garbage_bytes", 0) + c.garbage_bytes + c.truncated_bytes


class SerialDevice(Device):
    """A serial-line tablet or microcontroller (see the module docstring)."""

    scheme = "serial"
    summary = "serial devices through pyserial: Wacom ISDV4 and Protocol IV tablets, microcontrollers speaking the perftime line protocol"
    location_help = (
        "the port: serial:///dev/ttyUSB0, serial://COM3, or a pyserial URL after 'serial:' "
        "(serial:socket://HOST:PORT, serial:rfc2217://HOST:PORT, serial:loop://)"
    )
    OPTIONS = (
        Option("protocol", "choice", "lines", "wire protocol: isdv4 (TabletPC), wacom4 (Protocol IV), lines (docs/line-protocol.md)", choices=PROTOCOLS),
        Option("baud", "int", 0, "bit rate; 0 = the protocol's (isdv4: try 19200 then 38400; wacom4: 9600; lines: 115200)", minimum=0, maximum=4_000_000),
        Option("touch", "bool", False, "isdv4: report finger touches as samples (buttons bit 8, scaled to pen counts); 0 ignores and counts them"),
        Option("reconnect", "float", 5.0, "seconds to keep reopening the port after a disconnect before ending the take (0: end at once)", minimum=0.0),
        Option("timeout", "float", 1.0, "seconds to wait for each query reply or the line protocol's header", minimum=0.01, maximum=60.0),
    )

    def __init__(self, url: str | None = None, *, port: str = "", clock: HostClock | None = None, **options: Any) -> None:
        super().__init__(url, clock=clock, **options)
        if not port:
            raise DeviceURLError(
                f"{self.url!r}: serial: needs a port, e.g. serial:///dev/ttyUSB0?protocol=isdv4, serial://COM3?protocol=lines "
                "or serial:socket://HOST:PORT?protocol=lines"
            )
        if self.options["protocol"] not in PROTOCOLS:
            raise DeviceURLError(f"{self.url!r}: protocol={self.options['protocol']!r}: expected one of {', '.join(PROTOCOLS)}")
        self.port_name = port
        self.end_reason: str | None = None
        self._thread: threading.Thread | None = None
        self._port: Any = None
        self._transport: dict[str, int] = {}
        self._parser: PacketParser | None = None
        self._baud_found: int | None = None

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_url(cls, parsed: ParsedURL, *, clock: HostClock | None = None) -> "SerialDevice":
        opts = cls.parse_options(parsed)
        if "://" in parsed.path:
            port = parsed.path
        elif parsed.location:
            port = parsed.location + parsed.path
        else:
            port = parsed.path
        return cls(parsed.url, port=port, clock=clock, **opts)

    @classmethod
    def enumerate(cls) -> list[str]:
        try:
            from serial.tools import list_ports
        except ImportError:  # pragma: no cover
            return ["(pyserial's list_ports is not available)"]
        out = []
        for p in sorted(list_ports.comports(), key=lambda p: p.device):
            desc = ", ".join(x for x in (p.description, p.hwid) if x and x != "n/a")
            out.append(f"serial://{p.device}?protocol=isdv4|wacom4|lines" + (f"  ({desc})" if desc else ""))
        out.append("(simulated: python -m capture.serial.sim isdv4|wacom4|lines prints a port to open)")
        return out

    # -- counts ------------------------------------------------------------------------
    @property
    def counts(self) -> dict[str, int]:
        """Packets, garbage, truncated and bad packets, disconnects and reconnects so far."""
        out = dict(self._parser.counts.as_dict()) if self._parser is not None else {}
        out.update(self._transport)
        return out

    def take_report(self) -> dict[str, Any]:
        """Counts of the take (packets, garbage, truncated, bad, disconnects, reconnects) and why it ended."""
        out: dict[str, Any] = dict(self.counts)
        if self.end_reason:
            out["end_reason"] = self.end_reason
        return out

    def report(self) -> str:
        """One line of counts for the end of a take."""
        c = self.counts
        keys = ["packets", "garbage_bytes", "truncated", "bad_packets", "ignored", "disconnects", "reconnects"]
        keys += sorted(k for k in c if k not in keys and k not in ("bytes", "replies", "truncated_bytes", "handshake_samples_discarded", "chunks") and c[k])
        text = ", ".join(f"{k.replace('_', ' ')} {c.get(k, 0)}" for k in keys)
        end = f"; ended: {self.end_reason}" if self.end_reason else ""
        return f"{self.url}: {c.get('bytes', 0)} bytes, {text}{end}"

    # -- port --------------------------------------------------------------------------
    @property
    def _is_url(self) -> bool:
        return "://" in self.port_name

    def _open_port(self, baud: int) -> Any:
        serial = _serial()
        try:
            port = serial.serial_for_url(self.port_name, baudrate=baud, timeout=READ_TIMEOUT, write_timeout=2.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise DeviceNotFoundError(
                f"{self.url}: cannot open port {self.port_name!r}: {exc}. Check the device is plugged in and the port "
                f"name (perftime devices lists ports), and that you may use it (on Linux: the dialout group)"
            ) from None
        return port

    def _bauds(self) -> list[int]:
        proto = self.options["protocol"]
        if self.options["baud"]:
            return [int(self.options["baud"])]
        if proto == "isdv4":
            good = self._baud_found
            return [good] + [b for b in isdv4.BAUD_RATES if b != good] if good else list(isdv4.BAUD_RATES)
        return [DEFAULT_BAUD[proto]]

    def _connect(self) -> tuple[Any, dict[str, Any]]:
        """Open the port and do the protocol's handshake; return the port and facts for the info."""
        proto = self.options["protocol"]
        assert self._parser is not None
        if proto == "isdv4":
            return self._connect_isdv4()
        port = self._open_port(self._bauds()[0])
        try:
            if proto == "wacom4":
                facts = self._handshake_wacom4(_Handshake(port, wacom4.Wacom4Parser(), self._transport))
            else:
                facts = self._handshake_lines(_Handshake(port, self._parser, self._transport))
        except BaseException:
            port.close()
            raise
        return port, facts

    def _connect_isdv4(self) -> tuple[Any, dict[str, Any]]:
        stream = self._parser
        assert isinstance(stream, isdv4.ISDV4Parser)
        tried: list[str] = []
        timeout = self.options["timeout"]
        port = None
        try:
            for baud in self._bauds():
                if port is None:
                    port = self._open_port(baud)
                else:
                    port.baudrate = baud
                hs = _Handshake(port, isdv4.ISDV4Parser(), self._transport)
                hs.send(isdv4.CMD_STOP)
                hs.drain(0.05)
                port.reset_input_buffer()
                hs.send(isdv4.CMD_QUERY)
                reply = hs.wait_for(lambda r: isinstance(r, isdv4.QueryReply), timeout)
                hs.finish()
                if reply is None:
                    tried.append(f"{baud} baud: no query reply within {timeout:g} s")
                    continue
                problems = reply.problems()
                if problems:
                    self._transport["implausible_query_replies"] = self._transport.get("implausible_query_replies", 0) + 1
                    tried.append(f"{baud} baud: nonsense query reply ({'; '.join(problems)})")
                    continue
                stream.query = reply
                touch_q = None
                if self.options["touch"]:
                    hs = _Handshake(port, isdv4.ISDV4Parser(), self._transport)
                    hs.send(isdv4.CMD_TOUCH_QUERY)
                    touch_q = hs.wait_for(lambda r: isinstance(r, isdv4.TouchQueryReply), timeout)
                    hs.finish()
                    if touch_q is not None:
                        stream.touch_query = touch_q
                hs.send(isdv4.CMD_START)
                self._baud_found = baud
                facts: dict[str, Any] = {"baud": baud, "query": isdv4.describe_query(reply), "baud_tried": tried + [f"{baud} baud: ok"]}
                if touch_q is not None:
                    facts["touch_query"] = {"sensor_id": touch_q.sensor_id, "x_max": touch_q.x_max, "y_max": touch_q.y_max, "packet_length": touch_q.packet_length}
                return port, facts
        except BaseException:
            if port is not None:
                port.close()
            raise
        if port is not None:
            port.close()
        raise CaptureError(
            f"{self.url}: no ISDV4 digitiser answered the query ('*') on {self.port_name}: " + "; ".join(tried)
            + ". Check protocol=isdv4 is right for this device, try baud=19200 or baud=38400 explicitly, "
            "and that no other program (e.g. inputattach) holds the port"
        )

    def _handshake_wacom4(self, hs: _Handshake) -> dict[str, Any]:
        stream = self._parser
        assert isinstance(stream, wacom4.Wacom4Parser)
        parser = hs.parser
        assert isinstance(parser, wacom4.Wacom4Parser)
        timeout = self.options["timeout"]
        hs.send(wacom4.COMMAND_STOP)
        hs.drain(0.05)
        hs.port.reset_input_buffer()
        hs.send(wacom4.REQUEST_MODEL)
        reply = hs.wait_for(lambda r: isinstance(r, str) and r.startswith("~#"), timeout)
        if reply is None:
            raise CaptureError(
                f"{self.url}: no reply to the Protocol IV model query ('~#') within {timeout:g} s at {hs.port.baudrate} baud. "
                "Check protocol=wacom4 is right, the baud rate (Protocol IV tablets start at 9600; try baud=19200), and the cable"
            )
        model = wacom4.model_from_reply(reply)
        parser.model = model
        hs.send(wacom4.REQUEST_CONFIGURATION)
        hs.wait_for(lambda r: isinstance(r, str) and r.startswith("~R"), timeout)
        hs.send(wacom4.REQUEST_MAX_COORDINATES)
        hs.wait_for(lambda r: isinstance(r, str) and r.startswith("~C"), timeout)
        hs.finish()
        stream.model, stream.max_xy, stream.resolution = parser.model, parser.max_xy, parser.resolution
        hs.send(wacom4.SETUP + wacom4.COMMAND_START)
        return {
            "baud": hs.port.baudrate,
            "model": model.reply,
            "model_code": model.code,
            "model_known": model.known,
            "rom_version": f"{model.version[0]}.{model.version[1]}",
            "pressure_bits": 7 + model.extra_z_bits,
            "max_xy": list(parser.max_xy) if parser.max_xy else None,
            "resolution_lpi": list(parser.resolution) if parser.resolution else None,
        }

    def _handshake_lines(self, hs: _Handshake) -> dict[str, Any]:
        parser = self._parser
        assert isinstance(parser, lines.LineParser)
        timeout = self.options["timeout"]
        hs.send(lines.QUERY)
        cfg = hs.wait_for_line(lambda r: isinstance(r, lines.LineConfig), timeout)
        if cfg is None and parser.config is None:
            parser.config = lines.DEFAULT_CONFIG
            self._transport["no_header"] = 1
            log.warning(
                "%s: no '%s' header line within %g s; assuming the defaults (%s). See docs/line-protocol.md",
                self.url, lines.MAGIC, timeout, lines.DEFAULT_CONFIG.header_line(),
            )
        return {"baud": getattr(hs.port, "baudrate", None), "header": parser.config.header_line() if parser.config else None}

    # -- hooks -------------------------------------------------------------------------
    def _open(self) -> DeviceInfo:
        proto = self.options["protocol"]
        self._transport = {"disconnects": 0, "reconnects": 0, "chunks": 0, "handshake_samples_discarded": 0}
        self._parser = {"isdv4": lambda: isdv4.ISDV4Parser(touch=self.options["touch"]), "wacom4": wacom4.Wacom4Parser, "lines": lines.LineParser}[proto]()
        self.end_reason = None
        port, facts = self._connect()
        self._port = port
        self._facts = facts
        self._lock = threading.Lock()
        self._batches: list[np.ndarray] = []
        self._stop = threading.Event()
        self._gone = False
        self._chunks: deque[tuple[int, int, float]] = deque()  # (start offset, end offset, arrival time)
        self._mark_start()
        self._last_t = -np.inf
        self._mapping = ClockMapping() if proto == "lines" else None
        self._epoch_start: float | None = None
        self._min_offset = np.inf
        self._info_base = self._make_info(facts)
        self._thread = threading.Thread(target=self._reader, name=f"serial reader {self.port_name}", daemon=True)
        self._thread.start()
        return self._info_base

    def _make_info(self, facts: dict[str, Any]) -> DeviceInfo:
        proto = self.options["protocol"]
        parser = self._parser
        extra = {"protocol": proto, "port": self.port_name, **facts}
        if isinstance(parser, isdv4.ISDV4Parser):
            q = parser.query
            assert q is not None
            ranges = {"x": (0.0, float(q.x_max)), "y": (0.0, float(q.y_max)), "pressure": (0.0, 1.0)}
            if q.tilt_x_max:
                ranges["tilt_x"] = (float(-((q.tilt_x_max + 1) // 2)), float(q.tilt_x_max - (q.tilt_x_max + 1) // 2))
            if q.tilt_y_max:
                ranges["tilt_y"] = (float(-((q.tilt_y_max + 1) // 2)), float(q.tilt_y_max - (q.tilt_y_max + 1) // 2))
            extra["buttons"] = "bit 0 tip, bit 1 side switch" + (", bit 8 touch sample" if self.options["touch"] else "")
            return DeviceInfo(
                scheme="serial", name=f"Wacom ISDV4 digitiser (firmware {q.version})", url=self.url, units="counts", dims=2,
                ranges=ranges, nominal_rate=None, timestamp_resolution=None, timestamp_source="host",
                has_pressure=True, has_tilt=bool(q.tilt_x_max or q.tilt_y_max), extra=extra,
            )
        if isinstance(parser, wacom4.Wacom4Parser):
            ranges = {"pressure": (0.0, 1.0)}
            if parser.max_xy:
                ranges["x"] = (0.0, float(parser.max_xy[0]))
                ranges["y"] = (0.0, float(parser.max_xy[1]))
            extra["buttons"] = "stylus: bit 0 tip, bit 1 side switch, bit 2 second switch or eraser; cursor: buttons as sent"
            return DeviceInfo(
                scheme="serial", name=parser.model.name, url=self.url, units="counts", dims=2, ranges=ranges,
                nominal_rate=None, timestamp_resolution=None, timestamp_source="host", has_pressure=True, extra=extra,
            )
        assert isinstance(parser, lines.LineParser) and parser.config is not None
        cfg = parser.config
        ranges = {k: v for k, v in cfg.ranges.items() if k in ("x", "y", "z")}
        if "p" in cfg.fields:
            ranges["pressure"] = (0.0, 1.0)
        extra["device_extra"] = dict(cfg.extra)
        return DeviceInfo(
            scheme="serial", name=cfg.name, url=self.url, units=cfg.units, dims=cfg.dims, ranges=ranges,
            nominal_rate=cfg.rate, timestamp_resolution=cfg.tick, timestamp_source="device",
            has_pressure="p" in cfg.fields, has_device_clock=True, extra=extra,
        )

    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """An ISDV4 tablet emulated on a pseudo-terminal (:mod:`capture.serial.sim`), running inside the block."""
        from capture.serial.sim import ISDV4Emulator

        with ISDV4Emulator(repeat=True) as emu:
            yield emu.url()

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """Tablets: tip contact, proximity (hover) and side switches; the line protocol: what its header declares.

        A line-protocol device has contact when it sends buttons (bit 0) or pressure, and then
        its other samples are hover; buttons only with a ``b`` field.
        """
        parser = self._parser
        if isinstance(parser, lines.LineParser) and parser.config is not None:
            fields = parser.config.fields
            pen_down = "b" in fields or "p" in fields
            return Capabilities(contact=pen_down, hover=pen_down, pressure=info.has_pressure, buttons="b" in fields,
                                three_d=info.dims == 3)
        return Capabilities(contact=True, hover=True, pressure=info.has_pressure, tilt=info.has_tilt, buttons=True)

    def _read(self) -> np.ndarray:
        with self._lock:
            batches, self._batches = self._batches, []
            gone = self._gone
        if not batches:
            if gone:
                self.ended = True
            return empty_samples(0)
        out = batches[0] if len(batches) == 1 else np.concatenate(batches)
        if gone:
            with self._lock:
                if not self._batches:
                    self.ended = True
        return out

    def _close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        port, self._port = self._port, None
        if port is not None:
            try:
                if self.options["protocol"] == "isdv4":
                    port.write(isdv4.CMD_STOP)
                elif self.options["protocol"] == "wacom4":
                    port.write(wacom4.COMMAND_STOP)
            except Exception:
                pass
            try:
                port.close()
            except Exception:
                pass
        level = logging.WARNING if (self._parser is not None and self._parser.counts.trouble) or self._transport.get("disconnects") else logging.INFO
        log.log(level, "%s", self.report())

    # -- the reader thread ---------------------------------------------------------------
    def _reader(self) -> None:
        serial = _serial()
        port = self._port
        while not self._stop.is_set():
            try:
                data = port.read(max(1, port.in_waiting))
                t = self.clock.now()
            except (serial.SerialException, OSError, TypeError, AttributeError) as exc:
                # pyserial: "device reports readiness to read but returned no data" on a hang-up;
                # TypeError/AttributeError when the port object was torn down under us
                port = self._reconnect(port, exc)
                if port is None:
                    return
                continue
            if data:
                self._ingest(data, t, port)

    def _mark_start(self) -> None:
        """No byte from now on arrived before now: bound the back-dating of the first piece."""
        assert self._parser is not None
        pos = self._parser.position
        now = self.clock.now()
        self._chunks.append((pos, pos, now))
        self._floor_t = now

    def _ingest(self, data: bytes, t: float, port: Any) -> None:
        parser = self._parser
        assert parser is not None
        start = parser.position
        parsed = parser.feed(data)
        end = parser.position
        t = max(t, self._chunks[-1][2] if self._chunks else -np.inf)
        self._chunks.append((start, end, t))
        self._transport["chunks"] += 1
        self._emit(parsed, port)
        # keep the pieces that may still hold the first byte of a pending packet
        keep_from = parser.position - parser.pending
        while len(self._chunks) > 1 and self._chunks[0][1] <= keep_from:
            self._floor_t = self._chunks.popleft()[2]

    def _times(self, offsets: np.ndarray, port: Any) -> np.ndarray:
        """Host arrival time (s) of the bytes at ``offsets`` (see the module docstring)."""
        chunks = list(self._chunks)
        starts = [c[0] for c in chunks]
        baud = getattr(port, "baudrate", 0) or 0
        byte_time = 0.0 if (self._is_url or not baud) else 10.0 / baud
        out = np.empty(offsets.shape[0])
        for i, off in enumerate(offsets.tolist()):
            k = max(bisect.bisect_right(starts, off) - 1, 0)
            s, e, t = chunks[k]
            prev = chunks[k - 1][2] if k > 0 else self._floor_t
            out[i] = max(prev, t - (e - 1 - off) * byte_time)
        return out

    def _emit(self, parsed: Parsed, port: Any) -> None:
        for _, reply in parsed.replies:
            if isinstance(reply, lines.ClockReset) and self._mapping is not None:
                self._mapping = ClockMapping()
        s = parsed.samples
        if not s.shape[0]:
            return
        s = s.copy()
        arrival = self._times(parsed.offsets, port)
        if self._mapping is not None:
            dev = s["device_t"]
            resets = [off for off, r in parsed.replies if isinstance(r, lines.ClockReset)]
            first_new = int(np.searchsorted(parsed.offsets, resets[-1])) if resets else 0
            if resets:  # samples after a reset in this piece belong to the new clock
                s["t"][:first_new] = arrival[:first_new]
                self._mapping = ClockMapping()
                self._epoch_start = None
            s["t"][first_new:] = self._map(dev[first_new:], arrival[first_new:])
            # a sample is never stamped after its first byte arrived
            s["t"] = np.minimum(s["t"], arrival)
        else:
            s["t"] = arrival
        t = np.maximum.accumulate(np.maximum(s["t"], self._last_t))
        s["t"] = t
        self._last_t = float(t[-1])
        with self._lock:
            self._batches.append(s)

    def _map(self, dev: np.ndarray, arrival: np.ndarray) -> np.ndarray:
        """Device seconds -> host seconds for one clock epoch.

        For the first :data:`MIN_DRIFT_SPAN` seconds of device time the map
        is an offset alone (the smallest ``arrival - device``): a drift
        fitted over a short span is mostly arrival jitter and, extrapolated,
        would throw the stamps off by far more than any crystal drifts.
        After that, the :class:`~capture.clock.ClockMapping` fit.
        """
        assert self._mapping is not None
        if not dev.shape[0]:
            return dev.copy()
        self._mapping.add(dev, arrival)
        if self._epoch_start is None:
            self._epoch_start = float(dev[0])
            self._min_offset = np.inf
        self._min_offset = min(self._min_offset, float(np.min(arrival - dev)))
        if float(dev[-1]) - self._epoch_start < MIN_DRIFT_SPAN:
            return dev + self._min_offset
        return self._mapping.map(dev)

    def _reconnect(self, port: Any, exc: BaseException) -> Any:
        self._transport["disconnects"] += 1
        log.info("%s: disconnected (%s); reconnecting for up to %g s", self.url, exc, self.options["reconnect"])
        try:
            port.close()
        except Exception:
            pass
        assert self._parser is not None
        self._parser.flush()
        deadline = time.monotonic() + self.options["reconnect"]
        delay = 0.05
        last = str(exc)
        while not self._stop.is_set() and time.monotonic() < deadline:
            if self._stop.wait(min(delay, max(deadline - time.monotonic(), 0.0))):
                break
            delay = min(delay * 2.0, 1.0)
            try:
                new_port, _ = self._connect()
            except (CaptureError, OSError, _serial().SerialException) as err:
                last = str(err)
                continue
            self._transport["reconnects"] += 1
            self._mark_start()
            self._port = new_port
            return new_port
        if self._stop.is_set():
            self._port = None
            return None
        self.end_reason = f"disconnected and not back within {self.options['reconnect']:g} s ({last})"
        self._port = None
        with self._lock:
            self._gone = True
        return None


__all__ = ["SerialDevice", "PROTOCOLS"]

"""The perftime line protocol for home-made devices: the pure parser.

A device prints one header line, then one sample per line (ASCII, ``\\n``
or ``\\r\\n`` terminated).  The full description, with a microcontroller
sketch, is ``docs/line-protocol.md``; in short::

    #perftime-lines 1 fields=t,x,y,p,b units=mm clock=ms x=0:200 y=0:150 p=0:1023 rate=100 name=stick
    10250,101.5,88.25,512,1
    10260,101.9,88.50,530,1*5A

* The header starts with ``#perftime-lines`` and the protocol version, then
  ``key=value`` tokens: ``fields`` (order of the values, from ``t x y z p b``;
  ``t``, ``x``, ``y`` required), ``units`` (pixels, mm, metres, counts),
  ``clock`` (the device time unit: ``s``, ``ms``, ``us`` or seconds per
  tick), ``wrap`` (ticks at which the device counter wraps, e.g.
  ``4294967296``), ranges ``x=lo:hi`` ``y=`` ``z=`` ``p=`` (``p`` is raw
  pressure, mapped onto 0..1; default ``0:1``), ``rate`` (Hz), ``name``
  (``_`` for spaces) and ``check=xor`` (every line carries a checksum).
  Unknown keys are kept (forward compatible).
* A sample line holds the declared fields, comma separated.  An optional
  ``*HH`` suffix is the XOR of every byte before the ``*``, in hex; it is
  checked when present and required under ``check=xor``.
* Other lines starting with ``#`` are comments.  The device prints its
  header again when it receives ``?``.

Device time is unwrapped and converted to seconds (``device_t``); mapping
it onto the host clock is the transport's job.  A device time that runs
backwards (other than a declared wrap) means the device restarted: it is
counted (``clock_resets``) and reported as a :class:`ClockReset` reply, so
the transport can start a new clock mapping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from capture.info import UNITS
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID
from capture.serial.framing import NAN, PacketParser, Parsed

MAGIC = "#perftime-lines"
VERSION = 1
#: the byte a device answers with its header
QUERY = b"?"
#: longest line accepted, bytes (without the terminator)
MAX_LINE = 256
FIELD_NAMES = ("t", "x", "y", "z", "p", "b")
CLOCK_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6}


class HeaderError(ValueError):
    """A header line that cannot be used (the message says which token and why)."""


@dataclass(frozen=True)
class LineConfig:
    """What a header line declares.

    Attributes
    ----------
    fields : tuple of str
        Order of the values on a sample line.
    units : str
        Position units (one of :data:`capture.info.UNITS`).
    tick : float
        Seconds per device clock tick.
    wrap : int
        Ticks at which the device clock wraps to 0 (0: never).
    ranges : dict of str to (float, float)
        Declared inclusive ranges for ``x``, ``y``, ``z`` (units) and ``p`` (raw).
    rate : float or None
        Nominal sample rate, Hz.
    name : str
        Device name.
    check : bool
        Every line carries a ``*HH`` checksum.
    version : int
        Protocol version of the header.
    extra : dict of str to str
        Header tokens this parser does not know.
    """

    fields: tuple[str, ...] = ("t", "x", "y", "p", "b")
    units: str = "counts"
    tick: float = 1e-3
    wrap: int = 0
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)
    rate: float | None = None
    name: str = "line-protocol device"
    check: bool = False
    version: int = VERSION
    extra: dict[str, str] = field(default_factory=dict)

    @property
    def dims(self) -> int:
        """3 when the lines carry ``z``, else 2."""
        return 3 if "z" in self.fields else 2

    @property
    def pressure_range(self) -> tuple[float, float]:
        """Raw pressure mapped onto 0..1 (default ``(0, 1)``)."""
        return self.ranges.get("p", (0.0, 1.0))

    def header_line(self) -> str:
        """The header line that declares this configuration (without terminator)."""

        def num(v: float) -> str:
            return repr(int(v)) if float(v).is_integer() else repr(float(v))

        clock = next((k for k, v in CLOCK_UNITS.items() if v == self.tick), repr(self.tick))
        parts = [MAGIC, str(self.version), "fields=" + ",".join(self.fields), f"units={self.units}", f"clock={clock}"]
        if self.wrap:
            parts.append(f"wrap={self.wrap}")
        for k in ("x", "y", "z", "p"):
            if k in self.ranges:
                lo, hi = self.ranges[k]
                parts.append(f"{k}={num(lo)}:{num(hi)}")
        if self.rate is not None:
            parts.append(f"rate={num(self.rate)}")
        parts.append("name=" + self.name.replace(" ", "_"))
        if self.check:
            parts.append("check=xor")
        parts += [f"{k}={v}" for k, v in self.extra.items()]
        return " ".join(parts)


def checksum(body: bytes) -> int:
    """XOR of the bytes (the ``*HH`` value of a line whose text before ``*`` is ``body``)."""
    c = 0
    for b in body:
        c ^= b
    return c


def with_checksum(line: str) -> str:
    """``line`` with its ``*HH`` suffix appended."""
    return f"{line}*{checksum(line.encode('ascii')):02X}"


def parse_header(text: str) -> LineConfig:
    """Decode a header line.

    Parameters
    ----------
    text : str
        The line, starting with ``#perftime-lines``, without terminator or checksum.

    Returns
    -------
    LineConfig

    Raises
    ------
    HeaderError
        A token that is malformed or out of range.
    """
    tokens = text.split()
    if not tokens or tokens[0] != MAGIC:
        raise HeaderError(f"header: expected it to start with {MAGIC!r}, got {text[:40]!r}")
    if len(tokens) < 2 or not tokens[1].isdigit():
        raise HeaderError(f"header: expected the protocol version after {MAGIC} (e.g. '{MAGIC} 1')")
    version = int(tokens[1])
    if version != VERSION:
        raise HeaderError(f"header: protocol version {version}; this parser reads version {VERSION}")
    cfg: dict[str, Any] = {"ranges": {}, "extra": {}}
    for tok in tokens[2:]:
        key, eq, val = tok.partition("=")
        if not eq or not key:
            raise HeaderError(f"header: token {tok!r} is not KEY=VALUE")
        if key == "fields":
            names = tuple(val.split(","))
            if len(set(names)) != len(names) or any(n not in FIELD_NAMES for n in names) or not {"t", "x", "y"} <= set(names):
                raise HeaderError(f"header: fields={val!r}: expected distinct names from {','.join(FIELD_NAMES)} including t, x and y")
            cfg["fields"] = names
        elif key == "units":
            if val not in UNITS:
                raise HeaderError(f"header: units={val!r}: expected one of {', '.join(UNITS)}")
            cfg["units"] = val
        elif key == "clock":
            if val in CLOCK_UNITS:
                cfg["tick"] = CLOCK_UNITS[val]
            else:
                tick = _number(val, "clock")
                if not (math.isfinite(tick) and 0 < tick <= 10):
                    raise HeaderError(f"header: clock={val!r}: expected s, ms, us or seconds per tick in (0, 10]")
                cfg["tick"] = tick
        elif key == "wrap":
            if not val.isdigit() or int(val) < 2:
                raise HeaderError(f"header: wrap={val!r}: expected the tick count at which the clock wraps, e.g. 4294967296")
            cfg["wrap"] = int(val)
        elif key in ("x", "y", "z", "p"):
            lo_s, colon, hi_s = val.partition(":")
            lo, hi = _number(lo_s, key), _number(hi_s, key) if colon else math.nan
            if not (colon and math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise HeaderError(f"header: {key}={val!r}: expected LOW:HIGH with LOW < HIGH, e.g. {key}=0:1023")
            cfg["ranges"][key] = (lo, hi)
        elif key == "rate":
            rate = _number(val, "rate")
            if not (math.isfinite(rate) and rate > 0):
                raise HeaderError(f"header: rate={val!r}: expected a positive rate in Hz")
            cfg["rate"] = rate
        elif key == "name":
            cfg["name"] = val.replace("_", " ")
        elif key == "check":
            if val not in ("xor", "none"):
                raise HeaderError(f"header: check={val!r}: expected xor or none")
            cfg["check"] = val == "xor"
        else:
            cfg["extra"][key] = val
    return LineConfig(version=version, **cfg)


def _number(text: str, key: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise HeaderError(f"header: {key}: {text!r} is not a number") from None


@dataclass(frozen=True)
class ClockReset:
    """Reply marking a device clock that ran backwards (the device restarted).

    Attributes
    ----------
    previous, new : float
        Device seconds before and after.
    """

    previous: float
    new: float


def format_sample(cfg: LineConfig, values: dict[str, float | int], *, checksum_suffix: bool | None = None) -> str:
    """A sample line for ``cfg`` (the inverse of parsing one).

    Parameters
    ----------
    cfg : LineConfig
    values : dict
        One value per field name (``t`` in ticks, ``p`` raw, ``b`` integer).
    checksum_suffix : bool, optional
        Append ``*HH``; default ``cfg.check``.
    """
    parts = []
    for f in cfg.fields:
        v = values[f]
        if f in ("t", "b") or float(v).is_integer():
            parts.append(str(int(v)))
        else:
            parts.append(repr(float(v)))
    line = ",".join(parts)
    if cfg.check if checksum_suffix is None else checksum_suffix:
        line = with_checksum(line)
    return line


class LineParser(PacketParser):
    """Incremental parser of the line protocol.

    Parameters
    ----------
    config : LineConfig, optional
        The configuration to use before a header arrives.  Without one,
        sample lines before the first header are dropped and counted
        (``before_header``); the transport sets :attr:`config` to the
        defaults if the device never sends a header.

    Notes
    -----
    Samples: ``device_t`` in device seconds (unwrapped), ``x``, ``y``
    (``z``) as sent, ``pressure`` mapped from the declared ``p`` range onto
    0..1 (NaN without a ``p`` field), ``buttons`` as sent; ``FLAG_VALID |
    FLAG_IN_RANGE``, and ``FLAG_CONTACT`` when button bit 0 is set (or,
    without a ``b`` field, when pressure is above 0).  Values outside a
    declared range, a failed or missing (under ``check=xor``) checksum,
    the wrong number of values or text that is not a number make the line
    bad.  Replies are :class:`LineConfig` (a header) and
    :class:`ClockReset`.
    """

    protocol = "lines"

    def __init__(self, config: LineConfig | None = None) -> None:
        super().__init__()
        self.config = config
        self._buf = bytearray()
        self._buf_start = 0
        self._overlong = False
        self._last_raw: float | None = None
        self._epoch = 0.0  # ticks added for wraps
        self._last_dev: float | None = None

    @property
    def pending(self) -> int:
        return len(self._buf)

    def set_config(self, config: LineConfig) -> None:
        """Use ``config`` from now on (as a header would)."""
        self.config = config

    def feed(self, data: bytes) -> Parsed:
        data = bytes(data)
        base = self.position
        n = len(data)
        self.position += n
        self.counts.bytes += n
        rows: list[tuple[Any, ...]] = []
        offsets: list[int] = []
        replies: list[tuple[int, Any]] = []
        i = 0
        buf = self._buf
        while i < n:
            j_n = data.find(b"\n", i)
            j_r = data.find(b"\r", i)
            if j_n < 0 and j_r < 0:
                j = -1
            elif j_n < 0 or (0 <= j_r < j_n):
                j = j_r
            else:
                j = j_n
            end = n if j < 0 else j
            if not buf and end > i:
                self._buf_start = base + i
            if not self._overlong:
                buf += data[i:end]
                if len(buf) > MAX_LINE:
                    self._overlong = True
                    self.counts.bad_packets += 1
                    self.counts.bump("overlong_lines")
                    buf.clear()
            if j < 0:
                break
            i = j + 1
            if self._overlong:
                self._overlong = False
                continue
            if buf:
                line = bytes(buf)
                buf.clear()
                self._line(line, self._buf_start, rows, offsets, replies)
        return Parsed.build(rows, offsets, replies)

    def flush(self) -> Parsed:
        if self._buf:
            self.counts.truncated += 1
            self.counts.truncated_bytes += len(self._buf)
            self._buf.clear()
        self._overlong = False
        return Parsed.empty()

    def _bad(self, why: str) -> None:
        self.counts.bad_packets += 1
        self.counts.bump(why)

    def _line(self, raw: bytes, offset: int, rows: list, offsets: list, replies: list) -> None:
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            self._bad("bad_lines")
            return
        if not text.isprintable():
            self._bad("bad_lines")
            return
        text = text.strip().lstrip("?").lstrip()  # a port that echoes our header query
        if not text:
            return
        star = text.rfind("*")
        has_sum = star >= 0 and len(text) - star == 3
        if has_sum:
            try:
                want = int(text[star + 1 :], 16)
            except ValueError:
                self._bad("checksum_errors")
                return
            if checksum(text[:star].encode("ascii")) != want:
                self._bad("checksum_errors")
                return
            text = text[:star].rstrip()
        if text.startswith("#"):
            if text.startswith(MAGIC):
                try:
                    cfg = parse_header(text)
                except HeaderError:
                    self._bad("bad_headers")
                    return
                self.config = cfg
                self.counts.replies += 1
                replies.append((offset, cfg))
            else:
                self.counts.bump("comments")
            return
        cfg = self.config
        if cfg is None:
            self.counts.ignored += 1
            self.counts.bump("before_header")
            return
        if cfg.check and not has_sum:
            self._bad("checksum_errors")
            return
        parts = text.split(",")
        if len(parts) != len(cfg.fields):
            self._bad("bad_lines")
            return
        vals: dict[str, float] = {}
        for name, part in zip(cfg.fields, parts):
            part = part.strip()
            try:
                if name in ("t", "b"):
                    v = float(int(part))
                else:
                    v = float(part)
            except ValueError:
                self._bad("bad_lines")
                return
            if not math.isfinite(v):
                self._bad("bad_lines")
                return
            vals[name] = v
        if vals["t"] < 0 or vals.get("b", 0.0) < 0 or vals.get("b", 0.0) >= 2**32 or (cfg.wrap and vals["t"] >= cfg.wrap):
            self._bad("bad_lines")
            return
        for k in ("x", "y", "z", "p"):
            if k in vals and k in cfg.ranges:
                lo, hi = cfg.ranges[k]
                if not lo <= vals[k] <= hi:
                    self._bad("out_of_range")
                    return
        raw_t = vals["t"]
        if self._last_raw is not None and raw_t < self._last_raw:
            if cfg.wrap and self._last_raw - raw_t > cfg.wrap / 2:
                self._epoch += cfg.wrap
                self.counts.bump("clock_wraps")
            else:
                prev = self._last_dev if self._last_dev is not None else NAN
                self._epoch = 0.0
                self.counts.bump("clock_resets")
                replies.append((offset, ClockReset(prev, raw_t * cfg.tick)))
        self._last_raw = raw_t
        dev = (self._epoch + raw_t) * cfg.tick
        self._last_dev = dev
        if "p" in vals:
            lo, hi = cfg.pressure_range
            pressure = (vals["p"] - lo) / (hi - lo)
        else:
            pressure = NAN
        buttons = int(vals.get("b", 0))
        contact = bool(buttons & 1) if "b" in vals else (pressure > 0)
        flags = FLAG_VALID | FLAG_IN_RANGE | (FLAG_CONTACT if contact else 0)
        rows.append((NAN, dev, vals["x"], vals["y"], vals.get("z", NAN), pressure, NAN, NAN, buttons, flags))
        offsets.append(offset)
        self.counts.packets += 1


DEFAULT_CONFIG = LineConfig()

__all__ = [
    "LineConfig",
    "LineParser",
    "ClockReset",
    "HeaderError",
    "parse_header",
    "format_sample",
    "checksum",
    "with_checksum",
    "DEFAULT_CONFIG",
    "MAGIC",
    "QUERY",
]

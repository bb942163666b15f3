"""The device base class and URL options.

A device URL reads ``SCHEME:[//LOCATION][/PATH][?OPTION=VALUE[&OPTION=VALUE...]]``
(see :data:`URL_GRAMMAR`).  A backend subclasses :class:`Device`, declares
its ``scheme``, its :class:`Option` s and a one-line ``summary``, and
implements the I/O hooks :meth:`Device._open`, :meth:`Device._read` and
:meth:`Device._close`; it says what its samples carry in
:meth:`Device._capabilities` and how to open it without hardware in
:meth:`Device.simulated`.  The base class does the rest: option parsing and
checking, open/close state, the context manager, stream statistics (rate,
jitter, dropped samples) and the shared host clock.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Iterator, Sequence
from urllib.parse import parse_qsl, unquote, urlsplit

import numpy as np

from capture.clock import HostClock, StreamMonitor, StreamStats
from capture.errors import CaptureError, DeviceStateError, DeviceURLError
from capture.info import Capabilities, DeviceInfo
from capture.samples import SAMPLE_DTYPE, empty_samples

URL_GRAMMAR = "SCHEME:[//LOCATION][/PATH][?OPTION=VALUE[&OPTION=VALUE...]]"

_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"0", "false", "no", "off"}


@dataclass(frozen=True)
class Option:
    """One query-string option of a device scheme.

    Parameters
    ----------
    name : str
        Option name as written in the URL.
    kind : {"int", "float", "bool", "str", "choice", "size"}
        Value type; ``size`` is ``WIDTHxHEIGHT`` in pixels.
    default : object
        Value when the option is absent.
    help : str
        What it does, with units.
    choices : sequence of str, optional
        Allowed values for ``kind="choice"``.
    minimum, maximum : float, optional
        Inclusive bounds for numbers.
    """

    name: str
    kind: str
    default: Any
    help: str
    choices: Sequence[str] = ()
    minimum: float | None = None
    maximum: float | None = None

    def describe(self) -> str:
        """``name=VALUE`` with its default, for error messages and ``perftime devices``."""
        if self.kind == "choice":
            val = "|".join(self.choices)
        elif self.kind == "bool":
            val = "0|1"
        elif self.kind == "size":
            val = "WxH"
        else:
            val = self.kind.upper()
        default = self.default
        if isinstance(default, bool):
            default = int(default)
        elif isinstance(default, tuple):
            default = "x".join(str(v) for v in default)
        return f"{self.name}={val} (default {default}): {self.help}"

    def parse(self, text: str, url: str) -> Any:
        """Convert the URL text of this option; raise :class:`DeviceURLError` naming it."""

        def bad(expected: str) -> DeviceURLError:
            return DeviceURLError(f"{url!r}: option {self.name}={text!r}: expected {expected}")

        if self.kind == "str":
            return text
        if self.kind == "choice":
            if text not in self.choices:
                raise bad("one of " + ", ".join(self.choices))
            return text
        if self.kind == "bool":
            low = text.lower()
            if low in _TRUE:
                return True
            if low in _FALSE:
                return False
            raise bad("0 or 1 (or true/false, yes/no, on/off)")
        if self.kind == "size":
            parts = text.lower().split("x")
            try:
                w, h = (int(p) for p in parts)
            except ValueError:
                raise bad("WIDTHxHEIGHT in pixels, e.g. 800x600") from None
            if w < 1 or h < 1:
                raise bad("positive WIDTHxHEIGHT in pixels, e.g. 800x600")
            return (w, h)
        if self.kind in ("int", "float"):
            try:
                v: float = int(text) if self.kind == "int" else float(text)
            except ValueError:
                raise bad("an integer" if self.kind == "int" else "a number") from None
            if self.kind == "float" and not math.isfinite(v):
                raise bad("a finite number")
            lo, hi = self.minimum, self.maximum
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                rng = f"{'-inf' if lo is None else lo} .. {'inf' if hi is None else hi}"
                raise bad(f"a {self.kind} in {rng}")
            return v
        raise CaptureError(f"Option {self.name}: unknown kind {self.kind!r}")


@dataclass(frozen=True)
class ParsedURL:
    """A device URL split into parts.

    Attributes
    ----------
    url : str
        The URL as given.
    scheme : str
        Lower-case scheme without the colon.
    location : str
        The part after ``//`` up to the next ``/`` (may be empty).
    path : str
        The rest up to ``?``, percent-decoded (may be empty).
    query : list of (str, str)
        Options in order.
    """

    url: str
    scheme: str
    location: str
    path: str
    query: list[tuple[str, str]]


def split_url(url: str) -> ParsedURL:
    """Split a device URL; raise :class:`DeviceURLError` quoting the grammar if it has no scheme."""
    if not isinstance(url, str) or ":" not in url:
        raise DeviceURLError(f"{url!r} is not a device URL; expected {URL_GRAMMAR}, e.g. 'sim://figure8?rate=200'")
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    if not scheme or not url.lower().startswith(scheme + ":"):
        raise DeviceURLError(f"{url!r} has no scheme; expected {URL_GRAMMAR}, e.g. 'sim://figure8?rate=200'")
    if parts.fragment:
        raise DeviceURLError(f"{url!r}: '#' is not part of a device URL; expected {URL_GRAMMAR}")
    try:
        query = parse_qsl(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    except ValueError:
        raise DeviceURLError(f"{url!r}: query {parts.query!r} is not OPTION=VALUE[&OPTION=VALUE...]") from None
    return ParsedURL(url, scheme, unquote(parts.netloc), unquote(parts.path), query)


class Device:
    """Base class of every input device.

    Subclasses set the class attributes and implement the hooks; users get
    devices from :func:`capture.open_device` or by calling the subclass
    with keyword options.

    Parameters
    ----------
    url : str, optional
        The URL the device is opened with (recorded in its info).
    clock : HostClock, optional
        The recording's clock; a new one (origin now) when omitted.
    **options
        Values for the scheme's :attr:`OPTIONS` (already typed).

    Class attributes
    ----------------
    scheme : str
        URL scheme served.
    summary : str
        One line saying what the scheme opens.
    location_help : str
        What ``//LOCATION[/PATH]`` means for this scheme.
    OPTIONS : tuple of Option
        Query-string options.
    """

    scheme: ClassVar[str] = ""
    summary: ClassVar[str] = ""
    location_help: ClassVar[str] = "(none)"
    OPTIONS: ClassVar[tuple[Option, ...]] = ()

    def __init__(self, url: str | None = None, *, clock: HostClock | None = None, **options: Any) -> None:
        known = {o.name: o for o in self.OPTIONS}
        unknown = [k for k in options if k not in known]
        if unknown:
            raise DeviceURLError(
                f"{type(self).__name__}: unknown option(s) {', '.join(unknown)}; {self.scheme}: accepts "
                + (", ".join(known) or "no options")
            )
        self.options: dict[str, Any] = {o.name: o.default for o in self.OPTIONS}
        self.options.update(options)
        self.url = url or f"{self.scheme}:"
        self.clock = clock if clock is not None else HostClock()
        self._is_open = False
        self._info: DeviceInfo | None = None
        self.monitor: StreamMonitor | None = None
        self.ended = False

    # -- construction from a URL -------------------------------------------------
    @classmethod
    def option_text(cls) -> str:
        """The scheme's options, one per line, for messages and listings."""
        if not cls.OPTIONS:
            return "    (no options)"
        return "\n".join("    " + o.describe() for o in cls.OPTIONS)

    @classmethod
    def parse_options(cls, parsed: ParsedURL) -> dict[str, Any]:
        """Typed options from a parsed URL; :class:`DeviceURLError` on unknown, repeated or bad ones."""
        known = {o.name: o for o in cls.OPTIONS}
        out: dict[str, Any] = {}
        for name, text in parsed.query:
            if name not in known:
                raise DeviceURLError(
                    f"{parsed.url!r}: unknown option {name!r} for scheme {cls.scheme}:. A device URL reads "
                    f"{URL_GRAMMAR}; {cls.scheme}: options are:\n" + cls.option_text()
                )
            if name in out:
                raise DeviceURLError(f"{parsed.url!r}: option {name!r} given twice")
            try:
                out[name] = known[name].parse(text, parsed.url)
            except DeviceURLError as exc:
                raise DeviceURLError(
                    f"{exc}\n  {known[name].describe()}\n  a {cls.scheme}: URL reads {cls.scheme}:[//LOCATION][/PATH]"
                    f"?OPTION=VALUE[&OPTION=VALUE...]; location: {cls.location_help}"
                ) from None
        return out

    @classmethod
    def from_url(cls, parsed: ParsedURL, *, clock: HostClock | None = None) -> "Device":
        """Build (not open) a device from a parsed URL.

        Subclasses that use ``LOCATION``/``PATH`` override this, check them
        and pass them to their constructor.  The default accepts none.
        """
        if parsed.location or parsed.path.strip("/"):
            raise DeviceURLError(
                f"{parsed.url!r}: scheme {cls.scheme}: takes no location or path; write '{cls.scheme}:' or "
                f"'{cls.scheme}:?OPTION=VALUE'"
            )
        return cls(parsed.url, clock=clock, **cls.parse_options(parsed))

    @classmethod
    def enumerate(cls) -> list[str]:
        """What this scheme can open right now, as URLs or notes (for ``perftime devices``)."""
        return []

    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """A URL that opens this scheme without hardware, valid inside the ``with`` block.

        Yields None when the scheme has no simulation (the default).  Schemes
        whose simulation needs something running (a pseudo-terminal
        emulator) start it on entry and stop it on exit.
        """
        yield None

    # -- life cycle ------------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._is_open

    @property
    def info(self) -> DeviceInfo:
        """What the stream is: units, ranges, nominal rate (valid once open)."""
        if self._info is None:
            raise DeviceStateError(f"{self.url}: info is known once the device is open; call open() first")
        return self._info

    @property
    def capabilities(self) -> Capabilities:
        """What this stream's samples carry: contact, hover, pressure, tilt, buttons, 3-D (valid once open)."""
        return self._capabilities(self.info)

    def open(self) -> "Device":
        """Open the device; returns ``self``.  Opening an open device is an error."""
        if self._is_open:
            raise DeviceStateError(f"{self.url}: already open")
        self._info = self._open()
        self.monitor = StreamMonitor(self._info.nominal_rate)
        self.ended = False
        self._is_open = True
        return self

    def close(self) -> None:
        """Close the device; closing a closed device does nothing."""
        if self._is_open:
            self._is_open = False
            self._close()

    def __enter__(self) -> "Device":
        if not self._is_open:
            self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "open" if self._is_open else "closed"
        return f"<{type(self).__name__} {self.url!r} {state}>"

    # -- reading -------------------------------------------------------------------
    def read(self) -> np.ndarray:
        """Return the samples that arrived since the last call, without blocking.

        Returns
        -------
        numpy.ndarray
            Shape ``(n,)``, dtype :data:`~capture.samples.SAMPLE_DTYPE`, ``n >= 0``,
            times non-decreasing, in the units of :attr:`info`.  After the
            stream has ended (:attr:`ended`) it returns empty batches.

        Raises
        ------
        DeviceStateError
            The device is not open.
        DeviceDisconnectedError
            The device went away; what was read before stays valid.
        """
        if not self._is_open:
            raise DeviceStateError(f"{self.url}: read() on a closed device; open() it first")
        if self.ended:
            return empty_samples(0)
        batch = self._read()
        if batch.dtype != SAMPLE_DTYPE:
            raise CaptureError(f"{type(self).__name__}._read returned dtype {batch.dtype}, expected SAMPLE_DTYPE")
        if batch.shape[0]:
            assert self.monitor is not None
            self.monitor.update(batch["t"])
        return batch

    @property
    def stats(self) -> StreamStats:
        """Timing statistics of what :meth:`read` has returned (rate, dropped, jitter)."""
        if self.monitor is None:
            raise DeviceStateError(f"{self.url}: no statistics before open()")
        return self.monitor.stats()

    def take_report(self) -> dict[str, Any]:
        """Facts a driver counted over the take (bad packets, reconnects, ...), JSON-ready.

        Stored in the recording's end record by ``perftime record``; empty
        for drivers that count nothing.
        """
        return {}

    # -- hooks -----------------------------------------------------------------------
    def _open(self) -> DeviceInfo:
        """Acquire the transport; return the stream's :class:`DeviceInfo`."""
        raise NotImplementedError

    def _read(self) -> np.ndarray:
        """Return pending samples (never block); set ``self.ended`` when the stream is over."""
        raise NotImplementedError

    def _close(self) -> None:
        """Release the transport."""

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """What the open stream's samples carry; drivers override it with what they know.

        The default trusts :class:`DeviceInfo` alone: pressure, tilt and depth
        as it declares them, and no contact, hover or buttons.
        """
        return Capabilities(pressure=info.has_pressure, tilt=info.has_tilt, three_d=info.dims == 3)



"""``replay:`` — play a recording (native or CSV) back as a device.

URLs::

    replay://take.perf              relative to the current directory
    replay:///abs/path/take.perf    absolute
    replay://take.csv?speed=0.5     half speed (times stretched by 2)

Output times: the recorded times with idle gaps longer than ``max_gap``
seconds shortened to ``max_gap`` (0 keeps them), divided by ``speed``.
With ``realtime=1`` they start at the host clock's time when the device
opens and each sample is handed out once the clock passes its time (its
``t`` is that scheduled time, not the moment :meth:`read` ran).  With
``realtime=0`` samples come as fast as :meth:`read` is called, ``batch``
at a time, at their recorded times (so speed 1 with no gap shortening
reproduces the recording exactly).
"""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from capture.clock import HostClock
from capture.device import Device, Option, ParsedURL
from capture.errors import CaptureError, DeviceNotFoundError, DeviceURLError
from capture.info import Capabilities, DeviceInfo
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID
from replay.errors import ReplayError


def shorten_gaps(t: np.ndarray, max_gap: float) -> np.ndarray:
    """Shorten every interval longer than ``max_gap`` seconds to ``max_gap``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Non-decreasing times (s).
    max_gap : float
        Longest interval kept (s); 0 or less returns ``t`` unchanged.

    Returns
    -------
    numpy.ndarray
        Shape (n,), starting at ``t[0]``, non-decreasing.
    """
    t = np.asarray(t, dtype=np.float64)
    if max_gap <= 0 or t.shape[0] < 2:
        return t.copy()
    dt = np.minimum(np.diff(t), max_gap)
    return np.concatenate([[t[0]], t[0] + np.cumsum(dt)])


class ReplayDevice(Device):
    """Replay a recording as a device.

    Parameters
    ----------
    url : str, optional
        The URL.
    path : path-like
        The recording (native ``.perf`` or ``.csv``).
    clock : HostClock, optional
        The recording's clock.
    **options
        See :attr:`OPTIONS`.
    """

    scheme = "replay"
    summary = "play back a recording (.perf or .csv) in real time or at a chosen speed"
    location_help = "FILE: replay://take.perf (relative) or replay:///absolute/take.perf"
    OPTIONS = (
        Option("speed", "float", 1.0, "playback speed (0.5 = half speed)", minimum=1e-3, maximum=1e3),
        Option("realtime", "bool", True, "pace by the host clock (0: as fast as read() is called)"),
        Option("max_gap", "float", 0.0, "shorten idle gaps longer than this (s); 0 keeps them", minimum=0.0),
        Option("batch", "int", 4096, "most samples per read() when realtime=0", minimum=1),
    )

    def __init__(self, url: str | None = None, *, path: str | Path = "", clock: HostClock | None = None, **options: Any) -> None:
        super().__init__(url, clock=clock, **options)
        if not str(path):
            raise DeviceURLError(f"{self.url!r}: replay needs a file: replay://take.perf or replay:///abs/take.perf")
        self.path = Path(path)

    @classmethod
    def from_url(cls, parsed: ParsedURL, *, clock: HostClock | None = None) -> "ReplayDevice":
        opts = cls.parse_options(parsed)
        path = parsed.location + parsed.path if parsed.location else parsed.path
        return cls(parsed.url, path=path, clock=clock, **opts)

    @classmethod
    def enumerate(cls) -> list[str]:
        found = sorted(Path.cwd().glob("*.perf"))[:20]
        return [f"replay://{p.name}" for p in found]

    def _open(self) -> DeviceInfo:
        from replay.convert import read_any

        if not self.path.exists():
            raise DeviceNotFoundError(f"{self.url!r}: recording {self.path} does not exist")
        try:
            rec = read_any(self.path)
        except ReplayError as exc:
            raise CaptureError(f"{self.url!r}: {exc}") from None
        self.recording = rec
        o = self.options
        s = rec.samples
        t = shorten_gaps(s["t"], o["max_gap"])
        if t.shape[0]:
            base = self.clock.now() if o["realtime"] else t[0]
            t = base + (t - t[0]) / o["speed"]
        self._samples = s.copy()
        self._samples["t"] = t
        self._pos = 0
        try:
            src = DeviceInfo.from_dict(rec.header.get("device", {}))
        except CaptureError:
            src = DeviceInfo(scheme="unknown", name=self.path.name)
        rate = src.nominal_rate * o["speed"] if src.nominal_rate else None
        extra = dict(src.extra)
        extra.update(
            source_device=src.to_dict(),
            source_path=str(self.path),
            source_truncated=rec.problem if rec.truncated else None,
            playback_speed=rec.playback_speed * o["speed"],
            speed=o["speed"],
            max_gap=o["max_gap"],
        )
        return dataclasses.replace(
            src,
            scheme="replay",
            name=f"replay of {src.name} ({self.path.name})",
            url=self.url,
            nominal_rate=rate,
            timestamp_source="schedule",
            extra=extra,
        )

    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """A bundled performance (``recordings/bounce/bounce-performance.csv``), as fast as it is read."""
        import recordings

        path = Path(recordings.__file__).resolve().parent / "bounce" / "bounce-performance.csv"
        yield f"replay://{path}?realtime=0"

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """What the recorded samples show (contact, hover, buttons) and declare (pressure, tilt, depth).

        A replayed take is taken to be in the pixels of the view it was performed against.
        """
        flags, valid = self._samples["flags"], (self._samples["flags"] & FLAG_VALID) != 0
        contact = (flags & FLAG_CONTACT) != 0
        return Capabilities(
            contact=bool(np.any(contact)),
            hover=bool(np.any(valid & ((flags & FLAG_IN_RANGE) != 0) & ~contact)),
            pressure=info.has_pressure, tilt=info.has_tilt,
            buttons=bool(np.any(self._samples["buttons"] != 0)),
            three_d=info.dims == 3, scene_pixels=True,
        )

    @property
    def scheduled_times(self) -> np.ndarray:
        """Output times of every sample (s, shape (n,)), known once open."""
        return self._samples["t"].copy()

    def _read(self) -> np.ndarray:
        o = self.options
        n = self._samples.shape[0]
        if o["realtime"]:
            stop = int(np.searchsorted(self._samples["t"], self.clock.now(), side="right"))
        else:
            stop = min(self._pos + o["batch"], n)
        batch = self._samples[self._pos : stop].copy()
        self._pos = max(stop, self._pos)
        if self._pos >= n:
            self.ended = True
        return batch

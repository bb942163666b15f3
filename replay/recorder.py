"""Record a sample stream to a native recording as it arrives."""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from capture.clock import HostClock
from capture.info import DeviceInfo
from capture.samples import SAMPLE_DTYPE
from replay.errors import ReplayError
from replay.native import RecordingWriter, make_header


class Recorder:
    """Append samples to a native recording, flushing as they arrive.

    Samples handed to :meth:`write` are buffered for at most
    ``flush_interval`` seconds (or ``max_buffer`` samples), then appended
    as one chunk and flushed to the operating system: a recorder killed
    at any moment (SIGKILL, crash) leaves a file that reads up to the last
    flush.  Every ``fsync_interval`` seconds the file is also fsync'ed, so
    a power cut loses at most that much.

    Parameters
    ----------
    path : path-like
        Output ``.perf`` file; refused if it exists unless ``overwrite``.
    info : DeviceInfo
        What produces the samples (goes into the header).
    clock : HostClock, optional
        The recording's clock (its wall-clock origin goes into the header).
    playback_speed : float
        Speed the animation plays at while performing (0.5 = half speed).
    scene, target, view, viewport : JSON values, optional
        What is performed against, when known.
    extra : dict, optional
        More header facts.
    overwrite : bool
        Replace an existing file.
    flush_interval : float
        Most seconds a sample waits in memory before it is on disk (OS).
    fsync_interval : float or None
        Seconds between fsyncs; None never (except on close).
    max_buffer : int
        Most samples buffered before a flush regardless of time.

    Examples
    --------
    >>> with open_device("sim://circle?realtime=0") as dev, Recorder("take.perf", dev.info) as rec:  # doctest: +SKIP
    ...     while not dev.ended:
    ...         rec.write(dev.read())
    """

    def __init__(
        self,
        path: str | os.PathLike,
        info: DeviceInfo,
        *,
        clock: HostClock | None = None,
        playback_speed: float = 1.0,
        scene: Any = None,
        target: Any = None,
        view: Any = None,
        viewport: Any = None,
        extra: dict[str, Any] | None = None,
        overwrite: bool = False,
        flush_interval: float = 0.05,
        fsync_interval: float | None = 1.0,
        max_buffer: int = 65536,
    ) -> None:
        if not flush_interval >= 0:
            raise ReplayError(f"Recorder: flush_interval must be >= 0 seconds, got {flush_interval!r}")
        clock_facts: dict[str, Any] = {"source": "time.monotonic_ns"}
        if clock is not None:
            clock_facts.update(origin_wall=clock.origin_wall, resolution=clock.resolution)
        header = make_header(
            info.to_dict(),
            playback_speed=playback_speed,
            clock=clock_facts,
            scene=scene,
            target=target,
            view=view,
            viewport=viewport,
            extra=extra,
        )
        self.header = header
        self.info = info
        self._writer = RecordingWriter(path, header, overwrite=overwrite)
        self.path = self._writer.path
        self.flush_interval = float(flush_interval)
        self.fsync_interval = fsync_interval
        self.max_buffer = int(max_buffer)
        self._buf = bytearray()
        self._buffered = 0
        self._last_flush = time.monotonic()
        self._last_sync = self._last_flush
        self.samples = 0
        self.last_t = -np.inf

    def write(self, samples: np.ndarray) -> None:
        """Take a batch (shape (n,), dtype SAMPLE_DTYPE, times non-decreasing); flush when due."""
        if self._writer.closed:
            raise ReplayError(f"{self.path}: recorder is closed")
        if samples.dtype != SAMPLE_DTYPE:
            raise ReplayError(f"Recorder.write: expected dtype SAMPLE_DTYPE, got {samples.dtype}")
        n = samples.shape[0]
        if n:
            t = samples["t"]
            if t[0] < self.last_t or (n > 1 and np.any(t[1:] < t[:-1])):
                raise ReplayError(f"{self.path}: sample times go backwards (a device bug); refusing to record them")
            self.last_t = float(t[-1])
            self._buf += samples.tobytes()
            self._buffered += n
            self.samples += n
        now = time.monotonic()
        if self._buffered >= self.max_buffer or (self._buffered and now - self._last_flush >= self.flush_interval):
            self.flush()
        if self.fsync_interval is not None and now - self._last_sync >= self.fsync_interval:
            self._writer.sync()
            self._last_sync = now

    def flush(self) -> None:
        """Append buffered samples as one chunk and flush it to the OS."""
        if self._buffered:
            self._writer.append_packed(bytes(self._buf), self._buffered)
            self._buf.clear()
            self._buffered = 0
        self._last_flush = time.monotonic()

    def note(self, event: str, **facts: Any) -> None:
        """Flush, then append a note (``event`` text plus JSON facts) at the current point of the take."""
        self.flush()
        self._writer.append_note({"event": event, **facts})

    def close(self, **summary: Any) -> None:
        """Flush, write the end record with ``summary`` facts, fsync and close (idempotent)."""
        if self._writer.closed:
            return
        self.flush()
        self._writer.close(summary)

    @property
    def flushed(self) -> int:
        """Samples handed to the operating system so far (they survive the process being killed)."""
        return self._writer.samples_written

    @property
    def closed(self) -> bool:
        """True once closed."""
        return self._writer.closed

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        if exc_type is None:
            self.close(reason="closed")
        else:
            self.close(reason=f"error: {getattr(exc_type, '__name__', exc_type)}: {exc}")

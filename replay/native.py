"""The native recording format (``.perf``), version 1.

A recording is self-describing, append-only and versioned; the full
description is in ``docs/recording-format.md``.  In short::

    preamble  8 bytes  magic b"\\x89PERFTM\\n"
              u16      format version (1)
              u16      reserved (0)
              u32      header length H
    header    H bytes  UTF-8 JSON object (device info, sample layout, ...)
              u32      CRC-32 of the header bytes
    chunks    repeated until end of file:
              4 bytes  tag: b"SMPL" samples, b"NOTE" a JSON note, b"END " the end record
              u32      payload length P
              P bytes  payload
              u32      CRC-32 of tag + length + payload

All integers little-endian.  ``SMPL`` payloads are packed records in the
layout the header's ``sample_fields`` names (the :data:`SAMPLE_DTYPE`
fields when written by this version).  A writer appends one chunk per flush
and a clean close appends ``END ``; a file without ``END `` was cut off,
and reads up to its last complete chunk (and the whole samples of a sample
chunk cut short).  Unknown chunk tags are skipped.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from capture.samples import SAMPLE_DTYPE, empty_samples
from replay.errors import ReplayError

MAGIC = b"\x89PERFTM\n"
VERSION = 1
FORMAT_NAME = "perftime-recording"
_PREAMBLE = struct.Struct("<HHI")
_CHUNK_HEAD = struct.Struct("<4sI")
_U32 = struct.Struct("<I")
TAG_SAMPLES = b"SMPL"
TAG_NOTE = b"NOTE"
TAG_END = b"END "
MAX_CHUNK = 1 << 30  #: a chunk longer than this is damage, not data
MAX_HEADER = 1 << 24


def sample_fields(dtype: np.dtype = SAMPLE_DTYPE) -> list[list[str]]:
    """The header's description of a sample layout: ``[[name, numpy type string], ...]``."""
    return [[name, dtype.fields[name][0].str] for name in dtype.names]


def is_native(path: str | os.PathLike) -> bool:
    """True if the file starts with the recording magic (False if unreadable or shorter)."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def _writer_version() -> str:
    from importlib import metadata

    try:
        return metadata.version("perftime")
    except metadata.PackageNotFoundError:
        return "unknown"


def make_header(
    device: dict[str, Any],
    *,
    playback_speed: float = 1.0,
    clock: dict[str, Any] | None = None,
    scene: Any = None,
    target: Any = None,
    view: Any = None,
    viewport: Any = None,
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Build a version-1 header.

    Parameters
    ----------
    device : dict
        :meth:`capture.info.DeviceInfo.to_dict` of the source.
    playback_speed : float
        Speed the animation played at while performing (0.5 = half speed);
        readers multiply times by it to get animation time.
    clock : dict, optional
        Facts about the time origin (``origin_wall``, ``resolution``).
    scene, target, view, viewport : JSON values, optional
        What was performed against, when performed in the studio.
    extra : dict, optional
        Anything else (JSON).
    """
    if not (isinstance(playback_speed, (int, float)) and 0 < playback_speed < float("inf")):
        raise ReplayError(f"playback_speed: expected a positive number, got {playback_speed!r}")
    h: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": VERSION,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="milliseconds"),
        "writer": f"perftime {_writer_version()}",
        "sample_fields": sample_fields(),
        "device": device,
        "playback_speed": float(playback_speed),
        "clock": clock or {},
    }
    for key, val in (("scene", scene), ("target", target), ("view", view), ("viewport", viewport)):
        if val is not None:
            h[key] = val
    if extra:
        h["extra"] = extra
    return h


def encode_preamble(header: dict[str, Any]) -> bytes:
    """Magic, version, header JSON and its CRC, as bytes."""
    try:
        body = json.dumps(header, allow_nan=False, sort_keys=True, separators=(",", ":")).encode("utf-8")
    except (TypeError, ValueError) as exc:
        raise ReplayError(f"recording header is not JSON-serialisable (finite numbers, strings, lists, dicts): {exc}") from None
    if len(body) > MAX_HEADER:
        raise ReplayError(f"recording header is {len(body)} bytes; at most {MAX_HEADER} allowed")
    return MAGIC + _PREAMBLE.pack(VERSION, 0, len(body)) + body + _U32.pack(zlib.crc32(body))


def encode_chunk(tag: bytes, payload: bytes) -> bytes:
    """One chunk: tag, length, payload and CRC-32 of the three."""
    head = _CHUNK_HEAD.pack(tag, len(payload))
    return head + payload + _U32.pack(zlib.crc32(payload, zlib.crc32(head)))


def encode_samples(samples: np.ndarray) -> bytes:
    """A ``SMPL`` chunk holding ``samples`` (dtype SAMPLE_DTYPE)."""
    s = np.ascontiguousarray(samples)
    if s.dtype != SAMPLE_DTYPE:
        raise ReplayError(f"samples: expected dtype SAMPLE_DTYPE, got {s.dtype}")
    return encode_chunk(TAG_SAMPLES, s.tobytes())


def encode_json_chunk(tag: bytes, obj: dict[str, Any]) -> bytes:
    """A ``NOTE`` or ``END `` chunk holding a JSON object."""
    return encode_chunk(tag, json.dumps(obj, allow_nan=False, sort_keys=True, default=str).encode("utf-8"))


@dataclass
class Recording:
    """A recording read back.

    Attributes
    ----------
    path : str
        The file.
    header : dict
        The header (``device``, ``playback_speed``, ``sample_fields``...).
    samples : numpy.ndarray
        Shape ``(n,)``, dtype SAMPLE_DTYPE, times as recorded (not scaled
        by the playback speed).
    complete : bool
        The file ends with an end record (the recorder closed it).
    truncated : bool
        The file was cut off or damaged at its tail; :attr:`samples` holds
        everything up to the last complete, intact chunk.
    problem : str or None
        What was wrong with the tail, for the user.
    notes : list of dict
        ``NOTE`` chunks in order.
    end : dict or None
        The end record's summary.
    """

    path: str
    header: dict[str, Any]
    samples: np.ndarray
    complete: bool
    truncated: bool
    problem: str | None = None
    notes: list[dict[str, Any]] = field(default_factory=list)
    end: dict[str, Any] | None = None

    @property
    def playback_speed(self) -> float:
        """Animation speed during the performance (1.0 if the header has none)."""
        return float(self.header.get("playback_speed", 1.0))


def _record_dtype(fields: Any, where: str) -> np.dtype:
    if not isinstance(fields, list) or not fields:
        raise ReplayError(f"{where}: header 'sample_fields' missing or empty; expected [[name, type], ...]")
    try:
        dt = np.dtype([(str(n), str(t)) for n, t in fields])
    except (TypeError, ValueError) as exc:
        raise ReplayError(f"{where}: header 'sample_fields' is not a valid record layout: {exc}") from None
    if "t" not in dt.names:
        raise ReplayError(f"{where}: header 'sample_fields' has no 't' field")
    if dt.itemsize == 0:
        raise ReplayError(f"{where}: header 'sample_fields' describes empty records")
    return dt


def _to_sample_dtype(rec: np.ndarray) -> np.ndarray:
    if rec.dtype == SAMPLE_DTYPE:
        return rec.copy()
    out = empty_samples(rec.shape[0])
    for name in rec.dtype.names:
        if name in SAMPLE_DTYPE.names:
            out[name] = rec[name]
    return out


def parse_preamble(data: bytes, where: str) -> tuple[dict[str, Any], int]:
    """Check magic, version and header; return ``(header, offset of the first chunk)``."""
    if len(data) == 0:
        raise ReplayError(f"{where}: empty file; expected a perftime recording (or a .csv performance)")
    if not data.startswith(MAGIC[: min(len(data), len(MAGIC))]) or len(data) < len(MAGIC):
        if data.startswith(MAGIC[: len(data)]):
            raise ReplayError(f"{where}: cut off inside its preamble ({len(data)} bytes); no samples to read")
        raise ReplayError(
            f"{where}: not a perftime recording (starts with {data[:8]!r}, expected {MAGIC!r}); "
            "for a CSV performance use a .csv name"
        )
    pre_end = len(MAGIC) + _PREAMBLE.size
    if len(data) < pre_end:
        raise ReplayError(f"{where}: cut off inside its preamble ({len(data)} bytes); no samples to read")
    version, _reserved, hlen = _PREAMBLE.unpack_from(data, len(MAGIC))
    if version > VERSION:
        raise ReplayError(
            f"{where}: recording format version {version} is newer than this perftime reads (up to {VERSION}); "
            "upgrade perftime to read it"
        )
    if version < 1:
        raise ReplayError(f"{where}: recording format version {version} is invalid; expected 1..{VERSION}")
    if hlen > MAX_HEADER:
        raise ReplayError(f"{where}: corrupt: header length {hlen} exceeds {MAX_HEADER} bytes")
    body_end = pre_end + hlen
    if len(data) < body_end + _U32.size:
        raise ReplayError(f"{where}: cut off inside its header ({len(data)} of {body_end + 4} bytes); no samples to read")
    body = data[pre_end:body_end]
    (crc,) = _U32.unpack_from(data, body_end)
    if zlib.crc32(body) != crc:
        raise ReplayError(f"{where}: corrupt: the header fails its checksum; the file was damaged")
    try:
        header = json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReplayError(f"{where}: corrupt: the header is not UTF-8 JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise ReplayError(f"{where}: header does not declare format {FORMAT_NAME!r}")
    if "device" not in header or not isinstance(header["device"], dict):
        raise ReplayError(f"{where}: header lacks the 'device' description")
    return header, body_end + _U32.size


def read_recording(path: str | os.PathLike) -> Recording:
    """Read a native recording, tolerating a cut-off or damaged tail.

    Parameters
    ----------
    path : path-like
        The ``.perf`` file.

    Returns
    -------
    Recording
        Samples up to the last complete chunk, and the whole samples of a
        sample chunk the file was cut inside; ``truncated``/``problem``
        say if and how the file was cut.

    Raises
    ------
    ReplayError
        Missing, empty, not a recording, future version, or a header that
        is cut off or corrupt (nothing recoverable).
    """
    p = Path(path)
    where = str(p)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise ReplayError(f"{where}: no such recording") from None
    except IsADirectoryError:
        raise ReplayError(f"{where}: is a directory; expected a recording file") from None
    except OSError as exc:
        raise ReplayError(f"{where}: cannot read ({exc})") from None
    header, pos = parse_preamble(data, where)
    rdt = _record_dtype(header.get("sample_fields"), where)
    parts: list[np.ndarray] = []
    notes: list[dict[str, Any]] = []
    end: dict[str, Any] | None = None
    problem: str | None = None
    n = len(data)
    count = 0
    while pos < n:
        if end is not None:
            problem = f"{n - pos} byte(s) after the end record ignored"
            break
        if n - pos < _CHUNK_HEAD.size:
            problem = f"cut off inside a chunk header at byte {pos} ({n - pos} stray bytes)"
            break
        tag, plen = _CHUNK_HEAD.unpack_from(data, pos)
        if plen > MAX_CHUNK:
            problem = f"damaged chunk at byte {pos} (length {plen}); {n - pos} bytes from there ignored"
            break
        stop = pos + _CHUNK_HEAD.size + plen
        if stop + _U32.size > n:
            problem = f"cut off inside a chunk at byte {pos} ({n - pos} of {stop + 4 - pos} bytes)"
            if tag == TAG_SAMPLES:
                # a cut, not damage: the whole records before the cut are what was written
                avail = min(n, stop) - (pos + _CHUNK_HEAD.size)
                k = avail // rdt.itemsize
                if k > 0:
                    rec = np.frombuffer(data, dtype=rdt, count=k, offset=pos + _CHUNK_HEAD.size)
                    parts.append(_to_sample_dtype(rec))
                    count += k
                    problem += f"; kept its {k} whole sample(s), which no checksum covers"
            break
        payload = data[pos + _CHUNK_HEAD.size : stop]
        (crc,) = _U32.unpack_from(data, stop)
        if zlib.crc32(payload, zlib.crc32(data[pos : pos + _CHUNK_HEAD.size])) != crc:
            problem = f"chunk at byte {pos} fails its checksum; {n - pos} bytes from there ignored"
            break
        if tag == TAG_SAMPLES:
            if plen % rdt.itemsize:
                problem = f"sample chunk at byte {pos} holds {plen} bytes, not a multiple of {rdt.itemsize}"
                break
            rec = np.frombuffer(payload, dtype=rdt)
            parts.append(_to_sample_dtype(rec))
            count += rec.shape[0]
        elif tag in (TAG_NOTE, TAG_END):
            try:
                obj = json.loads(payload.decode("utf-8"))
            except (UnicodeDecodeError, json.JSONDecodeError):
                problem = f"{tag.decode().strip()} chunk at byte {pos} is not JSON"
                break
            if tag == TAG_NOTE:
                notes.append(obj)
            else:
                end = obj if isinstance(obj, dict) else {"value": obj}
        pos = stop + _U32.size
    samples = np.concatenate(parts) if parts else empty_samples(0)
    complete = end is not None
    truncated = not complete
    if not complete and problem is None:
        problem = f"no end record: the recording was cut off (crash, kill or pulled plug) after {count} sample(s)"
    elif not complete:
        problem = f"{problem}; read {count} sample(s) before it"
    return Recording(where, header, samples, complete, truncated, problem, notes, end)


def write_recording(
    path: str | os.PathLike,
    samples: np.ndarray,
    header: dict[str, Any],
    *,
    overwrite: bool = False,
    end: dict[str, Any] | None = None,
) -> None:
    """Write a complete recording atomically (temporary file + rename).

    Parameters
    ----------
    path : path-like
        Output; refused if it exists unless ``overwrite``.
    samples : numpy.ndarray
        Shape ``(n,)``, dtype SAMPLE_DTYPE.
    header : dict
        From :func:`make_header`.
    end : dict, optional
        Summary for the end record (sample count added).
    """
    from atomicio import write_atomic

    p = Path(path)
    if p.exists() and not overwrite:
        raise ReplayError(f"{p}: exists; refusing to overwrite (choose another name or pass --force)")
    s = np.asarray(samples)
    summary = dict(end or {})
    summary["samples"] = int(s.shape[0])
    data = encode_preamble(header)
    step = 1 << 16
    for i in range(0, s.shape[0], step):
        data += encode_samples(s[i : i + step])
    data += encode_json_chunk(TAG_END, summary)
    try:
        write_atomic(p, data, overwrite=overwrite)
    except FileExistsError:  # appeared while the samples were being encoded
        raise ReplayError(f"{p}: exists; refusing to overwrite (choose another name or pass --force)") from None


class RecordingWriter:
    """Append-only writer of a native recording (used by :class:`replay.recorder.Recorder`).

    The preamble is written, flushed and fsync'ed when the writer is made;
    each :meth:`append_samples` writes one chunk and flushes it to the
    operating system, so a killed process leaves every appended chunk
    readable.

    Parameters
    ----------
    path : path-like
        Output file; refused if it exists unless ``overwrite``.
    header : dict
        From :func:`make_header`.
    overwrite : bool
        Replace an existing file.
    """

    def __init__(self, path: str | os.PathLike, header: dict[str, Any], *, overwrite: bool = False) -> None:
        self.path = Path(path)
        preamble = encode_preamble(header)
        try:
            self._fh: BinaryIO | None = open(self.path, "wb" if overwrite else "xb")
        except FileExistsError:
            raise ReplayError(f"{self.path}: exists; refusing to overwrite (choose another name or pass --force)") from None
        except OSError as exc:
            raise ReplayError(f"{self.path}: cannot create recording ({exc})") from None
        self._fh.write(preamble)
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.samples_written = 0
        self.bytes_written = len(preamble)

    def _write(self, data: bytes) -> None:
        if self._fh is None:
            raise ReplayError(f"{self.path}: recording already closed")
        self._fh.write(data)
        self._fh.flush()
        self.bytes_written += len(data)

    def append_samples(self, samples: np.ndarray) -> None:
        """Append one chunk of samples (dtype SAMPLE_DTYPE) and flush it."""
        if samples.shape[0]:
            self._write(encode_samples(samples))
            self.samples_written += int(samples.shape[0])

    def append_packed(self, payload: bytes, n: int) -> None:
        """Append one chunk of ``n`` samples already packed as SAMPLE_DTYPE bytes, and flush it."""
        if n:
            self._write(encode_chunk(TAG_SAMPLES, payload))
            self.samples_written += int(n)

    def append_note(self, note: dict[str, Any]) -> None:
        """Append a JSON note (e.g. ``{"t": 12.5, "event": "device disconnected"}``)."""
        self._write(encode_json_chunk(TAG_NOTE, note))

    def sync(self) -> None:
        """fsync: make what was written survive a power cut, not only a crash."""
        if self._fh is not None:
            os.fsync(self._fh.fileno())

    def close(self, summary: dict[str, Any] | None = None) -> None:
        """Write the end record, fsync and close (idempotent)."""
        if self._fh is None:
            return
        end = dict(summary or {})
        end["samples"] = self.samples_written
        self._write(encode_json_chunk(TAG_END, end))
        os.fsync(self._fh.fileno())
        self._fh.close()
        self._fh = None

    def abandon(self) -> None:
        """Close without an end record (the file reads as cut off)."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    @property
    def closed(self) -> bool:
        """True once closed."""
        return self._fh is None

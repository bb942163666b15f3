"""``sim:`` — simulated strokes, deterministic from a seed.

URLs::

    sim://SHAPE[?OPTION=VALUE&...]          a built-in shape (see SHAPES)
    sim:///path/to/path.csv[?OPTION=...]    a path from a CSV file with columns x,y[,z]

and :meth:`SimDevice.from_path` for a path array (e.g. a scene's projected
motion path handed over by the front end).

The simulated pen travels along the path, arc-length parametrised, once per
``period`` seconds (closed shapes go round again, open paths go back and
forth), with a timing profile (``constant`` speed, ``ease`` in/out, or a
smooth ``random`` speed), sampled at ``rate`` Hz with optional interval
jitter, position noise, dropouts (bursts of lost samples) and pen lifts.
Every random draw comes from one generator seeded by ``seed`` and is drawn
in fixed-size chunks, so the stream does not depend on when or how often
:meth:`read` is called.

With ``devclock=1`` the simulation goes down to the wire: each sample is
stamped by a simulated device clock (``offset`` s, ``drift`` ppm, ``tick``
s resolution) and *arrives* at the host late by a floor plus an
exponential spread (``latency``) and the odd long stall (``stalls``); the
device maps device time onto host time with a
:class:`~capture.clock.ClockMapping`, as a real driver with a device clock
does.  :attr:`SimDevice.truth` keeps the true times for tests.

With ``performer=careful``, ``sloppy`` or ``mouse`` the path is traced once
by the human performer model (:mod:`capture.performer`): a reaction lag at
the start, the two-thirds power law, minimum-jerk starts and stops, dwells
and hooks at cusps and reversals, tempo drift, hesitations, tremor and a
lateral wobble, at about ``period`` seconds for the whole path, then a rest
on the last point; the stream ends with the take (which outlasts ``period``
by its lag, dwells and rest), or at ``duration`` if one is given and comes
first.  ``profile`` and ``jitter`` are the performer's then (its own
sample-time jitter); ``noise``, dropouts, pen lifts and ``devclock`` apply as
usual.  ``mouse`` is a careful hand on a mouse: whole path units (pixels for
the built-in shapes), a sample only when they change, so a still pen sends
nothing.  :attr:`SimDevice.performed` holds the
:class:`~capture.performer.PerformedTake` with its truth.

Pacing: ``realtime=1`` releases samples when the host clock passes their
time (arrival time with ``devclock``); ``realtime=0`` hands them out as fast
as :meth:`read` is called, ``batch`` at a time, with times from 0.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from capture.clock import ClockMapping, HostClock
from capture.device import Device, Option, ParsedURL
from capture.errors import CaptureError, DeviceNotFoundError, DeviceURLError
from capture.info import UNITS, Capabilities, DeviceInfo
from capture.samples import FLAG_CONTACT, FLAG_IN_RANGE, FLAG_VALID, SAMPLE_DTYPE

CHUNK = 4096  #: samples drawn per generator step (fixed: part of the determinism)

#: built-in shapes: name -> (closed?, dims)
SHAPES: dict[str, tuple[bool, int]] = {
    "line": (False, 2),
    "circle": (True, 2),
    "figure8": (True, 2),
    "wave": (False, 2),
    "spiral": (False, 2),
    "square": (True, 2),
    "helix": (False, 3),
}

PROFILES = ("constant", "ease", "random")
PENS = ("down", "hover", "updown")
PERFORMERS = ("off", "careful", "sloppy", "mouse")


def shape_points(shape: str, n: int = 2049) -> np.ndarray:
    """Dense polyline of a built-in shape in the unit box ``[-1, 1]``, y up.

    Parameters
    ----------
    shape : str
        One of :data:`SHAPES`.
    n : int
        Points.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 2)`` or ``(n, 3)`` (``helix``).
    """
    s = np.linspace(0.0, 1.0, n)
    w = 2 * np.pi * s
    if shape == "line":
        return np.column_stack([2 * s - 1, 0.5 * (2 * s - 1)])
    if shape == "circle":
        return np.column_stack([np.cos(w), np.sin(w)])
    if shape == "figure8":
        return np.column_stack([np.sin(w), 0.5 * np.sin(2 * w)])
    if shape == "wave":
        return np.column_stack([2 * s - 1, 0.5 * np.sin(3 * w)])
    if shape == "spiral":
        r = 0.15 + 0.85 * s
        return np.column_stack([r * np.cos(3 * w), r * np.sin(3 * w)])
    if shape == "square":
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [-1, -1]], dtype=float)
        u = s * 4
        k = np.minimum(u.astype(int), 3)
        f = (u - k)[:, None]
        return corners[k] * (1 - f) + corners[k + 1] * f
    if shape == "helix":
        return np.column_stack([np.cos(2 * w), np.sin(2 * w), 2 * s - 1])
    raise DeviceURLError(f"unknown sim shape {shape!r}; expected one of {', '.join(SHAPES)} or a CSV path")


def read_path_csv(path: str | os.PathLike) -> np.ndarray:
    """Read a path polyline from a CSV with a header naming ``x``, ``y`` and optionally ``z``.

    Returns
    -------
    numpy.ndarray
        Shape ``(n, 2)`` or ``(n, 3)``, ``n >= 2``, in the file's units.

    Raises
    ------
    DeviceNotFoundError
        The file is missing.
    DeviceURLError
        Missing columns, text in a number field, fewer than two points.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise DeviceNotFoundError(f"sim: path file {p} does not exist; expected a CSV with columns x,y[,z]") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DeviceNotFoundError(f"sim: cannot read path file {p} ({exc})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise DeviceURLError(f"sim: path file {p} is empty; expected a header 'x,y[,z]' and points")
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    header = [h.strip().lower() for h in rows[0]]
    if "x" not in header or "y" not in header:
        raise DeviceURLError(f"sim: path file {p}: header {','.join(header)!r} lacks x and y; expected 'x,y[,z]'")
    names = ["x", "y"] + (["z"] if "z" in header else [])
    idx = [header.index(n) for n in names]
    pts = []
    for lineno, row in enumerate(rows[1:], start=2):
        try:
            pts.append([float(row[i]) for i in idx])
        except (ValueError, IndexError):
            raise DeviceURLError(f"sim: path file {p}: data line {lineno} ({','.join(row)!r}): expected numbers in {','.join(names)}") from None
    arr = np.asarray(pts, dtype=np.float64).reshape(-1, len(names))
    if arr.shape[0] < 2 or not np.all(np.isfinite(arr)):
        raise DeviceURLError(f"sim: path file {p}: expected at least 2 points of finite numbers, got {arr.shape[0]}")
    return arr


class SimDevice(Device):
    """Simulated pen/mouse strokes (see the module docstring).

    Parameters
    ----------
    url : str, optional
        The URL (recorded in :attr:`info`).
    shape : str
        A :data:`SHAPES` name, ignored when ``path`` is given.
    path : array_like, shape (m, 2) or (m, 3), optional
        Polyline to follow, in ``units``; used as given (no scaling).
    path_name : str, optional
        Name of the path's source, for :attr:`info`.
    clock : HostClock, optional
        The recording's clock.
    **options
        See :attr:`OPTIONS`.
    """

    scheme = "sim"
    summary = "simulated strokes along a shape or path, deterministic from a seed"
    location_help = f"SHAPE (one of {', '.join(SHAPES)}) as sim://SHAPE, or a CSV path x,y[,z] as sim:///path/file.csv"
    OPTIONS = (
        Option("rate", "float", 200.0, "samples per second (Hz)", minimum=0.1, maximum=1e6),
        Option("period", "float", 2.0, "seconds per traversal of the path", minimum=1e-3),
        Option("duration", "float", 2.0, "seconds of stream, 0 = endless (with performer: the whole take unless given)",
               minimum=0.0),
        Option("profile", "choice", "constant", "speed along the path", choices=PROFILES),
        Option("seed", "int", 0, "random seed (same seed, same stream)", minimum=0),
        Option("jitter", "float", 0.0, "std of the sample interval, as a fraction of it", minimum=0.0, maximum=10.0),
        Option("noise", "float", 0.0, "std of position noise, in units", minimum=0.0),
        Option("dropout", "float", 0.0, "fraction of samples lost", minimum=0.0, maximum=0.9),
        Option("burst", "float", 1.0, "mean length of a run of lost samples", minimum=1.0),
        Option("pen", "choice", "down", "down: always in contact; hover: never; updown: lift for the last 20% of each traversal", choices=PENS),
        Option("pressure", "bool", True, "report pressure (0..1) while in contact"),
        Option("size", "float", 400.0, "width of a built-in shape, in units", minimum=1e-9),
        Option("cx", "float", 400.0, "centre x of a built-in shape, in units"),
        Option("cy", "float", 300.0, "centre y of a built-in shape (y grows down), in units"),
        Option("units", "choice", "pixels", "units of x, y, z", choices=UNITS),
        Option("realtime", "bool", True, "pace samples by the host clock (0: as fast as read() is called)"),
        Option("batch", "int", 4096, "most samples per read() when realtime=0", minimum=1),
        Option("devclock", "bool", False, "simulate a device clock and late arrival, mapped back by a ClockMapping"),
        Option("offset", "float", 1000.0, "devclock: host time minus device time at the start (s)"),
        Option("drift", "float", 0.0, "devclock: device clock rate error (ppm)", minimum=-1e5, maximum=1e5),
        Option("tick", "float", 0.0, "devclock: device clock resolution (s), 0 = exact", minimum=0.0),
        Option("latency", "float", 0.002, "devclock: mean arrival delay beyond a 1 ms floor (s)", minimum=0.0),
        Option("stalls", "float", 0.0, "devclock: fraction of samples delayed 20-80 ms", minimum=0.0, maximum=1.0),
        Option("performer", "choice", "off",
               "trace the path once as a person would (capture.performer): off, careful, sloppy or mouse",
               choices=PERFORMERS),
    )

    def __init__(
        self,
        url: str | None = None,
        *,
        shape: str = "figure8",
        path: np.ndarray | None = None,
        path_name: str | None = None,
        clock: HostClock | None = None,
        **options: Any,
    ) -> None:
        super().__init__(url, clock=clock, **options)
        o = self.options
        for opt in self.OPTIONS:  # options passed as keywords get the URL checks too
            v = o[opt.name]
            if opt.kind in ("int", "float") and (
                not isinstance(v, (int, float)) or (opt.minimum is not None and v < opt.minimum) or (opt.maximum is not None and v > opt.maximum)
            ):
                raise DeviceURLError(f"SimDevice: option {opt.name}={v!r}: expected {opt.describe()}")
            if opt.kind == "choice" and v not in opt.choices:
                raise DeviceURLError(f"SimDevice: option {opt.name}={v!r}: expected one of {', '.join(opt.choices)}")
        if path is not None:
            pts = np.asarray(path, dtype=np.float64)
            if pts.ndim != 2 or pts.shape[1] not in (2, 3) or pts.shape[0] < 2:
                raise DeviceURLError(f"SimDevice: path must have shape (n, 2) or (n, 3) with n >= 2, got {pts.shape}")
            if not np.all(np.isfinite(pts)):
                raise DeviceURLError("SimDevice: path holds NaN or infinite values")
            self.closed_path = bool(np.allclose(pts[0], pts[-1]))
            self.shape = path_name or "path"
        else:
            if shape not in SHAPES:
                raise DeviceURLError(
                    f"{self.url!r}: unknown sim shape {shape!r}; expected one of {', '.join(SHAPES)}, "
                    "or sim:///path/to/file.csv for a path (a sim: URL reads sim://SHAPE?OPTION=VALUE&...)"
                )
            unit = shape_points(shape)
            half = o["size"] / 2.0
            pts = unit * half
            pts[:, 0] += o["cx"]
            pts[:, 1] = o["cy"] - pts[:, 1]
            self.closed_path = SHAPES[shape][0]
            self.shape = shape
        self.points = pts
        self.dims = pts.shape[1]
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        if arc[-1] <= 0:
            raise DeviceURLError("SimDevice: path has zero length (all points equal)")
        self._arc = arc / arc[-1]
        self.truth: dict[str, list[np.ndarray]] = {"t": [], "arrival": [], "device_t": []}
        self.dropped_truth = 0
        self.performed = None
        if o["performer"] != "off":
            from capture.performer import perform, preset

            if "duration" not in options:  # (the take itself, not its first 2 s: it outlasts ``period``)
                o["duration"] = 0.0

            #: the human performer's take (capture.performer.PerformedTake), times from 0
            self.performed = perform(pts, np.array([0, pts.shape[0] - 1]), np.array([0.0, o["period"]]),
                                     preset(o["performer"]), seed=o["seed"], rate=o["rate"])

    @classmethod
    def from_url(cls, parsed: ParsedURL, *, clock: HostClock | None = None) -> "SimDevice":
        opts = cls.parse_options(parsed)
        if parsed.location:
            if parsed.path.strip("/"):
                raise DeviceURLError(
                    f"{parsed.url!r}: sim://{parsed.location} takes no path after the shape; "
                    "for a CSV path write sim:///absolute/path.csv (three slashes)"
                )
            return cls(parsed.url, shape=parsed.location.lower(), clock=clock, **opts)
        if parsed.path.strip("/"):
            pts = read_path_csv(parsed.path)
            return cls(parsed.url, path=pts, path_name=parsed.path, clock=clock, **opts)
        return cls(parsed.url, clock=clock, **opts)

    @classmethod
    def from_path(cls, path: np.ndarray, *, clock: HostClock | None = None, name: str = "path", **options: Any) -> "SimDevice":
        """A sim device following a path array of shape (n, 2) or (n, 3), in ``units``."""
        return cls(f"sim:(array {name})", path=path, path_name=name, clock=clock, **options)

    @classmethod
    def enumerate(cls) -> list[str]:
        return [f"sim://{s}" for s in SHAPES] + ["sim:///path/to/path.csv"]

    @classmethod
    @contextlib.contextmanager
    def simulated(cls) -> Iterator[str | None]:
        """A built-in shape, as fast as it is read (the whole scheme is a simulation)."""
        yield "sim://figure8?realtime=0"

    def _capabilities(self, info: DeviceInfo) -> Capabilities:
        """Contact unless ``pen=hover`` (lifted in part of each traversal with ``updown``); its points are the path's pixels."""
        pen = self.options["pen"]
        return Capabilities(contact=pen != "hover", hover=pen != "down", pressure=info.has_pressure,
                            three_d=info.dims == 3, scene_pixels=True)

    # -- stream -------------------------------------------------------------------
    def _open(self) -> DeviceInfo:
        o = self.options
        self._rng = np.random.default_rng(o["seed"])
        speed_rng = np.random.default_rng([o["seed"], 1])
        grid = np.linspace(0.0, 1.0, 257)
        knots = np.exp(0.6 * speed_rng.standard_normal(12))
        speed = np.interp(grid, np.linspace(0, 1, 12), knots)
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]))])
        self._random_profile = (grid, cum / cum[-1])
        self._next_index = 0
        self._t_last = 0.0
        self._arrival_last = -math.inf
        self._drop_left = 0
        self._pending = np.empty(0, dtype=SAMPLE_DTYPE)
        self._pending_arrival = np.empty(0)
        self._exhausted = False
        self._t0 = self.clock.now() if o["realtime"] else 0.0
        self._mapping = ClockMapping() if o["devclock"] else None
        self._last_mapped = -np.inf
        self.truth = {"t": [], "arrival": [], "device_t": []}
        self.dropped_truth = 0
        traced = self.points if self.performed is None else np.vstack([self.points, self.performed.xy])
        lo = traced.min(axis=0) - 4 * o["noise"]
        hi = traced.max(axis=0) + 4 * o["noise"]
        ranges: dict[str, tuple[float, float]] = {"x": (float(lo[0]), float(hi[0])), "y": (float(lo[1]), float(hi[1]))}
        if self.dims == 3:
            ranges["z"] = (float(lo[2]), float(hi[2]))
        if o["pressure"]:
            ranges["pressure"] = (0.0, 1.0)
        return DeviceInfo(
            scheme="sim",
            name=f"simulated {self.shape}",
            url=self.url,
            units=o["units"],
            dims=self.dims,
            ranges=ranges,
            nominal_rate=float(o["rate"]),
            timestamp_resolution=(o["tick"] or None) if o["devclock"] else 1e-9,
            timestamp_source="device" if o["devclock"] else "schedule",
            has_pressure=bool(o["pressure"]),
            has_device_clock=bool(o["devclock"]),
            extra={
                "shape": self.shape,
                "closed": self.closed_path,
                "seed": o["seed"],
                "profile": o["profile"],
                "period": o["period"],
                "duration": o["duration"],
                "realtime": bool(o["realtime"]),
                "performer": o["performer"],
            },
        )

    def _progress(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Arc-length fraction along the path and phase within the traversal, for stream times ``tau`` (s)."""
        u = tau / self.options["period"]
        k = np.floor(u)
        f = u - k
        if not self.closed_path:
            f = np.where(k.astype(np.int64) % 2 == 1, 1.0 - f, f)
        prof = self.options["profile"]
        if prof == "ease":
            s = 0.5 - 0.5 * np.cos(np.pi * f)
        elif prof == "random":
            s = np.interp(f, *self._random_profile)
        else:
            s = f
        return s, u - k

    def _generate_chunk(self) -> None:
        """Draw the next CHUNK samples (in order; the only place the generator is used)."""
        o = self.options
        rng = self._rng
        n = CHUNK
        interval = 1.0 / o["rate"]
        jit = rng.standard_normal(n)
        noise = rng.standard_normal((n, self.dims))
        drop_u = rng.random(n)
        drop_len = rng.geometric(1.0 / o["burst"], n)
        lat = rng.exponential(1.0, n)
        stall_u = rng.random(n)
        stall_len = rng.uniform(0.02, 0.08, n)
        # tau_i = i * interval + accumulated jitter: exact multiples of the interval without jitter
        dev_steps = interval * (np.maximum(1.0 + o["jitter"] * jit, 0.05) - 1.0)
        if self._next_index == 0:
            dev_steps[0] = 0.0
        acc = self._t_last + np.cumsum(dev_steps)
        self._t_last = float(acc[-1])
        tau = np.arange(self._next_index, self._next_index + n) * interval + acc
        take = self.performed
        if take is not None:  # the performer's own sample times; the stream ends with the take
            idx = np.arange(self._next_index, self._next_index + n)
            tau = np.where(idx < take.t.shape[0], take.t[np.minimum(idx, take.t.shape[0] - 1)], np.inf)
        self._next_index += n
        if take is not None and not np.isfinite(tau[-1]):
            self._exhausted = True
        if o["duration"] > 0 or take is not None:
            limit = o["duration"] * (1 + 1e-12) if o["duration"] > 0 else np.inf
            keep_n = int(np.searchsorted(tau, limit, side="right"))
            if take is not None:
                keep_n = min(keep_n, int(np.sum(np.isfinite(tau))))
            if keep_n < n:
                self._exhausted = True
        else:
            keep_n = n
        # dropouts: runs starting with probability dropout/burst, geometric lengths
        lost = np.zeros(n, dtype=bool)
        if o["dropout"] > 0:
            p_start = o["dropout"] / o["burst"]
            left = self._drop_left
            for i in range(n):
                if left == 0 and drop_u[i] < p_start:
                    left = int(drop_len[i])
                if left:
                    lost[i] = True
                    left -= 1
            self._drop_left = left
        lost = lost[:keep_n]
        sl = slice(0, keep_n)
        tau, noise, lat, stall_u, stall_len = tau[sl], noise[sl], lat[sl], stall_u[sl], stall_len[sl]
        self.dropped_truth += int(lost.sum())
        if take is not None:
            first = self._next_index - n
            pos = take.xy[first:first + keep_n].copy()
            phase = tau / max(take.duration, 1e-300)
        else:
            s, phase = self._progress(tau)
            pos = np.empty((keep_n, self.dims))
            for j in range(self.dims):
                pos[:, j] = np.interp(s, self._arc, self.points[:, j])
        pos += o["noise"] * noise
        out = np.zeros(keep_n, dtype=SAMPLE_DTYPE)
        out["t"] = self._t0 + tau
        out["device_t"] = np.nan
        out["x"] = pos[:, 0]
        out["y"] = pos[:, 1]
        out["z"] = pos[:, 2] if self.dims == 3 else np.nan
        out["tilt_x"] = np.nan
        out["tilt_y"] = np.nan
        if o["pen"] == "down":
            contact = np.ones(keep_n, dtype=bool)
        elif o["pen"] == "hover":
            contact = np.zeros(keep_n, dtype=bool)
        else:
            contact = phase < 0.8
        if o["pressure"]:
            frac = np.where(o["pen"] == "updown", phase / 0.8, phase)
            out["pressure"] = np.where(contact, 0.25 + 0.75 * np.sin(np.pi * np.clip(frac, 0, 1)) ** 2, 0.0)
        else:
            out["pressure"] = np.nan
        out["buttons"] = contact.astype(np.uint32)
        out["flags"] = np.where(contact, FLAG_VALID | FLAG_IN_RANGE | FLAG_CONTACT, FLAG_VALID | FLAG_IN_RANGE)
        true_t = out["t"].copy()
        if o["devclock"]:
            dev = (true_t - o["offset"]) / (1.0 + o["drift"] * 1e-6)
            if o["tick"] > 0:
                dev = np.floor(dev / o["tick"]) * o["tick"]
            arrival = true_t + 0.001 + o["latency"] * lat
            arrival = arrival + np.where(stall_u < o["stalls"], stall_len, 0.0)
            arrival = np.maximum.accumulate(np.concatenate([[self._arrival_last], arrival]))[1:]
            if keep_n:
                self._arrival_last = float(arrival[-1])
            out["device_t"] = dev
        else:
            arrival = true_t
        keep = ~lost
        self.truth["t"].append(true_t[keep])
        self.truth["arrival"].append(arrival[keep])
        self.truth["device_t"].append(out["device_t"][keep])
        self._pending = np.concatenate([self._pending, out[keep]])
        self._pending_arrival = np.concatenate([self._pending_arrival, arrival[keep]])

    def _read(self) -> np.ndarray:
        o = self.options
        if o["realtime"]:
            now = self.clock.now()
            while not self._exhausted and (self._pending_arrival.shape[0] == 0 or self._pending_arrival[-1] <= now):
                self._generate_chunk()
            k = int(np.searchsorted(self._pending_arrival, now, side="right"))
        else:
            while not self._exhausted and self._pending.shape[0] < o["batch"]:
                self._generate_chunk()
            k = min(o["batch"], self._pending.shape[0])
        batch, arrival = self._pending[:k], self._pending_arrival[:k]
        self._pending, self._pending_arrival = self._pending[k:], self._pending_arrival[k:]
        if self._exhausted and self._pending.shape[0] == 0:
            self.ended = True
        if self._mapping is not None and k:
            batch = batch.copy()
            self._mapping.add(batch["device_t"], arrival)
            batch["t"] = self._mapping.map(batch["device_t"])
            # a refit can move the map a little; never let time run backwards across batches
            batch["t"] = np.maximum(batch["t"], self._last_mapped)
            batch["t"] = np.maximum.accumulate(batch["t"])
            self._last_mapped = float(batch["t"][-1])
        return batch

    @property
    def mapping(self) -> ClockMapping | None:
        """The device → host clock mapping (``devclock=1`` only)."""
        return self._mapping

    def true_times(self) -> dict[str, np.ndarray]:
        """True sample times, arrival times and device stamps of the samples generated so far (not lost)."""
        return {k: (np.concatenate(v) if v else np.empty(0)) for k, v in self.truth.items()}


__all__ = ["SimDevice", "SHAPES", "PROFILES", "PERFORMERS", "shape_points", "read_path_csv", "CaptureError"]
